"""Workflow glue for the per-event notebooks (01_filter, 02_spectra, 03_estimate) and 04_aggregate.

Nothing here computes the method: the notebooks call the library (:mod:`cmoffset.io`,
:mod:`cmoffset.estimator.filters`, :mod:`cmoffset.estimator.prepare`, :mod:`cmoffset.estimator.kinematics`,
:mod:`cmoffset.estimator.lsq`, :mod:`cmoffset.event`, :mod:`cmoffset.steps.plots`) in their cells. This
module gives them what the workflow supplies: the config a rule passes
(:func:`notebook_config`), the event's paths, inputs and windows (:class:`EventContext`,
with the Level-1 identities checked), the attributes every per-event output carries
(:func:`event_attrs`), the estimate.json envelope (:func:`event_result`), and a per-event
failure recorded as data: :class:`EventStatus` runs each library step of a notebook
(:meth:`EventStatus.step`) and keeps the event's status and reason (:func:`failure_reason`).
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from cmoffset.errors import CmoffsetError, Level1ChangedError
from cmoffset.estimator.window_table import COLUMNS as _WINDOW_COLUMNS, read_windows_csv

log = logging.getLogger(__name__)

#: CF attributes of the time coordinate of the netCDF files the notebooks write. GPS seconds
#: past J2000 are kept as they are (float, units "s"): GPS time runs 13 s (2000) to 18 s
#: (2017 on) ahead of UTC, and a CF time ("seconds since ...") is read as UTC in the standard
#: calendar, which has no leap seconds; CF-1.11's calendar "tai" would be exact
#: ("seconds since 2000-01-01 12:00:19", GPS = TAI - 19 s), but xarray decodes it only with
#: cftime, which the pinned environment does not carry. :func:`cmoffset.timeutil.gps_to_iso`
#: converts to UTC.
GPS_TIME_ATTRS = {
    "units": "s",
    "long_name": "GPS time, seconds past 2000-01-01 12:00:00 GPS (J2000)",
    "comment": ("GPS time scale (no leap seconds; GPS - UTC = 18 s since 2017): not a CF calendar time, "
                "hence units 's'; cmoffset.timeutil.gps_to_iso gives UTC"),
}

#: columns of windows.csv (start and stop in GPS seconds past J2000): cmoffset.estimator.window_table.COLUMNS
WINDOW_COLUMNS = list(_WINDOW_COLUMNS)


def notebook_config(step: str, config_json: str = "", config_file=None, overrides: dict | None = None):
    """The config a notebook step reads.

    Parameters
    ----------
    step : str
        The step (``nb_filter``, ``nb_spectra``, ``nb_estimate``, ``aggregate``), a key of
        :data:`cmoffset.steps.provenance.STEP_CONFIG`.
    config_json : str
        The JSON its rule passed (exactly what the rule tracks in ``params:``); empty when the
        notebook is run by hand.
    config_file : str or Path, optional
        Run by hand: the config file whose step subset is used (default: the repository's
        config.yaml).
    overrides : dict, optional
        Run by hand: values merged over ``config_file`` (nested dicts).

    Returns
    -------
    cmoffset.steps.provenance.ScopedConfig
        A dict that refuses keys the step does not declare.

    Raises
    ------
    cmoffset.errors.ConfigError
        Invalid JSON or config file.
    """
    from cmoffset.config import load_config
    from cmoffset.steps.provenance import canonical_json, scoped_config, step_config

    if config_json:
        return scoped_config(step, config_json)
    cfg = load_config(config_file, overrides) if config_file else load_config(overrides=overrides)
    return scoped_config(step, canonical_json(step_config(cfg, step)))


def no_data_reason(inputs: dict) -> str:
    """Why an event's fetch found no data to use: the days of its span that are missing, or no ACC1A.

    Parameters
    ----------
    inputs : dict
        The event's ``inputs.json`` (``missing_days``, ``files``).

    Returns
    -------
    str
        ``missing days: 2019-04-05`` or ``no ACC1A file``.
    """
    days = inputs.get("missing_days") or []
    return "missing days: " + ", ".join(days) if days else "no ACC1A file"


def input_status(inputs: dict) -> tuple[str, str]:
    """(status, reason) of an event from what its fetch found: ``ok``, or ``no_data`` and why.

    Parameters
    ----------
    inputs : dict
        The event's inputs.json.

    Returns
    -------
    tuple of str
        ``("ok", "")`` or ``("no_data", reason)`` (:func:`no_data_reason`).
    """
    return ("ok", "") if inputs.get("status") == "ok" else ("no_data", no_data_reason(inputs))


def failure_reason(exc: BaseException) -> str:
    """One line (at most 500 characters) for a per-event failure recorded as data (status "failed").

    Parameters
    ----------
    exc : BaseException
        The exception that ended the event's step.

    Returns
    -------
    reason : str
        ``"<ExceptionType>: <first line of the message>"``, cut to 500 characters.
    """
    return f"{type(exc).__name__}: {exc}".splitlines()[0][:500]


class EventStatus:
    """The status and reason of an event as a notebook's steps run: a failure recorded as data.

    A per-event notebook runs each library step through :meth:`step`: while the status is
    ``ok`` the step runs; an exception it raises makes the status ``failed`` with
    :func:`failure_reason` as the reason, and the notebook goes on to write its outputs with
    that status (the aggregate marks the event instead of the workflow stopping). Once the
    status is not ``ok`` the later steps are skipped.

    Parameters
    ----------
    status : str, optional
        The status the event starts with (``ok``, ``no_data``, ``no_windows``, ``failed``:
        :attr:`EventContext.status`, or the status of filtered.nc); default ``ok``.
    reason : str, optional
        Why, in one line; default "".
    """

    def __init__(self, status: str = "ok", reason: str = ""):
        self.status = str(status)
        self.reason = str(reason)

    @property
    def ok(self) -> bool:
        """True while the status is ``ok``."""
        return self.status == "ok"

    def step(self, name: str, func, *args, **kwargs):
        """Run one step of the event, recording its failure as data.

        Parameters
        ----------
        name : str
            What the step does (e.g. "read ACC1A"), for the log line of a failure.
        func : callable
            The step.
        *args, **kwargs
            Passed to ``func``.

        Returns
        -------
        object or None
            What ``func`` returned; None when the step was skipped (the status was not ``ok``)
            or failed (then :attr:`status` is ``failed`` and :attr:`reason` says why).

        Raises
        ------
        cmoffset.errors.Level1ChangedError
            A Level-1 file changed since it was fetched: that is the cache's fault, not the
            event's, and is not recorded as data.
        """
        if not self.ok:
            return None
        try:
            return func(*args, **kwargs)
        except Level1ChangedError:
            raise                         # the cache, not the event: the step fails loudly
        except Exception as exc:          # recorded as data: the aggregate marks the event
            self.status, self.reason = "failed", failure_reason(exc)
            log.warning("%s failed: %s", name, self.reason)
            return None

    def __repr__(self) -> str:
        return f"EventStatus({self.status!r}, {self.reason!r})"


@dataclass
class EventContext:
    """What the workflow supplies to a per-event notebook.

    Its config, the event's inputs (inputs.json, written by ``cmoffset.steps.cli fetch-event``),
    its windows (windows.csv and windows.json) and the folder of its figures. Built from
    the paths its rule passes (:meth:`load`).

    Parameters
    ----------
    cfg : dict
        The step's config (:func:`notebook_config`); ``events.pad_s`` is read by `span_gps`.
    event_id : str
        The event id.
    inputs : dict
        The parsed inputs.json: ``source``, ``status``, ``satellite``, ``start_gps`` and
        ``stop_gps`` (the SOE bracket, GPS seconds past J2000), ``days``, ``missing_days``,
        ``files`` and ``identities`` per product.
    windows : pandas.DataFrame
        windows.csv (columns :data:`WINDOW_COLUMNS`; start and stop in GPS seconds past
        J2000).
    figures_dir : pathlib.Path
        Where the notebook's figures go.
    windows_status : dict, optional
        windows.json: ``status`` and ``reason`` of the window detection; default empty
        (status ok).
    """

    cfg: dict
    event_id: str
    inputs: dict
    windows: pd.DataFrame
    figures_dir: Path
    windows_status: dict = field(default_factory=dict)

    @classmethod
    def load(cls, cfg, event_id, inputs_json, windows_csv, figures_dir, windows_json=None) -> "EventContext":
        """Read an event's inputs.json, windows.csv (and windows.json).

        01_filter, which finds the windows, loads the context without them (``windows_csv``
        None) and adds them with :meth:`with_windows`.

        Parameters
        ----------
        cfg : dict
            The step's config (:func:`notebook_config`).
        event_id : str
            The event id.
        inputs_json, windows_csv : str or Path
            The event's inputs and windows (start, stop in GPS seconds past J2000). A missing
            windows.csv, or None, means no windows.
        figures_dir : str or Path
            Where the notebook's figures go.
        windows_json : str or Path, optional
            Status and reason of the window detection; default None (or a missing file):
            status ok.

        Returns
        -------
        EventContext
            The context.

        Raises
        ------
        cmoffset.errors.CmoffsetError
            inputs.json is missing (the fetch step has not run).
        """
        inputs_path = Path(inputs_json)
        if not inputs_path.exists():
            raise CmoffsetError(f"{inputs_path}: missing (has the fetch step run for {event_id}?)")
        inputs = json.loads(inputs_path.read_text())
        wpath = Path(windows_csv) if windows_csv is not None else None
        # windows.csv opens with a "#" note on its time scale (cmoffset.estimator.windows.write_windows_csv);
        # an older one without response_axis, kind_from, found_by reads with them filled
        windows = read_windows_csv(wpath) if wpath is not None and wpath.exists() else pd.DataFrame(columns=WINDOW_COLUMNS)
        wstatus = json.loads(Path(windows_json).read_text()) if windows_json and Path(windows_json).exists() else {}
        return cls(cfg, event_id, inputs, windows, Path(figures_dir), wstatus)

    def with_windows(self, windows: pd.DataFrame, windows_status: dict) -> "EventContext":
        """The same event with its windows (:func:`event_windows`).

        Parameters
        ----------
        windows : pandas.DataFrame
            The windows (columns :data:`WINDOW_COLUMNS`).
        windows_status : dict
            What windows.json holds (``status``, ``reason``, ``manoeuvres``, ...).

        Returns
        -------
        EventContext
            A new context; this one is unchanged.
        """
        from dataclasses import replace

        return replace(self, windows=windows, windows_status=windows_status)

    @property
    def source(self) -> dict:
        """Where the event's Level-1 bytes came from, as recorded by the fetch step."""
        return self.inputs.get("source") or {}

    @property
    def simulated(self) -> bool:
        """True when the event's inputs are simulated: the recorded source is the simulated
        mission, or a file read carries the simulator's header mark (never the current config)."""
        return self.source.get("source") == "synthetic" or bool(self.inputs.get("simulated_files"))

    @property
    def status(self) -> tuple[str, str]:
        """(status, reason) of the event before filtering: ok, no_data, no_windows or failed."""
        if self.inputs.get("status") != "ok":
            return input_status(self.inputs)
        if self.windows_status.get("status", "ok") != "ok":
            return self.windows_status["status"], self.windows_status.get("reason", "")
        if len(self.windows) == 0:
            return "no_windows", "no sub-manoeuvre window found in the ACC1A angular accelerations"
        return "ok", ""

    @property
    def span_gps(self) -> tuple[float, float]:
        """(start, stop) GPS seconds past J2000 of the data read for the event: the SOE
        bracket widened by ``events.pad_s`` each side."""
        pad = float(self.cfg["events"]["pad_s"])
        return float(self.inputs["start_gps"]) - pad, float(self.inputs["stop_gps"]) + pad

    @property
    def epoch_gps(self) -> float:
        """Mid-event epoch (GPS seconds past J2000) of the SOE bracket."""
        return 0.5 * (float(self.inputs["start_gps"]) + float(self.inputs["stop_gps"]))

    def level1_files(self, product: str) -> list[str]:
        """The event's files of ``product``, each checked against the identity recorded at fetch.

        Parameters
        ----------
        product : str
            The Level-1 product: "ACC1A", "SCA1B" or "MAG1B".

        Returns
        -------
        files : list of str
            Paths of the product's files (empty if the fetch step found none).

        Raises
        ------
        cmoffset.errors.Level1ChangedError
            A file changed (size or sha256) or disappeared since it was fetched, or its
            identity was not recorded.
        """
        from cmoffset.identity import verified_inputs

        return verified_inputs(self.inputs, product)

    def read_acc(self):
        """The event's ACC1A over :attr:`span_gps`, in GPS time where the archives hold CLK1B.

        ACC1A is time-tagged in receiver time; the day's CLK1B ``eps_time`` (GPS = rcv_time +
        eps_time, tens of ms) converts it (:func:`cmoffset.io.read_acc1a_files`). Without CLK1B
        the times stay receiver time and a warning says so.

        Returns
        -------
        xarray.Dataset
            ``lin_acc``, ``ang_acc`` (time, axis) in AF; ``attrs["time_ref"]`` G or R.

        Raises
        ------
        cmoffset.errors.Level1ChangedError
            A file changed since it was fetched.
        """
        from cmoffset.io import read_acc1a_files

        clk = self.level1_files("CLK1B") if self.has_product("CLK1B") else None
        return read_acc1a_files(self.level1_files("ACC1A"), *self.span_gps, clk1b=clk or None)

    def thruster_intervals(self):
        """The attitude-thruster activations of THR1B over :attr:`span_gps`, or None without THR1B.

        Returns
        -------
        list of tuple of float or None
            (start, stop) GPS s of each activation (:func:`cmoffset.io.thruster_activations`);
            None when the event's archives hold no THR1B (the ACC pulse detector serves alone).

        Raises
        ------
        cmoffset.errors.Level1ChangedError
            A file changed since it was fetched.
        """
        if not self.has_product("THR1B"):
            return None
        from cmoffset.io import read_thr1b_files, thruster_activations

        act = thruster_activations(read_thr1b_files(self.level1_files("THR1B"), *self.span_gps))
        return [(float(a), float(b)) for a, b in zip(act["start_gps"], act["stop_gps"])]

    def has_product(self, product: str) -> bool:
        """Whether the fetch step found files of ``product`` for the event.

        Parameters
        ----------
        product : str
            The Level-1 product, e.g. "MAG1B".

        Returns
        -------
        found : bool
            True if inputs.json lists at least one file of it.
        """
        return bool((self.inputs.get("files") or {}).get(product))

    def figure_stem(self, stem) -> Path:
        """Path (without suffix) of the event figure ``stem``.

        Parameters
        ----------
        stem : str
            Figure name, e.g. ``fig3``.

        Returns
        -------
        path : pathlib.Path
            ``figures_dir / stem``.
        """
        return self.figures_dir / stem

    def save_figure(self, fig, stem) -> list[Path]:
        """Save an event figure as PNG and PDF (the rule's declared outputs), atomically.

        The figure is closed afterwards (`plots.save_figure`).

        Parameters
        ----------
        fig : matplotlib.figure.Figure
            The figure.
        stem : str
            Figure name, e.g. ``fig3``.

        Returns
        -------
        paths : list of pathlib.Path
            The files written.
        """
        from cmoffset.steps.plots import save_figure

        return save_figure(fig, self.figure_stem(stem), formats=("png", "pdf"))

    def placeholder_figure(self, stem, why: str) -> None:
        """A declared figure this event cannot draw: a page (PNG and PDF) that says why.

        Parameters
        ----------
        stem : str
            Figure name, e.g. ``fig5``.
        why : str
            The reason, shown after the event id and the figure name.
        """
        from cmoffset.steps.plots import placeholder_figure

        placeholder_figure(self.figure_stem(stem), f"{self.event_id} {stem}: {why}")

    def describe(self) -> str:
        """One line describing the event: id, span (GPS), days, status, windows, source.

        Returns
        -------
        line : str
            The description, marked ``[SIMULATED]`` for simulated inputs.
        """
        from cmoffset.timeutil import gps_to_iso

        kinds = ", ".join(self.windows["kind"]) if len(self.windows) else "none"
        src = self.source.get("source", "?")
        return (f"{self.event_id}: {gps_to_iso(self.inputs['start_gps'])} – {gps_to_iso(self.inputs['stop_gps'])} GPS, "
                f"{len(self.inputs.get('days', []))} day(s), status {self.status[0]}, "
                f"{len(self.windows)} windows ({kinds}), source {src}"
                f"{' [SIMULATED]' if self.simulated else ''}")

    def provenance(self) -> dict:
        """Where this event's results come from: source, Level-1 identities, config digest, code.

        Returns
        -------
        provenance : dict
            ``source`` (as recorded by the fetch step), ``level1`` (product -> file identities),
            ``config_digest`` (`provenance.digest` of the step's config) and ``code``
            (`provenance.code_version`).
        """
        from cmoffset.steps.provenance import code_version, digest

        return {"source": self.source, "level1": self.inputs.get("identities", {}),
                "config_digest": digest(self.cfg), "code": code_version()}


