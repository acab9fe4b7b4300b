"""The per-event steps behind the notebooks (01_filter, 02_spectra, 03_estimate, 04_aggregate).

Notebooks stay thin: they load an :class:`EventContext`, call one step, plot. Each step
writes its output file atomically, so a failed run leaves nothing half-written.
"""

from __future__ import annotations

import json
import logging
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from .atomic import part_file, write_json_atomic
from .config import load_validated_config
from .errors import CmoffsetError

log = logging.getLogger(__name__)

AXES = ["x", "y", "z"]


def write_netcdf_atomic(ds: xr.Dataset, path) -> Path:
    """NetCDF (h5netcdf engine) written to a temp file and renamed."""
    path = Path(path)
    tmp = part_file(path)
    clean = ds.copy()
    for k, v in list(clean.attrs.items()):  # netCDF attrs: numbers, strings, 1-D arrays
        if isinstance(v, (dict, list, tuple)) and not (isinstance(v, (list, tuple)) and all(isinstance(i, (int, float)) for i in v)):
            clean.attrs[k] = json.dumps(v, default=float)
        elif isinstance(v, bool):
            clean.attrs[k] = int(v)
        elif v is None:
            clean.attrs[k] = ""
    try:
        clean.to_netcdf(tmp, engine="h5netcdf")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def load_used_config(config_path) -> dict:
    """A whole config file (config.yaml, or a run's results/config.used.yaml), validated."""
    return load_validated_config(config_path)


def notebook_config(step: str, config_json: str = "", config_file=None, overrides: dict | None = None):
    """The config a notebook step reads: the JSON its rule passed (exactly what the rule tracks
    in ``params:``), or, run by hand, the step's subset of ``config_file`` (+ ``overrides``).
    Either way a :class:`cmoffset.provenance.ScopedConfig` that refuses undeclared keys."""
    from .config import load_config
    from .provenance import canonical_json, scoped_config, step_config

    if config_json:
        return scoped_config(step, config_json)
    cfg = load_config(config_file, overrides) if config_file else load_config(overrides=overrides)
    return scoped_config(step, canonical_json(step_config(cfg, step)))


def failure_reason(exc: BaseException) -> str:
    """One line for a per-event failure recorded as data (status "failed")."""
    return f"{type(exc).__name__}: {exc}".splitlines()[0][:500]


