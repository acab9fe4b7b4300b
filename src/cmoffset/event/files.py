"""The library's one-call entry point: the CoM offset of one event from its Level-1 files.

For users outside Snakemake. :func:`estimate_event` chains what the workflow's per-event steps
do: read the ACC1A (:func:`cmoffset.io.read_acc1a_files`, GPS time with CLK1B), find the
sub-manoeuvre windows in the ACC alone (:func:`cmoffset.estimator.windows.detect_windows`, the
``windows`` step), prepare the event (:func:`cmoffset.estimator.prepare.prepare_event`,
01_filter), the noise PSD outside the windows
(:func:`cmoffset.estimator.prepare.noise_psd_outside_windows`, 02_spectra), and solve it
(:func:`cmoffset.event.solve_event`, 03_estimate, with SCA1B when given). What the workflow
adds from the mission documents (the SCE's campaign span and manoeuvre times, the MAG1B and
THR1B cross-checks) is not used: the span searched is the data's (or ``start``/``stop``).

The configuration is the schema's defaults (``cmoffset/data/config.schema.yaml``, package
data) unless a dict or a YAML file overrides them; nothing is read from a checkout.
"""

from __future__ import annotations

import logging
from pathlib import Path

log = logging.getLogger(__name__)

#: Keys the config schema requires that only the workflow reads (which satellites and dates to
#: process, where the data come from and go to, the trims tables). A library config need not
#: set them: these stand-ins let :func:`cmoffset.config.validate_config` check the rest, and are
#: not returned.
WORKFLOW_ONLY_KEYS = {
    "satellites": ["C"], "start": "2018-05-22", "end": "2018-05-22", "source": "local",
    "results": "results", "data_root": "data", "trims_files": {"C": "trims.csv"},
}


def library_config(config=None) -> dict:
    """The configuration of a library call: the schema's defaults, a dict or a YAML file over them.

    Parameters
    ----------
    config : None, dict, str or Path, optional
        None: the schema's defaults (and the GRACE AF -> SRF mapping,
        :data:`cmoffset.frames.DEFAULT_AF_TO_SRF`). A dict, or the path of a YAML file holding
        one (a whole config.yaml or a few sections, e.g. ``{"filters": {"bridge_max_s": 2.0}}``):
        deep-merged over those defaults (:func:`cmoffset.config.deep_update`) and validated.

    Returns
    -------
    dict
        The validated configuration, every section with defaults filled; the workflow-only keys
        (:data:`WORKFLOW_ONLY_KEYS`) only where ``config`` sets them.

    Raises
    ------
    cmoffset.errors.ConfigError
        A bad key or value (one line naming it), a YAML file that does not parse (file and
        line) or is not a mapping, or ``config`` of another type.
    FileNotFoundError
        The YAML file does not exist.
    """
    import yaml

    from cmoffset.config import deep_update, schema_defaults, validate_config
    from cmoffset.errors import ConfigError
    from cmoffset.frames import DEFAULT_AF_TO_SRF

    if config is None:
        given = {}
    elif isinstance(config, dict):
        given = config
    elif isinstance(config, (str, Path)):
        path = Path(config)
        try:
            given = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            line = f":{mark.line + 1}" if mark is not None else ""
            raise ConfigError(f"{path}{line}: not valid YAML ({getattr(exc, 'problem', exc)})") from None
        if given is None:
            given = {}
        if not isinstance(given, dict):
            raise ConfigError(f"{path}: expected a mapping of config keys, got {type(given).__name__}")
    else:
        raise ConfigError(f"config: expected None, a dict or the path of a YAML file, got {type(config).__name__}")
    # the sections the schema requires, at their defaults; validate_config fills the others
    base = {"af_to_srf": dict(DEFAULT_AF_TO_SRF), "filters": schema_defaults("filters"),
            "estimate": schema_defaults("estimate")}
    merged = deep_update(base, given)
    stand_ins = {k: v for k, v in WORKFLOW_ONLY_KEYS.items() if k not in merged}
    cfg = validate_config({**merged, **stand_ins})
    for k in stand_ins:
        cfg.pop(k)
    return cfg