def event_windows(ctx: EventContext, acc, index_csv, state: EventStatus) -> tuple[pd.DataFrame, dict]:
    """The event's sub-manoeuvre windows from its ACC1A, and what windows.json records of them.

    The ACC1A read once for the event (:meth:`EventContext.read_acc`) is searched where the log's
    manoeuvre times and the MAG1B torquer bursts say (:func:`cmoffset.estimator.windows.detect_windows`;
    MAG1B where ``windows.use_mag1b`` and the archives hold it), and blind over the SOE brackets.
    Bad data of one event is recorded as data: ``status`` ``failed`` with the reason, so that the
    later steps and the aggregate go on and mark the event.

    Parameters
    ----------
    ctx : EventContext
        The event (its inputs, config and the log's brackets).
    acc : xarray.Dataset or None
        Its ACC1A over :attr:`EventContext.span_gps`; None where it could not be read.
    index_csv : str or Path
        The events index: the log's manoeuvres of the event
        (:func:`cmoffset.steps.event_index.logged_manoeuvres`). Where they cannot be read, an event
        with data fails (status ``failed``, the reason), and one without goes on without them.
    state : EventStatus
        The event's status so far: ``no_data`` (nothing fetched) or ``failed`` (the read failed)
        give no windows and that status.

    Returns
    -------
    windows : pandas.DataFrame
        Columns :data:`WINDOW_COLUMNS`.
    status : dict
        windows.json: ``status``, ``reason``, ``n_windows``; ``manoeuvres`` (what became of each
        manoeuvre the log or MAG1B names: its window, or why there is none), ``merged`` (the
        overlapping detections made one window), ``mag1b`` (the torquer bursts beside the windows)
        and ``crosscheck`` (each window against the log, MAG1B and the ACC mode) where found.

    Raises
    ------
    cmoffset.errors.Level1ChangedError
        MAG1B changed since it was fetched (the cache, not the event: it fails the step).
    """
    from cmoffset.config import with_defaults
    from cmoffset.estimator.windows import detect_windows, named_manoeuvres

    from cmoffset.steps.event_index import logged_manoeuvres

    windows = pd.DataFrame(columns=WINDOW_COLUMNS)
    status = {"status": "ok", "reason": ""}
    try:
        manoeuvres = logged_manoeuvres(index_csv, ctx.event_id)
    except CmoffsetError as exc:       # the record of what the log names: said, and the event goes on
        log.warning("%s: the log's manoeuvres not read: %s", ctx.event_id, exc)
        manoeuvres = []
        if ctx.inputs.get("status") == "ok" and state.ok:
            state = EventStatus("failed", failure_reason(exc))
    if ctx.inputs.get("status") != "ok":
        # every manoeuvre the log names is missing for want of data
        status = {"status": "no_data", "reason": no_data_reason(ctx.inputs),
                  "manoeuvres": [dict(r, window=None, window_start=None, cause="data gap")
                                 for r in named_manoeuvres(manoeuvres)]}
    elif not state.ok or acc is None:
        status = {"status": state.status if not state.ok else "failed", "reason": state.reason}
    else:
        try:
            brackets = pd.DataFrame(ctx.inputs["brackets"], columns=["start", "stop"])
            mag = None
            if with_defaults(ctx.cfg, "windows")["use_mag1b"] and ctx.has_product("MAG1B"):
                try:
                    from cmoffset.io import read_mag1b_files

                    mag = read_mag1b_files(ctx.level1_files("MAG1B"), ctx.inputs["start_gps"], ctx.inputs["stop_gps"])
                except Level1ChangedError:
                    raise
                except (ImportError, CmoffsetError) as exc:  # optional input: say so, go on without
                    log.warning("MAG1B not used: %s", exc)
            found = detect_windows(acc, brackets, ctx.cfg, mag_ds=mag, manoeuvres=manoeuvres)
            windows = found[WINDOW_COLUMNS]
            if "mag1b" in found.attrs:      # the MAG1B torquer bursts beside the ACC windows: recorded
                status["mag1b"] = found.attrs["mag1b"]
            status["merged"] = found.attrs.get("merged", [])
            status["manoeuvres"] = found.attrs.get("manoeuvres", [])
            from cmoffset.estimator.crosscheck import window_crosscheck

            status["crosscheck"] = window_crosscheck(windows, manoeuvres, status.get("mag1b"), acc,
                                                     with_defaults(ctx.cfg, "events")["match_tolerance_s"],
                                                     merged=status["merged"])
            log.info("%s: %d windows (%s)", ctx.event_id, len(windows), ", ".join(windows["kind"]))
        except Level1ChangedError:
            raise
        except CmoffsetError as exc:
            log.exception("%s: windows failed", ctx.event_id)
            windows, status = pd.DataFrame(columns=WINDOW_COLUMNS), {"status": "failed", "reason": failure_reason(exc)}
    status["n_windows"] = int(len(windows))
    return windows, status


