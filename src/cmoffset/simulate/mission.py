"""The simulated GRACE-FO mission (`source: synthetic`): 25 CoM-calibration events per
satellite of `satellites` (C, and D if configured) written as the real archive tree, an SOE
file and the truth.

    out_dir/Level-1A/JPL/INSTRUMENT/RL04/YYYY/gracefo_1A_YYYY-MM-DD_RL04.ascii.noLRI.tgz  (ACC1A)
    out_dir/Level-1B/JPL/INSTRUMENT/RL04/YYYY/gracefo_1B_YYYY-MM-DD_RL04.ascii.noLRI.tgz  (SCA1B, MAG1B)
    out_dir/TN-01_SOE.txt
    out_dir/truth.json          (written last: its presence marks a complete mission)

Each daily file holds only the data the events need (CMCAL bracket +- simulation.pad_s),
and its header's time_coverage says so. Files are written with the `cmoffset.io` and
`cmoffset.soe` writers only, each atomically.

Event calendar (paper section 3.4): the first event on 2018-06-06 (the paper's figures),
roughly every 6 weeks until mid-2020, then about every 6 months until 2023-10. CoM
history: d0 = (+97, -99, +45) um SRF at the first event, a slow linear drift (simulation.
drift_um_per_yr) and the trims of paper Table 2 (cfg["trims_files"]["C"], amount = change of d).
Special cases: one event spans midnight UTC (two daily files), one has a gap of a few
seconds of ACC1A epochs inside a sub-manoeuvre, one an attitude-thruster pulse inside a
sub-manoeuvre, one is split into two CMCAL brackets in the SOE.

Instrument: the ACC scale factors (and the angular axes' misalignment) are drawn once for
the mission (mission_instrument) and recorded in truth.json "instrument"; the other options
of the `simulation:` section go to every EventSpec (event_options). config.yaml gives the
demo; config/simulation_harsh.yaml is the overlay with every hard case at once.

GRACE-FO D (when `satellites` holds it): each event of C is followed by one of D a day or two
later (a later UTC day: the daily archives hold one event each), with D's own CoM history
(D0_UM_D, the drift, cfg["trims_files"]["D"]), its own instrument draw and random streams (C's
events are the same with or without D). D's accelerometer degraded about a month after launch
(paper section 1.1): from ACC_DEGRADED_FROM_GPS on, its ACC noise is multiplied by
simulation.acc_degraded_noise_scale (the paper gives no level; 1 = not modelled). The SOE then
holds D's brackets, VCMs and trims in place of the placeholder calibrations of "the other
satellite" that a C-only mission lists.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import logging
import shutil
import tempfile
import time as _time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from ..config import with_defaults
from ..errors import ConfigError
from ..timeutil import days_spanned, gps_to_iso, utc_to_gps
from .event import simulate_event

log = logging.getLogger(__name__)

# nominal event days (UTC); the first is fixed, the others are moved by a few days at random
NOMINAL_EVENT_DAYS = (
    "2018-06-06", "2018-07-05", "2018-08-09", "2018-09-13", "2018-10-18", "2018-11-22",
    "2019-02-21", "2019-04-04", "2019-05-16", "2019-06-27", "2019-08-08", "2019-09-19",
    "2019-10-31", "2019-12-12", "2020-01-23", "2020-03-05", "2020-04-16", "2020-05-28",
    "2020-11-26", "2021-05-27", "2021-11-25", "2022-05-26", "2022-11-24", "2023-05-25",
    "2023-10-12",
)
D0_UM = (97.0, -99.0, 45.0)            # SRF, at the first event (before the 2018-07 trims)
DRIFT_UM_PER_YR = (8.0, -2.0, 9.0)     # brings x, z back to ~113 / ~32 um before the 2020 trims
SPECIAL = {"midnight": 2, "gap": 4, "thruster": 6, "split_bracket": 9}
MTQ_GAIN_AM2_PER_MA = 0.25             # MAG1B torquer current = dipole / gain (assumed)
YEAR_S = 365.25 * 86400.0
D0_UM_D = (-62.0, 48.0, 85.0)          # GRACE-FO D, SRF, at its first event (assumed: no published value)
LAUNCH_GPS = utc_to_gps("2018-05-22")
ACC_DEGRADED_FROM_GPS = LAUNCH_GPS + 30 * 86400.0   # D's ACC: degraded a month after launch (paper 1.1)


def read_trims(path) -> pd.DataFrame:
    """The CoM trims table (paper Table 2 format) with GPS times.

    Parameters
    ----------
    path : str or path-like
        CSV with the columns date, axis, amount_um, frame (``#`` lines are comments); axis
        X, Y or Z, frame SRF, amount_um the commanded change of d (µm).

    Returns
    -------
    trims : pandas.DataFrame
        The table, axis upper-cased, with a column ``t_gps``: the start of the UTC day of
        ``date``, GPS seconds past J2000.

    Raises
    ------
    ValueError
        If a column is missing, or a row has an axis other than X/Y/Z or a frame other
        than SRF.
    """
    df = pd.read_csv(path, comment="#", skipinitialspace=True)
    need = {"date", "axis", "amount_um", "frame"}
    if not need <= set(df.columns):
        raise ValueError(f"{path}: columns {sorted(df.columns)} (expected {sorted(need)})")
    df["axis"] = df["axis"].str.strip().str.upper()
    bad = df[~df["axis"].isin(["X", "Y", "Z"]) | (df["frame"].str.strip().str.upper() != "SRF")]
    if len(bad):
        raise ValueError(f"{path}: rows {list(bad.index + 1)} need axis X/Y/Z and frame SRF")
    df["t_gps"] = [utc_to_gps(str(d)) for d in df["date"]]
    return df


def com_offset_um(t_gps: float, t_first: float, trims: pd.DataFrame, d0_um=D0_UM,
                  drift_um_per_yr=DRIFT_UM_PER_YR) -> np.ndarray:
    """True CoM offset at t: d0 + drift (t - t_first) + every trim at or before t.

    Parameters
    ----------
    t_gps : float
        Time, GPS seconds past J2000.
    t_first : float
        Epoch of ``d0_um`` (the first event), GPS seconds past J2000.
    trims : pandas.DataFrame
        Trims as returned by `read_trims` (``t_gps``, ``axis``, ``amount_um``).
    d0_um : array_like, shape (3,), optional
        Offset at ``t_first``, SRF, µm; default `D0_UM` (GRACE-FO C).
    drift_um_per_yr : array_like, shape (3,), optional
        Linear drift, SRF, µm per year of 365.25 days; default `DRIFT_UM_PER_YR`.

    Returns
    -------
    d_um : ndarray, shape (3,)
        CoM offset relative to the proof mass, SRF X, Y, Z, µm.
    """
    d = np.asarray(d0_um, float) + np.asarray(drift_um_per_yr, float) * (t_gps - t_first) / YEAR_S
    for _, tr in trims.iterrows():
        if tr["t_gps"] <= t_gps:
            d["XYZ".index(tr["axis"])] += float(tr["amount_um"])
    return d


def mission_instrument(sim: dict, rng) -> dict:
    """The accelerometer's constant instrument errors, drawn once per mission (not per event).

    Scale-factor errors s (measured = (1 + s) true, per AF axis): `lin_scale` /
    `ang_scale` if given, else Gaussian draws of sd `lin_scale_sigma` / `ang_scale_sigma`
    (drawn either way, so the random stream does not depend on the config); the angular
    axes are misaligned by the rotation vector `ang_misalign_mrad` (AF).

    Parameters
    ----------
    sim : dict
        The ``simulation:`` config section (missing keys take the schema's defaults).
    rng : numpy.random.Generator
        Random generator of the mission's instrument.

    Returns
    -------
    instrument : dict
        ``lin_scale_af`` and ``ang_scale_af`` (lists of 3, dimensionless, AF x, y, z) and
        ``ang_misalign_af_rad`` (list of 3, rad, AF).
    """
    sim = with_defaults({"simulation": sim}, "simulation")
    out = {}
    for kind in ("lin", "ang"):
        draw = rng.normal(0.0, float(sim[f"{kind}_scale_sigma"]), 3)   # always drawn: stable stream
        given = sim[f"{kind}_scale"]
        out[f"{kind}_scale_af"] = [float(v) for v in (given if given is not None else draw)]
    out["ang_misalign_af_rad"] = [float(v) * 1e-3 for v in sim["ang_misalign_mrad"]]
    return out


def event_options(sim: dict) -> dict:
    """EventSpec fields set from the ``simulation:`` config section (issue 10 options).

    Parameters
    ----------
    sim : dict
        The ``simulation:`` config section (missing keys take the schema's defaults).

    Returns
    -------
    options : dict
        ``mtq_rise_s``, ``mtq_tau_s``, ``eclipse_near_window``, ``eclipse_near_window_s``, ``sca_mode``,
        ``srp_m_s2``, ``span_h`` (tuple or None) and ``coupling_m_s2_per_Am2`` (3x3 tuple or
        None), as `EventSpec` takes them.
    """
    sim = with_defaults({"simulation": sim}, "simulation")
    opts = {
        "mtq_rise_s": float(sim["mtq_rise_s"]),
        "mtq_tau_s": float(sim["mtq_tau_s"]),
        "eclipse_near_window": bool(sim["eclipse_near_window"]),
        "eclipse_near_window_s": float(sim["eclipse_near_window_s"]),
        "sca_mode": str(sim["sca_mode"]),
        "srp_m_s2": float(sim["srp_m_s2"]),
    }
    span = sim["span_h"]
    opts["span_h"] = None if span is None else tuple(float(v) for v in span)
    cpl = sim["coupling_m_s2_per_Am2"]
    opts["coupling_m_s2_per_Am2"] = None if cpl is None else tuple(tuple(float(v) for v in row) for row in cpl)
    return opts


def plan_mission(cfg: dict, n_events: int | None = None):
    """Event specs, per-event seeds and the mission-level random generator.

    GRACE-FO C's calendar follows `NOMINAL_EVENT_DAYS` (the first day fixed, the others
    moved by -3..+3 days), each event starting at a random hour that keeps the bracket and
    its padding within the UTC day (except the event of ``SPECIAL["midnight"]``, started
    at 22:00-22:30 UTC); its CoM follows `com_offset_um` with C's trims. When
    ``cfg["satellites"]`` holds D, D's events follow (`plan_satellite_d`); C's plan is drawn
    whether or not C is simulated.

    Parameters
    ----------
    cfg : dict
        The configuration: ``simulation`` (seed, n_events, pad_s, d0_um, drift_um_per_yr,
        noise levels and the issue 10 options), ``satellites``, ``trims_files`` and
        ``af_to_srf``.
    n_events : int, optional
        Number of events per satellite; default None: ``simulation.n_events``.

    Returns
    -------
    specs : list of dict
        `EventSpec` fields per event, C's events first then D's.
    seeds : list of numpy.random.SeedSequence
        One seed sequence per spec.
    rng : numpy.random.Generator
        The mission-level generator (C's SOE records draw from it).
    trims_by_sat : dict
        Satellite letter -> trims table (`read_trims`).

    Raises
    ------
    ValueError
        If n_events is not in 1..25, if ``simulation.span_h`` with ``pad_s`` does not fit in
        one UTC day, or a trims file is malformed (`read_trims`).
    cmoffset.errors.ConfigError
        If ``trims_files`` has no ``C`` entry (the calendar follows C's trims).
    """
    sim = with_defaults(cfg, "simulation")
    seed = int(sim["seed"])
    n = int(n_events if n_events is not None else sim["n_events"])
    if not 1 <= n <= len(NOMINAL_EVENT_DAYS):
        raise ValueError(f"simulation.n_events: {n} (expected 1..{len(NOMINAL_EVENT_DAYS)})")
    sats = [str(s) for s in cfg.get("satellites", ["C"])]
    ss = np.random.SeedSequence(seed)
    mission_ss, *event_ss = ss.spawn(1 + len(NOMINAL_EVENT_DAYS))
    rng = np.random.default_rng(mission_ss)
    instrument = mission_instrument(sim, np.random.default_rng(ss.spawn(1)[0]))
    options = event_options(sim)
    from ..config import resolve_path

    trims_by_sat = {s: read_trims(resolve_path(cfg["trims_files"][s])) for s in sats}
    # C's calendar is always drawn (D follows it), with C's trims whether or not C is simulated
    if "C" not in cfg["trims_files"]:
        raise ConfigError("trims_files.C: missing (the simulated calendar follows GRACE-FO C's trims, "
                          "paper Table 2, even when only D is simulated; e.g. config/trims_gracefo_c.csv)")
    trims = trims_by_sat["C"] if "C" in sats else read_trims(resolve_path(cfg["trims_files"]["C"]))
    d0 = sim["d0_um"]
    drift = sim["drift_um_per_yr"]
    pad = float(sim["pad_s"])
    # start hour: the event (bracket +- pad) within its UTC day; a long event (span_h) needs
    # ~0.5 h before its first window and up to ~1 h of slot search beyond its nominal span
    if options["span_h"] is None:
        hours = (2.0, 12.0)
    else:
        hours = (pad / 3600.0 + 0.25, 24.0 - pad / 3600.0 - options["span_h"][1] - 1.5)
        if hours[1] <= hours[0]:
            raise ValueError(f"simulation.span_h {list(options['span_h'])} with pad_s {pad:g}: an event does not "
                             f"fit in one UTC day")
    t_first = utc_to_gps("2018-06-06")
    specs = []
    for k, day in enumerate(NOMINAL_EVENT_DAYS[:n]):
        shift = 0 if k == 0 else int(rng.integers(-3, 4))
        d = _dt.date.fromisoformat(day) + _dt.timedelta(days=shift)
        if k == SPECIAL["midnight"]:
            hour = 22.0 + rng.uniform(0.0, 0.5)     # the event runs past 00:00 UTC
        else:
            hour = rng.uniform(*hours)               # bracket and pad stay within the day
        t0 = utc_to_gps(_dt.datetime(d.year, d.month, d.day)) + hour * 3600.0
        d_um = com_offset_um(t0, t_first, trims, d0, drift)
        specs.append({
            "start_gps": float(t0), "d_srf_m": tuple(float(v) * 1e-6 for v in d_um), "satellite": "C",
            "gap_inside_window": k == SPECIAL["gap"], "thruster_inside_window": k == SPECIAL["thruster"],
            "pad_s": pad, "af_to_srf": cfg.get("af_to_srf"),
            "noise_scale": float(sim["noise_scale"]),
            "lin_scale_af": tuple(instrument["lin_scale_af"]), "ang_scale_af": tuple(instrument["ang_scale_af"]),
            "ang_misalign_af_rad": tuple(instrument["ang_misalign_af_rad"]),
            **options,
        })
        if sim["sca_noise_urad"] is not None:
            specs[-1]["sca_noise_srf_rad"] = tuple(float(v) * 1e-6 for v in sim["sca_noise_urad"])
        if sim["sca_white_urad"] is not None:
            specs[-1]["sca_white_srf_rad"] = tuple(float(v) * 1e-6 for v in sim["sca_white_urad"])
    seeds = list(event_ss[:n])
    if "D" in sats:
        d_specs, d_seeds = plan_satellite_d(specs, cfg, trims_by_sat["D"], hours, t_first, drift)
    if "C" not in sats:
        specs, seeds = [], []
    if "D" in sats:
        specs, seeds = specs + d_specs, seeds + d_seeds
    return specs, seeds, rng, trims_by_sat


def plan_satellite_d(c_specs: list[dict], cfg: dict, trims_d: pd.DataFrame, hours, t_first: float, drift):
    """GRACE-FO D's events: one per event of C, 1 or 2 UTC days after it.

    2 days after C's event that runs past midnight, at a random hour like C's; D's CoM
    history `D0_UM_D` + drift + D's trims; D's own instrument draw; ACC noise times
    ``simulation.acc_degraded_noise_scale`` from `ACC_DEGRADED_FROM_GPS` on. Random
    streams of their own (seeded by (seed, 0xD)), so C's plan does not change. No gap or
    thruster pulse inside a window is simulated for D.

    Parameters
    ----------
    c_specs : list of dict
        C's event specs (from `plan_mission`); D's copy their other fields.
    cfg : dict
        The configuration (its ``simulation`` section).
    trims_d : pandas.DataFrame
        D's trims (`read_trims`).
    hours : tuple of 2 float
        Range of the start hour within the UTC day, h.
    t_first : float
        Epoch of `D0_UM_D`, GPS seconds past J2000.
    drift : array_like, shape (3,)
        CoM drift, SRF, µm per year.

    Returns
    -------
    specs : list of dict
        D's event specs, in C's order.
    seeds : list of numpy.random.SeedSequence
        One seed sequence per spec.
    """
    sim = with_defaults(cfg, "simulation")
    seed = int(sim["seed"])
    ss = np.random.SeedSequence([seed, 0xD])
    plan_ss, inst_ss, *event_ss = ss.spawn(2 + len(c_specs))
    rng = np.random.default_rng(plan_ss)
    instrument = mission_instrument(sim, np.random.default_rng(inst_ss))
    degraded = float(sim["acc_degraded_noise_scale"])
    specs = []
    for k, cs in enumerate(c_specs):
        c_day = _dt.date.fromisoformat(gps_to_iso(cs["start_gps"])[:10])
        shift = 2 if k == SPECIAL["midnight"] else int(rng.integers(1, 3))
        d = c_day + _dt.timedelta(days=shift)
        t0 = utc_to_gps(_dt.datetime(d.year, d.month, d.day)) + rng.uniform(*hours) * 3600.0
        d_um = com_offset_um(t0, t_first, trims_d, D0_UM_D, drift)
        spec = {**cs, "start_gps": float(t0), "d_srf_m": tuple(float(v) * 1e-6 for v in d_um), "satellite": "D",
                "gap_inside_window": False, "thruster_inside_window": False,
                "lin_scale_af": tuple(instrument["lin_scale_af"]), "ang_scale_af": tuple(instrument["ang_scale_af"]),
                "acc_noise_scale": degraded if t0 >= ACC_DEGRADED_FROM_GPS else 1.0}
        specs.append(spec)
    return specs, event_ss


# --- worker: one event -> its daily files ------------------------------------------------------


def _day_bounds(day: _dt.date):
    return utc_to_gps(day), utc_to_gps(day + _dt.timedelta(days=1))


def _mag1b_dataset(truth, rng) -> xr.Dataset:
    """1 Hz magnetometer (field in SRF + 50 nT noise, microtesla) and torquer currents (mA)."""
    s = truth["signals"]
    i1 = np.flatnonzero(np.abs(s["time"] - np.round(s["time"])) < 1e-6)
    b_uT = s["b_srf_T"][i1] * 1e6 + rng.normal(0.0, 0.05, (i1.size, 3))
    cur = np.zeros((i1.size, 6))
    m = s["m_srf"][i1]
    for j, col in enumerate((0, 1, 4)):        # A coils of torquers 1 (X), 2 (Y), 3 (Z): torque1A, 2A, 3A
        cur[:, col] = m[:, j] / MTQ_GAIN_AM2_PER_MA
    return xr.Dataset(
        {"mag": (("time", "axis"), b_uT), "mtq_current": (("time", "torquer"), cur)},
        coords={"time": s["time"][i1], "axis": ["x", "y", "z"],
                "torquer": ["1A", "2A", "1B", "2B", "3A", "3B"]},
    )


def _sign_flipped(q: np.ndarray, rng) -> tuple[np.ndarray, int]:
    """Flip the sign of a few random blocks of quaternions (q and -q are one rotation)."""
    q = q.copy()
    n = q.shape[0]
    nflip = 0
    for _ in range(int(rng.integers(2, 5))):
        if n < 10:
            break
        a = int(rng.integers(0, n - 1))
        b = min(n, a + int(rng.integers(60, 900)))
        q[a:b] *= -1.0
        nflip += 1
    return q, nflip


def simulate_and_write(job: dict) -> dict:
    """Simulate one event and write its daily ACC1A / SCA1B (/ MAG1B) archives.

    Each UTC day the simulated data touch gets its Level-1A and Level-1B archive (ACC1A;
    SCA1B with a few sign-flipped quaternion blocks and qual_rss in arcsec; MAG1B unless
    ``job["mag1b"]`` is false), built in a scratch directory under ``out_dir`` that is
    removed afterwards. Runs in a worker process of `generate_mission`.

    Parameters
    ----------
    job : dict
        ``spec`` (EventSpec fields), ``seed_seq`` (numpy.random.SeedSequence), ``out_dir``
        (the mission directory) and optionally ``mag1b`` (bool, default True).

    Returns
    -------
    truth : dict
        The event's truth from `simulate_event` (without the signals), plus ``files`` (per
        day: archive paths relative to out_dir, member names, coverage in GPS s, sample
        counts, sizes in bytes), ``n_sca_sign_flip_blocks`` and ``timing_s`` (s).
    """
    from . import level1 as l1

    t_start = _time.perf_counter()
    rng = np.random.default_rng(job["seed_seq"])
    spec = dict(job["spec"], keep_signals=True)
    acc, sca, truth = simulate_event(spec, rng)
    t_sim = _time.perf_counter() - t_start
    out = Path(job["out_dir"])
    sat = spec["satellite"]
    wrng = np.random.default_rng(rng.integers(2**63))
    mag = _mag1b_dataset(truth, wrng) if job.get("mag1b", True) else None
    files, n_flips = [], 0
    tmp = Path(tempfile.mkdtemp(prefix=f".sim_{truth['event_id']}_", dir=out))
    try:
        for day in days_spanned(truth["sim_start"], truth["sim_stop"]):
            lo, hi = _day_bounds(day)
            a = acc.isel(time=(acc.time.values >= lo) & (acc.time.values < hi))
            s = sca.isel(time=(sca.time.values >= lo) & (sca.time.values < hi))
            if a.sizes["time"] == 0:
                continue
            s = s.copy()
            qf, nf = _sign_flipped(s["quat"].values, wrng)
            s["quat"] = (("time", "q"), qf)
            s["qual_rss"] = ("time", s["qual_rss"].values * 206264.806)   # rad -> arcsec
            n_flips += nf
            acc_name = l1.product_filename("ACC1A", day, sat)
            sca_name = l1.product_filename("SCA1B", day, sat)
            l1.write_acc1a(tmp / acc_name, a, satellite=sat, time_ref="G")
            l1.write_sca1b(tmp / sca_name, s, satellite=sat)
            members_1b = [tmp / sca_name]
            if mag is not None:
                mg = mag.isel(time=(mag.time.values >= lo) & (mag.time.values < hi))
                mag_name = l1.product_filename("MAG1B", day, sat)
                l1.write_mag1b(tmp / mag_name, mg, satellite=sat)
                members_1b.append(tmp / mag_name)
            p1a = out / l1.archive_relpath("1A", day)
            p1b = out / l1.archive_relpath("1B", day)
            l1.write_daily_archive(p1a, [tmp / acc_name])
            l1.write_daily_archive(p1b, members_1b)
            files.append({"day": day.isoformat(), "level1a": str(p1a.relative_to(out)),
                          "level1b": str(p1b.relative_to(out)), "acc1a": acc_name, "sca1b": sca_name,
                          "coverage_start": float(a.time.values[0]), "coverage_stop": float(a.time.values[-1]),
                          "n_acc": int(a.sizes["time"]), "n_sca": int(s.sizes["time"]),
                          "bytes_1a": p1a.stat().st_size, "bytes_1b": p1b.stat().st_size})
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    truth.pop("signals")
    truth["files"] = files
    truth["n_sca_sign_flip_blocks"] = n_flips
    truth["timing_s"] = {"simulate": t_sim, "total": _time.perf_counter() - t_start}
    return truth


# --- SOE --------------------------------------------------------------------------------------


def soe_records(events: list[dict], trims: pd.DataFrame, sat: str, rng, jpl_noise_um: float,
                other_simulated: bool = False):
    """SOE records of satellite ``sat`` for its simulated events.

    CMCAL brackets (split in two for the event of ``SPECIAL["split_bracket"]``), a VCM
    2-30 h after each event (truth + JPL noise), placeholder calibrations of the other
    satellite (left out when ``other_simulated``: its own records are written; the random
    draws are made either way), the trims (13:00 UTC on their day), other event types
    (KBRCAL, OCM) and deleted lines. Records ``soe_brackets`` and ``jpl_vcm`` into each
    event dict.

    Parameters
    ----------
    events : list of dict
        The satellite's event truths (from `simulate_and_write`), in time order; updated in
        place.
    trims : pandas.DataFrame
        The satellite's trims (`read_trims`).
    sat : str
        Satellite letter, "C" or "D".
    rng : numpy.random.Generator
        Random generator of the records.
    jpl_noise_um : float
        Standard deviation of the noise on JPL's VCM values, µm per axis.
    other_simulated : bool, optional
        The other satellite is simulated too (no placeholders); default False.

    Returns
    -------
    records : list of dict
        Sorted by time, each with ``time`` (GPS s), ``spacecraft``, ``event``, ``values``,
        ``comment`` and optionally ``deleted``, as `cmoffset.soe.write_soe` takes them.
    """
    sc = f"GRACE{sat}"
    other = "GRACED" if sat == "C" else "GRACEC"
    recs = [{"time": utc_to_gps("2018-05-22T20:00:00"), "spacecraft": sc, "event": "VCM",
             "values": [0.0, 0.0, 0.0], "comment": "pre-launch CoM in SRF"}]
    if not other_simulated:
        recs.append({"time": utc_to_gps("2018-05-22T20:00:00"), "spacecraft": other, "event": "VCM",
                     "values": [0.0, 0.0, 0.0], "comment": "pre-launch CoM in SRF"})
    placeholders = []
    for k, ev in enumerate(events):
        brackets = [(ev["start"], ev["stop"])]
        if k == SPECIAL["split_bracket"]:
            w = ev["windows"]
            gaps = [(w[i + 1]["start"] - w[i]["stop"], i) for i in range(len(w) - 1)]
            g, i = max(gaps)
            if g > 900.0:
                mid_a = float(np.floor(w[i]["stop"] + 300.0))
                mid_b = float(np.ceil(w[i + 1]["start"] - 300.0))
                brackets = [(ev["start"], mid_a), (mid_b, ev["stop"])]
        ev["soe_brackets"] = [list(b) for b in brackets]
        for a, b in brackets:
            recs.append({"time": a, "spacecraft": sc, "event": "CMCAL", "values": [1], "comment": "CoM calibration start"})
            recs.append({"time": b, "spacecraft": sc, "event": "CMCAL", "values": [0], "comment": "CoM calibration stop"})
        t_vcm = float(np.round(ev["stop"] + rng.uniform(2.0, 30.0) * 3600.0))
        noise = rng.normal(0.0, jpl_noise_um, 3)
        d_jpl = np.asarray(ev["d_srf_m"]) + noise * 1e-6
        ev["jpl_vcm"] = {"time": t_vcm, "d_srf_m": d_jpl.tolist(), "noise_um": noise.tolist()}
        recs.append({"time": t_vcm, "spacecraft": sc, "event": "VCM", "values": [float(f"{v:.7g}") for v in d_jpl],
                     "comment": "CoM in SRF after the calibration"})
        # the other satellite calibrates a day or two later (no data simulated for it)
        t_o = float(np.round(ev["start"] + rng.uniform(1.2, 2.5) * 86400.0))
        placeholders.append({"time": t_o, "spacecraft": other, "event": "CMCAL", "values": [1], "comment": "CoM calibration start"})
        placeholders.append({"time": t_o + 3 * 3600.0, "spacecraft": other, "event": "CMCAL", "values": [0], "comment": "CoM calibration stop"})
        placeholders.append({"time": t_o + 20 * 3600.0, "spacecraft": other, "event": "VCM",
                             "values": [float(f"{v:.7g}") for v in rng.normal(0, 40e-6, 3)], "comment": "CoM in SRF"})
        # unrelated events: orbit manoeuvres, ranging-system calibrations on both satellites
        if k % 3 == 1:
            t_x = float(np.round(ev["start"] - rng.uniform(3.0, 9.0) * 86400.0))
            recs.append({"time": t_x, "spacecraft": "GRACEX", "event": "KBRCAL", "values": [1], "comment": "KBR calibration"})
        if k % 4 == 2:
            t_x = float(np.round(ev["stop"] + rng.uniform(4.0, 9.0) * 86400.0))
            recs.append({"time": t_x, "spacecraft": sc, "event": "OCM", "values": [2, 0.0123],
                         "comment": "orbit control manoeuvre, delta-v m/s"})
        if k in (1, 7, 15):  # a deleted (superseded) record
            recs.append({"time": float(ev["start"] - 3600.0), "spacecraft": sc, "event": "CMCAL",
                         "values": [1], "comment": "superseded by a later entry", "deleted": True})
    for _, tr in trims.iterrows():
        t = float(tr["t_gps"]) + 13 * 3600.0
        recs.append({"time": t, "spacecraft": sc, "event": "CMTRIM", "values": ["XYZ".index(tr["axis"]) + 1, float(tr["amount_um"])],
                     "comment": f"CoM trim {tr['axis']} {float(tr['amount_um']):+.1f} um (axis 1=X 2=Y 3=Z)"})
    recs.append({"time": float(events[0]["start"] - 2 * 86400.0), "spacecraft": sc, "event": "VCM",
                 "values": [1.0, 2.0, 3.0], "comment": "erroneous entry", "deleted": True})
    if not other_simulated:
        recs += placeholders
    recs.sort(key=lambda r: r["time"])
    return recs


SOE_PREAMBLE = (
    "GRACE-FO Sequence of Events  (TN-01_SOE.txt)  -- SIMULATED MISSION, not flight data",
    "Generated by cmoffset.simulate for the synthetic demonstration of the workflow.",
    "Record format: GPS seconds past 2000-01-01 12:00:00 GPS, spacecraft (GRACEC, GRACED, GRACEX = both),",
    "event, N, N values, comment.  CMCAL 1 = CoM calibration start, CMCAL 0 = stop;",
    "VCM 3 values = CoM position in SRF (m).  Lines starting with x are deleted records.",
    "----------------------------------------------------------------------------------",
)


# --- the mission ------------------------------------------------------------------------------


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _write_json_atomic(path: Path, obj) -> None:
    from ..atomic import write_text_atomic

    write_text_atomic(path, json.dumps(obj, indent=1, default=_json_default))


def _trims_truth(trims: pd.DataFrame) -> list[dict]:
    return [{"date": str(r["date"]), "axis": r["axis"], "amount_um": float(r["amount_um"]), "t_gps": float(r["t_gps"])}
            for _, r in trims.iterrows()]


def _instrument_truth(ev: dict) -> dict:
    """A satellite's instrument, constant over its mission (every event's spec carries the same)."""
    return {"lin_scale_af": ev["scale_factors_lin_af"], "ang_scale_af": ev["scale_factors_ang_af"],
            "ang_misalign_af_rad": ev["ang_misalign_af_rad"], "ang_gain_matrix_af": ev["ang_gain_matrix_af"],
            "coupling_srf_m_s2_per_Am2": ev["coupling_srf_m_s2_per_Am2"],
            "mtq_rise_s": ev["mtq_rise_s"], "sca_mode": ev["noise"]["sca_mode"]}


def generate_mission(cfg: dict, out_dir, n_events: int | None = None, workers: int | None = None,
                     progress: bool = True) -> dict:
    """Write the simulated mission under out_dir.

    The archive tree, TN-01_SOE.txt and, last, truth.json (its presence marks a complete
    mission; an existing one is removed first, and so is the scratch of a killed run).

    Parameters
    ----------
    cfg : dict
        The configuration (see `plan_mission`; ``simulation.workers``,
        ``simulation.mag1b`` and ``simulation.jpl_noise_um`` are read here).
    out_dir : str or path-like
        The mission directory (created if missing).
    n_events : int, optional
        Number of events per satellite; default None: ``simulation.n_events``.
    workers : int, optional
        Number of worker processes (<= 1: in this process); default None:
        ``simulation.workers``.
    progress : bool, optional
        Show a tqdm progress bar; default True.

    Returns
    -------
    truth : dict
        The mission's truth, as written to truth.json: seed, satellites, CoM history, trims,
        special events, instrument, and every event's truth.

    Raises
    ------
    ValueError
        If the plan is invalid (`plan_mission`).
    RuntimeError
        If two simulated events share a UTC day.
    """
    from tqdm import tqdm

    from ..soe import write_soe

    t0 = _time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    marker = out / "truth.json"
    marker.unlink(missing_ok=True)          # incomplete until written again, last
    for stale in out.glob(".sim_*"):          # scratch of a run that was killed
        shutil.rmtree(stale, ignore_errors=True)
    sim = with_defaults(cfg, "simulation")
    specs, seeds, rng, trims_by_sat = plan_mission(cfg, n_events)
    sats = sorted({s["satellite"] for s in specs})
    jobs = [{"spec": s, "seed_seq": q, "out_dir": str(out), "mag1b": bool(sim["mag1b"])}
            for s, q in zip(specs, seeds)]
    nw = int(workers if workers is not None else sim["workers"])
    events = [None] * len(jobs)
    bar = tqdm(total=len(jobs), desc="simulated events", unit="event", disable=not progress)
    if nw <= 1:
        for k, j in enumerate(jobs):
            events[k] = simulate_and_write(j)
            bar.update()
    else:
        with ProcessPoolExecutor(max_workers=nw) as pool:
            futs = {pool.submit(simulate_and_write, j): k for k, j in enumerate(jobs)}
            for f in as_completed(futs):
                events[futs[f]] = f.result()
                bar.update()
    bar.close()
    days = [f["day"] for e in events for f in e["files"]]
    if len(days) != len(set(days)):
        raise RuntimeError(f"two simulated events share a UTC day: {sorted(days)}")
    jpl_noise_um = float(sim["jpl_noise_um"])
    recs = []
    for sat in sats:    # C's records from the mission stream (as a C-only mission), D's from its own
        srng = rng if sat == "C" else np.random.default_rng(np.random.SeedSequence([int(sim["seed"]), 0xD, 1]))
        recs += soe_records([e for e in events if e["satellite"] == sat], trims_by_sat[sat], sat, srng,
                            jpl_noise_um, other_simulated=len(sats) > 1)
    recs.sort(key=lambda r: r["time"])
    write_soe(out / "TN-01_SOE.txt", recs, preamble_lines=SOE_PREAMBLE)
    elapsed = _time.perf_counter() - t0
    first = {sat: next(e for e in events if e["satellite"] == sat) for sat in sats}
    c_events = [e for e in events if e["satellite"] == "C"]       # the special cases are C's
    truth = {
        "satellite": sats[0], "satellites": sats, "seed": int(sim["seed"]), "simulated": True,
        "generated_utc": None,  # kept out so that identical seeds give identical files
        "n_events": len(events), "jpl_noise_um": jpl_noise_um,
        "d0_um": list(sim["d0_um"]), "d0_epoch_gps": utc_to_gps("2018-06-06"), "drift_um_per_yr": list(sim["drift_um_per_yr"]),
        "trims": _trims_truth(trims_by_sat[sats[0]]),
        "trims_by_satellite": {sat: _trims_truth(trims_by_sat[sat]) for sat in sats},
        "special_events": {k: c_events[v]["event_id"] for k, v in SPECIAL.items() if v < len(c_events)},
        # constant over the mission (every event's spec carries the same values)
        "instrument": _instrument_truth(first[sats[0]]),
        "instrument_by_satellite": {sat: _instrument_truth(first[sat]) for sat in sats},
        "acc_degraded_from_gps": {"D": ACC_DEGRADED_FROM_GPS} if "D" in sats else {},
        "events": events,
        "generation_s": elapsed,
        "bytes_total": int(sum(f["bytes_1a"] + f["bytes_1b"] for e in events for f in e["files"])),
    }
    for e in events:
        e["start_iso"] = gps_to_iso(e["start"])
        e["stop_iso"] = gps_to_iso(e["stop"])
    _write_json_atomic(marker, truth)
    log.info("simulated mission: %d events in %.1f s under %s", len(events), elapsed, out)
    return truth


def main(argv=None) -> int:
    """Command line of ``python -m cmoffset.simulate``: write the simulated mission.

    Options: ``--config`` (config.yaml, then overlays merged over it in order), ``--out``
    (default ``<data_root>/synthetic``), ``--n-events`` and ``--workers``.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments; default None: ``sys.argv[1:]``.

    Returns
    -------
    status : int
        Exit status, 0.
    """
    p = argparse.ArgumentParser(prog="python -m cmoffset.simulate",
                                description="Write the simulated GRACE-FO CoM-calibration mission.")
    p.add_argument("--config", nargs="+", default=["config.yaml"],
                   help="config.yaml, then overlays merged over it in order (e.g. config/simulation_harsh.yaml)")
    p.add_argument("--out", default=None, help="output directory (default: <data_root>/synthetic)")
    p.add_argument("--n-events", type=int, default=None)
    p.add_argument("--workers", type=int, default=None)
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    import yaml

    from ..config import deep_update, load_config
    overlay: dict = {}
    for f in a.config[1:]:
        overlay = deep_update(overlay, yaml.safe_load(Path(f).read_text()) or {})
    cfg = load_config(a.config[0], overrides=overlay)
    out = Path(a.out) if a.out else Path(cfg.get("data_root", "data")) / "synthetic"
    truth = generate_mission(cfg, out, n_events=a.n_events, workers=a.workers)
    print(f"{truth['n_events']} simulated events, {truth['bytes_total'] / 1e6:.1f} MB, "
          f"{truth['generation_s']:.1f} s -> {out}")
    return 0