@dataclass
class EventContext:
    """Everything a per-event notebook needs: config, the event's inputs and windows, where its
    figures go. Built from the paths its rule passes (:meth:`load`)."""

    cfg: dict
    event_id: str
    inputs: dict
    windows: pd.DataFrame
    figures_dir: Path
    windows_status: dict = field(default_factory=dict)
    _cache: dict = field(default_factory=dict, repr=False)

    @classmethod
    def load(cls, cfg, event_id, inputs_json, windows_csv, figures_dir, windows_json=None) -> "EventContext":
        inputs_path = Path(inputs_json)
        if not inputs_path.exists():
            raise CmoffsetError(f"{inputs_path}: missing (has the fetch step run for {event_id}?)")
        inputs = json.loads(inputs_path.read_text())
        wpath = Path(windows_csv)
        windows = (pd.read_csv(wpath) if wpath.exists()
                   else pd.DataFrame(columns=["kind", "axis", "start", "stop", "score"]))
        wstatus = json.loads(Path(windows_json).read_text()) if windows_json and Path(windows_json).exists() else {}
        return cls(cfg, event_id, inputs, windows, Path(figures_dir), wstatus)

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
            return "no_data", "missing days: " + ", ".join(self.inputs.get("missing_days", []))
        if self.windows_status.get("status", "ok") != "ok":
            return self.windows_status["status"], self.windows_status.get("reason", "")
        if len(self.windows) == 0:
            return "no_windows", "no sub-manoeuvre window found in the ACC1A angular accelerations"
        return "ok", ""

    @property
    def has_data(self) -> bool:
        return self.status[0] == "ok"

    def figure_stem(self, stem) -> Path:
        return self.figures_dir / stem

    def save_figure(self, fig, stem):
        """Per-event figure, PNG and PDF (the rule's declared outputs)."""
        from .plots import save_figure

        return save_figure(fig, self.figure_stem(stem), formats=("png", "pdf"))

    def placeholder_figure(self, stem, why: str):
        """A declared figure that this event cannot draw: a page that says why."""
        from .plots import placeholder_figure

        placeholder_figure(self.figure_stem(stem), f"{self.event_id} {stem}: {why}")

    def describe(self) -> str:
        from .timeutil import gps_to_iso

        kinds = ", ".join(self.windows["kind"]) if len(self.windows) else "none"
        src = self.source.get("source", "?")
        return (f"{self.event_id}: {gps_to_iso(self.inputs['start_gps'])} – {gps_to_iso(self.inputs['stop_gps'])} GPS, "
                f"{len(self.inputs.get('days', []))} day(s), status {self.status[0]}, "
                f"{len(self.windows)} windows ({kinds}), source {src}"
                f"{' [SIMULATED]' if self.simulated else ''}")

    def level1_files(self, product: str) -> list[str]:
        """The event's files of ``product``, each checked against the identity recorded at fetch."""
        from .provenance import verified_inputs

        return verified_inputs(self.inputs, product)

    def acc(self) -> xr.Dataset:
        """ACC1A over the event (bracket ± pad), read once."""
        if "acc" not in self._cache:
            from .io import read_acc1a_files

            pad = self.cfg["events"]["pad_s"]
            self._cache["acc"] = read_acc1a_files(self.level1_files("ACC1A"),
                                                  self.inputs["start_gps"] - pad, self.inputs["stop_gps"] + pad)
        return self._cache["acc"]

    def sca(self) -> xr.Dataset | None:
        """SCA1B over the event, or None when absent or disabled."""
        if not self.cfg.get("sca1b", {}).get("enabled", True) or not self.inputs["files"].get("SCA1B"):
            return None
        if "sca" not in self._cache:
            from .io import read_sca1b_files

            pad = self.cfg["events"]["pad_s"]
            self._cache["sca"] = read_sca1b_files(self.level1_files("SCA1B"),
                                                  self.inputs["start_gps"] - pad, self.inputs["stop_gps"] + pad)
        return self._cache["sca"]

    def provenance(self) -> dict:
        """Where this event's results come from: source, Level-1 identities, config, code."""
        from .provenance import code_version, digest

        return {"source": self.source, "level1": self.inputs.get("identities", {}),
                "config_digest": digest(self.cfg), "code": code_version()}


def figure_window(ctx: EventContext, kind: str, last: bool = False):
    """The window the paper's figures show: the first high-latitude roll (Fig. 2, 3) and the
    low-latitude pitch (Fig. 4, 5). The ACC alone does not tell latitude; in the GRACE-FO
    scheme the low-latitude pitch follows the two high-latitude ones, so it is the last pitch."""
    w = ctx.windows[ctx.windows["kind"] == kind].sort_values("start")
    if w.empty:
        return None
    return w.iloc[-1 if last else 0]


def window_series(ds: xr.Dataset, window, var: str, margin_s: float = 30.0):
    """(t, detrended raw, filtered) of `var` around a window, for Fig. 3-5."""
    from .filters import detrend

    sel = ds.sel(time=slice(window["start"] - margin_s, window["stop"] + margin_s))
    raw = detrend(sel[var].values, "linear", axis=0)
    return sel["time"].values, raw, sel[f"{var}_filtered"].values