def write_event_windows(windows: pd.DataFrame, status: dict, windows_csv, windows_json) -> None:
    """windows.csv and windows.json of :func:`event_windows`, each written atomically.

    Parameters
    ----------
    windows : pandas.DataFrame
        The windows.
    status : dict
        windows.json.
    windows_csv, windows_json : str or Path
        Where they go.
    """
    from cmoffset.atomic import write_json_atomic
    from cmoffset.estimator.windows import write_windows_csv

    write_windows_csv(windows_csv, windows)
    write_json_atomic(windows_json, status)


def event_attrs(ctx: EventContext, status: str, reason: str = "") -> dict:
    """Global attributes of a per-event netCDF output (filtered.nc, spectra.nc).

    Parameters
    ----------
    ctx : EventContext
        The event.
    status : str
        ``ok``, or why the event has no result (``no_data``, ``no_windows``, ``failed``): a
        failure recorded as data, so that the aggregate marks the event.
    reason : str, optional
        Why, in one line; default "".

    Returns
    -------
    dict
        ``Conventions``, ``event_id``, ``satellite``, ``status``, ``reason``, ``simulated``
        (0/1), ``source``.
    """
    return {"Conventions": "CF-1.8", "event_id": ctx.event_id, "satellite": str(ctx.inputs.get("satellite", "")),
            "status": status, "reason": reason, "simulated": int(ctx.simulated),
            "source": ctx.source.get("source", "")}