def _gps(value, name: str) -> float | None:
    """``value`` as GPS seconds past J2000: a number, or an ISO 8601 time on the GPS scale."""
    from cmoffset.errors import CmoffsetError
    from cmoffset.timeutil import iso_to_gps

    if value is None:
        return None
    if isinstance(value, str):
        try:
            return iso_to_gps(value)
        except ValueError:
            raise CmoffsetError(f"{name}: '{value}' is not an ISO 8601 time (expected e.g. "
                                f"2018-06-06T10:00:00, GPS scale) nor GPS seconds") from None
    try:
        return float(value)
    except (TypeError, ValueError):
        raise CmoffsetError(f"{name}: {value!r} is neither GPS seconds past J2000 nor an ISO 8601 string") from None


def _paths(files) -> list[str]:
    """A file list (one path or many) as strings."""
    if files is None:
        return []
    if isinstance(files, (str, Path)):
        files = [files]
    return [str(p) for p in files]


def estimate_event(acc1a_files, sca1b_files=(), *, config=None, start=None, stop=None, clk1b_files=()) -> dict:
    """CoM offset of one calibration event from its Level-1 files, without the workflow.

    The ACC1A over [start, stop] (GPS time where CLK1B is given), the sub-manoeuvre windows found
    in its angular accelerations as the workflow's ``windows`` step finds them, the event
    prepared as 01_filter does (gaps and thruster pulses bridged, band-passed), the noise PSD
    outside the windows as in 02_spectra, and the solution of 03_estimate
    (:func:`cmoffset.event.solve_event`): the ACC solution, and the SCA1B one when SCA1B files
    are given. The whole span is searched for windows (the workflow searches the SCE's campaign
    span only): give ``start``/``stop`` about 30 min around the manoeuvres, so that the
    filters settle before the first window and the noise PSD has data outside them. Thruster
    pulses come from the ACC detector (the workflow uses THR1B where the archives hold it).

    Parameters
    ----------
    acc1a_files : str, Path or sequence of them
        The event's ACC1A files, daily, in the flight layout or the simulator's
        (:func:`cmoffset.io.read_acc1a_files`).
    sca1b_files : str, Path or sequence of them, optional
        SCA1B files of the same days, for the attitude-based solution (paper §2.2); default none.
    config : None, dict, str or Path, optional
        None: the schema's defaults; a dict or a YAML file: merged over them and validated
        (:func:`library_config`).
    start, stop : float or str, optional
        The span read and searched: GPS seconds past J2000, or ISO 8601 times on the GPS
        scale (:func:`cmoffset.timeutil.iso_to_gps`); default the span of the data.
    clk1b_files : str, Path or sequence of them, optional
        CLK1B files of the same days: ACC1A receiver time -> GPS time, as the workflow does
        where the archives hold CLK1B. Without them the times stay receiver time (tens of ms
        off GPS, a warning says so); SCA1B is in GPS time.

    Returns
    -------
    dict
        The mapping the workflow writes as estimate.json (docs/outputs.md): ``event_id``,
        ``satellite``, ``epoch`` and ``epoch_iso`` (GPS), ``simulated`` (a file carries the
        simulator's mark), ``provenance`` (``source`` "files", ``level1`` identities of every
        file read, ``config_digest``, ``code``), ``status``, ``acc`` (``d_srf_um``,
        ``sigma_srf_um``, ``sigma_total_srf_um``, ``status``, the windows, ...) and ``sca1b``
        (None without SCA1B files). JSON-serialisable
        (:func:`cmoffset.event.write_estimate_json` writes it).

    Raises
    ------
    cmoffset.errors.CmoffsetError
        No ACC1A file given, ``start``/``stop`` not a time or stop <= start, no ACC1A data in
        [start, stop].
    cmoffset.errors.Level1FormatError
        An unreadable Level-1 file (file and line named, from the readers).
    FileNotFoundError
        A file does not exist.
    cmoffset.errors.EstimationError
        No sub-manoeuvre window in the span.
    cmoffset.errors.ConfigError
        A bad config (:func:`library_config`).
    """
    from cmoffset.errors import CmoffsetError, EstimationError
    from cmoffset.event.datasets import solve_event
    from cmoffset.estimator.prepare import noise_psd_outside_windows, prepare_event
    from cmoffset.estimator.windows import detect_windows
    from cmoffset.identity import file_identity
    from cmoffset.io import marked_simulated, read_acc1a_files, read_sca1b_files
    from cmoffset.timeutil import gps_to_iso
    from cmoffset.steps.provenance import code_version, digest

    cfg = library_config(config)
    acc_paths = _paths(acc1a_files)
    sca_paths = _paths(sca1b_files)
    clk_paths = _paths(clk1b_files)
    if not acc_paths:
        raise CmoffsetError("estimate_event: no ACC1A file given (acc1a_files is empty)")
    t0, t1 = _gps(start, "start"), _gps(stop, "stop")
    if t0 is not None and t1 is not None and t1 <= t0:
        raise CmoffsetError(f"estimate_event: stop {gps_to_iso(t1)} is not after start {gps_to_iso(t0)} (GPS)")
    acc = read_acc1a_files(acc_paths, t0, t1, clk1b=clk_paths or None)
    what = f"{len(acc_paths)} ACC1A file(s) ({Path(acc_paths[0]).name}{', ...' if len(acc_paths) > 1 else ''})"
    if acc.sizes.get("time", 0) == 0:
        span = (f" between {gps_to_iso(t0) if t0 is not None else 'their start'} and "
                f"{gps_to_iso(t1) if t1 is not None else 'their end'} GPS") if (t0, t1) != (None, None) else ""
        raise CmoffsetError(f"estimate_event: no ACC1A data in {what}{span}")
    time = acc["time"].values
    t0 = float(time[0]) if t0 is None else t0
    t1 = float(time[-1]) if t1 is None else t1
    windows = detect_windows(acc, [(t0, t1)], cfg)
    if len(windows) == 0:
        raise EstimationError(f"estimate_event: no sub-manoeuvre window in the ACC1A angular accelerations "
                              f"between {gps_to_iso(t0)} and {gps_to_iso(t1)} GPS ({what}, "
                              f"{acc.sizes['time']} samples; threshold windows.min_snr "
                              f"{cfg['windows']['min_snr']})")
    log.info("%d windows (%s)", len(windows), ", ".join(windows["kind"]))
    prepared = prepare_event(acc, windows, cfg)
    f_hz, psd, _, _ = noise_psd_outside_windows(prepared, windows, cfg)
    sca = read_sca1b_files(sca_paths, t0, t1) if sca_paths else None
    solution = solve_event(prepared, windows, cfg, sca_ds=sca, noise_psd=(f_hz, psd) if psd is not None else None)
    epoch = 0.5 * (t0 + t1)
    files = {"ACC1A": acc_paths, "CLK1B": clk_paths, "SCA1B": sca_paths}
    base = {"event_id": solution["event_id"], "satellite": str(acc.attrs.get("satellite", solution["satellite"])),
            "epoch": epoch, "epoch_iso": gps_to_iso(epoch),
            "simulated": any(marked_simulated(p) for v in files.values() for p in v),
            "provenance": {"source": {"source": "files"},
                           "level1": {k: [file_identity(p) for p in v] for k, v in files.items() if v},
                           "config_digest": digest(cfg), "code": code_version()}}
    # as the workflow's envelope (cmoffset.steps.pipeline.event_result): the solution's own
    # keys (its epoch: mid-windows) over the envelope's, and the event's status
    return {**base, **solution, "status": solution.get("status", (solution.get("acc") or {}).get("status", "ok"))}