def filter_step(ctx: EventContext, out_path) -> xr.Dataset:
    """01_filter: the filtered event (paper §2.1) -> ``out_path`` (filtered.nc).

    An event that cannot be filtered gets a filtered.nc with ``status`` and ``reason`` attrs
    (a failure recorded as data: the aggregate marks the event)."""
    from .prepare import prepare_event

    status, reason = ctx.status
    ds = None
    if status == "ok":
        try:
            ds = prepare_event(ctx.acc(), ctx.windows, ctx.cfg)
        except Exception as exc:   # recorded as data, with the traceback in the log
            log.exception("%s: filtering failed", ctx.event_id)
            ds, status, reason = None, "failed", failure_reason(exc)
    if ds is None:
        ds = xr.Dataset()
    ds.attrs.update(event_id=ctx.event_id, status=status, reason=reason, simulated=int(ctx.simulated),
                    source=ctx.source.get("source", ""))
    write_netcdf_atomic(ds, out_path)
    return ds


def spectra_step(ctx: EventContext, filtered: xr.Dataset, out_path) -> xr.Dataset:
    """02_spectra: PSD before/after filtering in the first roll (Fig. 2) and the noise PSD of
    the linear accelerations outside the windows (for the Cramér–Rao bound) -> spectra.nc."""
    status, reason = filtered.attrs.get("status", "ok"), filtered.attrs.get("reason", "")
    out = xr.Dataset(attrs={"event_id": ctx.event_id, "status": status, "reason": reason})
    if status == "ok" and "lin_acc_filtered" in filtered:
        try:
            out = _spectra(ctx, filtered, out)
        except Exception as exc:
            log.exception("%s: spectra failed", ctx.event_id)
            out = xr.Dataset(attrs={"event_id": ctx.event_id, "status": "failed", "reason": failure_reason(exc)})
    write_netcdf_atomic(out, out_path)
    return out


def _spectra(ctx: EventContext, filtered: xr.Dataset, out: xr.Dataset) -> xr.Dataset:
    from scipy.signal import welch

    from .filters import detrend

    fs = float(ctx.acc().attrs.get("sampling_hz", 10.0))
    w = figure_window(ctx, "roll")
    if w is None:
        w = ctx.windows.sort_values("start").iloc[0]
    sel = filtered.sel(time=slice(w["start"], w["stop"]))
    raw = detrend(sel["lin_acc"].values, "linear", axis=0)
    flt = sel["lin_acc_filtered"].values
    ok = np.all(np.isfinite(flt), axis=1)
    nper = min(1024, int(ok.sum()))
    f, p_raw = welch(raw[ok], fs=fs, nperseg=nper, axis=0, detrend=False)
    _, p_flt = welch(flt[ok], fs=fs, nperseg=nper, axis=0, detrend=False)
    out = out.assign_coords(freq=f, axis=AXES)
    out["psd_before"] = (("freq", "axis"), p_raw, {"units": "(m/s2)^2/Hz"})
    out["psd_after"] = (("freq", "axis"), p_flt, {"units": "(m/s2)^2/Hz"})
    out.attrs["window"] = f"{w['kind']} {w['start']:.1f}–{w['stop']:.1f} GPS s"
    nf, npsd = noise_psd_outside_windows(ctx.acc(), ctx.windows, ctx.cfg)
    if nf is not None:
        out = out.assign_coords(noise_freq=nf)
        out["noise_psd"] = (("noise_freq", "axis"), npsd, {"units": "(m/s2)^2/Hz",
                            "long_name": "linear acceleration noise PSD outside the sub-manoeuvres (AF)"})
    return out


def noise_psd_outside_windows(acc: xr.Dataset, windows: pd.DataFrame, cfg: dict, nperseg: int = 2048):
    """Welch PSD of the detrended linear accelerations in stretches free of any window (± guard)."""
    from scipy.signal import welch

    t = acc["time"].values
    guard = cfg["estimate"].get("guard_s", 120.0)
    free = np.ones(t.size, bool)
    for _, w in windows.iterrows():
        free &= ~((t > w["start"] - guard) & (t < w["stop"] + guard))
    # runs of consecutive free samples without gaps
    edges = np.flatnonzero(np.diff(np.r_[0, free.astype(int), 0]))
    psds, weights, f = [], [], None
    for a, b in zip(edges[::2], edges[1::2]):
        if b - a < nperseg:
            continue
        x = acc["lin_acc"].values[a:b]
        f, p = welch(x, fs=10.0, nperseg=nperseg, axis=0, detrend="linear")
        psds.append(p)
        weights.append(b - a)
    if not psds:
        return None, None
    return f, np.average(np.stack(psds), axis=0, weights=weights)