def with_gps_time(ds):
    """``ds`` with the CF attributes :data:`GPS_TIME_ATTRS` on its ``time`` coordinate (if any).

    Parameters
    ----------
    ds : xarray.Dataset
        A dataset whose ``time`` coordinate is in GPS seconds past J2000.

    Returns
    -------
    xarray.Dataset
        A new Dataset (``ds`` is not changed); ``ds`` itself when it has no ``time``
        coordinate.
    """
    if "time" in ds.coords:
        ds = ds.assign_coords(time=ds["time"].assign_attrs(**GPS_TIME_ATTRS))
    return ds


def figure_window(ctx: EventContext, kind: str, last: bool = False):
    """The window the paper's figures show.

    The first high-latitude roll (Fig. 2, 3) and the low-latitude pitch (Fig. 4, 5). The
    ACC alone does not tell latitude; in the GRACE-FO scheme the low-latitude pitch follows
    the two high-latitude ones, so it is the last pitch.

    Parameters
    ----------
    ctx : EventContext
        The event (its windows).
    kind : str
        Window kind: "roll", "pitch" or "yaw".
    last : bool, optional
        Take the last window of ``kind`` in time instead of the first; default False.

    Returns
    -------
    pandas.Series or None
        The window's row of windows.csv, None when the event has no window of ``kind``.
    """
    w = ctx.windows[ctx.windows["kind"] == kind].sort_values("start")
    if w.empty:
        return None
    return w.iloc[-1 if last else 0]


def event_result(ctx: EventContext, solution: dict | None, status: str = "ok", reason: str = "") -> dict:
    """estimate.json: the event's envelope around the library's solution.

    The envelope (id, satellite, epoch, simulated, provenance) around the result of
    :func:`cmoffset.event.solve_event`.

    Parameters
    ----------
    ctx : EventContext
        The event.
    solution : dict or None
        ``solve_event``'s result; None when the event has none (then ``status`` says why).
    status, reason : str, optional
        The event's status and reason when ``solution`` is None; default "ok" and "".

    Returns
    -------
    dict
        JSON-serialisable; ``epoch`` is the mid-bracket epoch (GPS seconds past J2000) with
        ``epoch_iso``; ``status`` is the solution's (or its ACC solution's) status. Where the
        context holds windows.json's ``manoeuvres`` (those the log or MAG1B name), ``acc`` has
        ``windows_missing`` (:func:`cmoffset.estimator.crosscheck.windows_missing`) and
        ``acc.information`` their count ``n_windows_missing``; an event without a solution has
        ``windows_missing`` at the top level.
    """
    from cmoffset.timeutil import gps_to_iso

    from cmoffset.estimator.crosscheck import windows_missing

    base = {"event_id": ctx.event_id, "satellite": ctx.inputs["satellite"], "epoch": ctx.epoch_gps,
            "epoch_iso": gps_to_iso(ctx.epoch_gps), "simulated": ctx.simulated, "provenance": ctx.provenance()}
    # the manoeuvres the log or MAG1B name (windows.json): those the solution lacks, and why
    named = ctx.windows_status.get("manoeuvres")
    if solution is None:
        out = {**base, "status": status, "reason": reason, "missing_days": ctx.inputs.get("missing_days", [])}
        if named is not None:
            out["windows_missing"] = windows_missing(named, None, status, reason)
        return out
    out = {**base, **solution,
           "status": solution.get("status", (solution.get("acc") or {}).get("status", "ok"))}
    if named is not None and out.get("acc") is not None:
        acc = out["acc"] = dict(out["acc"])          # the solution itself is left as it is
        acc["windows_missing"] = windows_missing(named, acc)
        if isinstance(acc.get("information"), dict):
            acc["information"] = {**acc["information"], "n_windows_missing": len(acc["windows_missing"])}
    return out