def estimate_step(ctx: EventContext, filtered: xr.Dataset, spectra: xr.Dataset, out_path) -> dict:
    """03_estimate: the ACC-only and SCA1B solutions of the event -> estimate.json.

    The result records where it comes from (``provenance``: source, the sha256 of every
    Level-1 file read, config digest, code version); a failure is recorded as data."""
    from .estimate import solve_event
    from .timeutil import gps_to_iso

    base = {"event_id": ctx.event_id, "satellite": ctx.inputs["satellite"],
            "epoch": 0.5 * (ctx.inputs["start_gps"] + ctx.inputs["stop_gps"]),
            "epoch_iso": gps_to_iso(0.5 * (ctx.inputs["start_gps"] + ctx.inputs["stop_gps"])),
            "simulated": ctx.simulated, "provenance": ctx.provenance()}
    status = filtered.attrs.get("status", "ok")
    if status != "ok":
        result = {**base, "status": status, "reason": filtered.attrs.get("reason", ""),
                  "missing_days": ctx.inputs.get("missing_days", [])}
    else:
        try:
            noise = None
            if "noise_psd" in spectra:
                noise = (spectra["noise_freq"].values, spectra["noise_psd"].values)
            result = solve_event(filtered, ctx.windows, ctx.cfg, sca_ds=ctx.sca(), event_id=ctx.event_id,
                                 noise_psd=noise)
            result = {**base, **result,
                      "status": result.get("status", result.get("acc", {}).get("status", "ok"))}
        except Exception as exc:
            log.exception("%s: estimation failed", ctx.event_id)
            result = {**base, "status": "failed", "reason": failure_reason(exc)}
    write_json_atomic(out_path, result)
    return result


def estimate_summary(result: dict) -> pd.DataFrame:
    """d and σ of each method (SRF, µm) as a small table."""
    rows = []
    for m in ("acc", "sca1b"):
        sol = result.get(m)
        if not sol:
            continue
        d = sol.get("d_srf_um") or [np.nan] * 3
        s = sol.get("sigma_srf_um") or [np.nan] * 3
        sp = sol.get("sigma_paper_srf_um") or [np.nan] * 3
        crb = sol.get("crb_srf_um") or [np.nan] * 3
        for i, a in enumerate("XYZ"):
            rows.append({"method": m, "axis": a, "d_um": d[i], "sigma_um": s[i], "sigma_paper_um": sp[i],
                         "crb_um": crb[i], "status": sol.get("status")})
    return pd.DataFrame(rows)


def residual_table(result: dict) -> pd.DataFrame:
    """Per-window residual RMS and use of each window (acc solution)."""
    sol = result.get("acc") or {}
    rows = [dict(w, used=True) for w in sol.get("windows_used", [])]
    rows += [dict(w, used=False) for w in sol.get("windows_dropped", [])]
    return pd.DataFrame(rows)


def angular_acceleration_comparison(ctx: EventContext, filtered: xr.Dataset):
    """(t, ACC ω̇, SCA1B ω̇) in AF, both filtered alike, over the low-latitude pitch (Fig. 5)."""
    from .attitude import sca1b_angular_acceleration_af

    sca = ctx.sca()
    w = figure_window(ctx, "pitch", last=True)
    if sca is None or w is None or "ang_acc_filtered" not in filtered:
        return None
    sel = filtered.sel(time=slice(w["start"] - 30.0, w["stop"] + 30.0))
    sca_dot = sca1b_angular_acceleration_af(sca, filtered, ctx.cfg, filtered["time"].values)
    sca_sel = sca_dot.sel(time=sel["time"])
    return sel["time"].values, sel["ang_acc_filtered"].values, sca_sel.values