def estimate_summary(result: dict):
    """d and σ of each method (SRF, µm) as a small table.

    The reported (HAC) σ beside the paper's σ (eq. 9-10) and the Cramér–Rao bound; missing
    values are NaN.

    Parameters
    ----------
    result : dict
        estimate.json (`event_result`); its ``acc`` and ``sca1b`` solutions are read
        (``d_srf_um``, ``sigma_srf_um``, ``sigma_paper_srf_um``, ``crb_srf_um``,
        ``status``).

    Returns
    -------
    pandas.DataFrame
        Columns method, axis, d_um, sigma_um, sigma_paper_um, crb_um, status; three rows
        (X, Y, Z) per method present.
    """
    import numpy as np

    rows = []
    for m in ("acc", "sca1b"):
        sol = result.get(m)
        if not sol:
            continue
        nan3 = [np.nan] * 3
        d = sol.get("d_srf_um") or nan3
        s = sol.get("sigma_srf_um") or nan3
        sp = sol.get("sigma_paper_srf_um") or nan3
        crb = sol.get("crb_srf_um") or nan3
        for i, a in enumerate("XYZ"):
            rows.append({"method": m, "axis": a, "d_um": d[i], "sigma_um": s[i], "sigma_paper_um": sp[i],
                         "crb_um": crb[i], "status": sol.get("status")})
    return pd.DataFrame(rows)


def window_table(result: dict):
    """The ACC solution's windows, used and dropped (with the reason), one row each.

    Parameters
    ----------
    result : dict
        estimate.json.

    Returns
    -------
    pandas.DataFrame
        The window records with a column ``used`` (dropped ones with their ``reason``);
        empty when the result has no ACC solution.
    """
    sol = result.get("acc") or {}
    rows = [dict(w, used=True) for w in sol.get("windows_used", [])]
    rows += [dict(w, used=False) for w in sol.get("windows_dropped", [])]
    return pd.DataFrame(rows)
