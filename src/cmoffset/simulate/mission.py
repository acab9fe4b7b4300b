"""The simulated GRACE-FO mission (`source: synthetic`): 25 CoM-calibration events per
satellite of `satellites` (C, and D if configured) written as the real archive tree, the two
mission documents (SOE, SCE), a table of "JPL" values and the truth.

    out_dir/Level-1A/JPL/INSTRUMENT/RL04/YYYY/gracefo_1A_YYYY-MM-DD_RL04.ascii.noLRI.tgz  (ACC1A)
    out_dir/Level-1B/JPL/INSTRUMENT/RL04/YYYY/gracefo_1B_YYYY-MM-DD_RL04.ascii.noLRI.tgz  (SCA1B, CLK1B, TIM1B, MAG1B, THR1B; a .rpt beside each)
    out_dir/TN-01_SOE.txt       (as GRACE-FO's: defaults, MTEA trim-mass moves, MANV, IPU; no CMCAL, no VCM)
    out_dir/TN-01a_SCE.txt      (the operators' log: the CoM calibration campaigns and the trims, in prose)
    out_dir/jpl_reference.csv   (the simulated mission's jpl_file: truth + simulation.jpl_noise_um)
    out_dir/truth.json          (written last: its presence marks a complete mission)

Each daily file holds only the data the events need (calibration span +- simulation.pad_s),
and its header's time_coverage says so. Files are written with the `cmoffset.io` and
`cmoffset.io.soe` writers only, each atomically.

Event calendar (paper section 3.4): the first event on 2018-06-06 (the paper's figures),
roughly every 6 weeks until mid-2020, then about every 6 months until 2023-10. CoM
history: d0 = (+97, -99, +45) um SRF at the first event, a slow linear drift (simulation.
drift_um_per_yr) and the trims of paper Table 2 (cfg["trims_files"]["C"], amount = change of d).
Special cases: one event spans midnight UTC (two daily files), one has a gap of a few
seconds of ACC1A epochs inside a sub-manoeuvre, one an attitude-thruster pulse inside a
sub-manoeuvre, one is logged as two campaigns in the SCE.

Instrument: the ACC scale factors (and the angular axes' misalignment) are drawn once for
the mission (mission_instrument) and recorded in truth.json "instrument"; the other options
of the `simulation:` section go to every EventSpec (event_options). config.yaml gives the
demo; config/simulation_harsh.yaml is the overlay with every hard case at once.

GRACE-FO D (when `satellites` holds it): each event of C is followed by one of D a day or two
later (a later UTC day: the daily archives hold one event each), with D's own CoM history
(D0_UM_D, the drift, cfg["trims_files"]["D"]), its own instrument draw and random streams (C's
events are the same with or without D). D's accelerometer degraded about a month after launch
(paper section 1.1): from ACC_DEGRADED_FROM_GPS on, its ACC noise is multiplied by
simulation.acc_degraded_noise_scale (the paper gives no level; 1 = not modelled). The SCE then
holds D's campaigns and trims in place of the placeholder calibrations of "the other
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

from cmoffset.atomic import write_text_atomic
from cmoffset.config import with_defaults
from cmoffset.errors import ConfigError
from cmoffset.timeutil import days_spanned, gps_to_iso, utc_to_gps
from cmoffset.simulate.event import simulate_event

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
JPL_TABLE_NAME = "jpl_reference.csv"   # the simulated mission's jpl_file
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
    """EventSpec fields set from the ``simulation:`` config section (the realism options).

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
        noise levels and the realism options), ``satellites``, ``trims_files`` and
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
    from cmoffset.config import resolve_path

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
    """2 Hz magnetometer (field in SRF + 50 nT noise, microtesla) and torquer currents (mA),
    the real MAG1B rate and layout: each torquer's current in its two branches, as the flight files
    write them, the A branch the positive part (``torque1A``: "positive X") and the B branch the
    negative part (``torque1B``: "negative X"); their sum is the signed current of the dipole."""
    s = truth["signals"]
    i1 = np.flatnonzero(np.abs(2.0 * s["time"] - np.round(2.0 * s["time"])) < 2e-6)
    b_uT = s["b_srf_T"][i1] * 1e6 + rng.normal(0.0, 0.05, (i1.size, 3))
    cur = np.zeros((i1.size, 6))
    m = s["m_srf"][i1]
    # the A and B branches of torquers 1 (X), 2 (Y), 3 (Z), columns of the torquer list below
    for j, (a, b) in enumerate(((0, 2), (1, 3), (4, 5))):
        signed = m[:, j] / MTQ_GAIN_AM2_PER_MA
        cur[:, a], cur[:, b] = np.maximum(signed, 0.0), np.minimum(signed, 0.0)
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


#: the simulated receiver clock offset (GPS = receiver time + eps): about the real value of
#: 2023-06-01 (CLK1B eps_time -0.0166666 s, eps_drift -1.536e-8 s/s)
SIM_EPS0_S = -0.0166666
SIM_EPS_DRIFT = -1.536e-8
#: CLK1B rows every 10 s of receiver time (as the real file), from 300 s before the ACC1A
#: coverage to 300 s after it
CLK1B_STEP_S = 10.0
CLK1B_MARGIN_S = 300.0
#: TIM1B rows every 8 s of OBC time (as the real file)
TIM1B_STEP_S = 8.0
#: the simulator's thruster labels: a pulse's torque axis and sign -> the branch-1 attitude
#: thruster (a convention of the simulation, not the real thruster geometry)
SIM_THRUSTER_OF_TORQUE = {(0, 1): "att_ctrl_1_1", (0, -1): "att_ctrl_1_2", (1, 1): "att_ctrl_1_3",
                          (1, -1): "att_ctrl_1_4", (2, 1): "att_ctrl_1_5", (2, -1): "att_ctrl_1_6"}


def _eps_of(t, t_ref):
    """The simulated receiver clock offset eps(t) = GPS - receiver time (s)."""
    return SIM_EPS0_S + SIM_EPS_DRIFT * (np.asarray(t, float) - t_ref)


def _pulse_label(p) -> str:
    tau = np.asarray(p["torque_srf_Nm"], float)
    k = int(np.argmax(np.abs(tau)))
    return SIM_THRUSTER_OF_TORQUE[(k, 1 if tau[k] >= 0 else -1)]


def _write_report(txt: Path) -> Path:
    """A ``.rpt`` beside a written ``.txt``, as the real daily archives hold one (a processing
    report, not data: the readers never extract it)."""
    rpt = txt.with_suffix(".rpt")
    head = txt.read_bytes()[:1 << 16]
    n = head.split(b"num_records:", 1)[1].split(b"\n", 1)[0].strip().decode() if b"num_records:" in head else "0"
    write_text_atomic(rpt, f"{txt.name} num_records {n} simulated by cmoffset (not GRACE-FO measurements)\n")
    return rpt


def simulate_and_write(job: dict) -> dict:
    """Simulate one event and write its daily Level-1 archives in the flight layouts.

    Each UTC day the simulated data touch gets its Level-1A archive (ACC1A, receiver time:
    rcvtime = GPS - eps with the simulated clock offset :func:`_eps_of`, about -16.7 ms
    drifting -1.5e-8 s/s) and its Level-1B archive (SCA1B with a few sign-flipped quaternion
    blocks and qual_rss in arcsec; CLK1B, 10 s rows of that offset; TIM1B; MAG1B at 2 Hz unless
    ``job["mag1b"]`` is false; THR1B, one row per simulated thruster pulse with its attitude
    thruster label :data:`SIM_THRUSTER_OF_TORQUE` and on-time), a ``.rpt`` report beside every
    ``.txt`` as in the real archives. Built in a scratch directory under ``out_dir`` that is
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
        counts, sizes in bytes), ``n_sca_sign_flip_blocks``, ``clock`` (the simulated eps
        model) and ``timing_s`` (s).
    """
    from cmoffset.io.header import archive_relpath, product_filename
    from cmoffset.simulate import level1 as l1

    t_start = _time.perf_counter()
    rng = np.random.default_rng(job["seed_seq"])
    spec = dict(job["spec"], keep_signals=True)
    acc, sca, truth = simulate_event(spec, rng)
    t_sim = _time.perf_counter() - t_start
    out = Path(job["out_dir"])
    sat = spec["satellite"]
    wrng = np.random.default_rng(rng.integers(2**63))
    mag = _mag1b_dataset(truth, wrng) if job.get("mag1b", True) else None
    t_ref = float(truth["sim_start"])
    pulses = truth.get("thruster_pulses") or []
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
            names = {p: product_filename(p, day, sat)
                     for p in ("ACC1A", "SCA1B", "CLK1B", "TIM1B", "MAG1B", "THR1B")}
            t_gps = a.time.values
            a_rcv = a.assign_coords(time=t_gps - _eps_of(t_gps, t_ref))
            l1.write_acc1a(tmp / names["ACC1A"], a_rcv, satellite=sat, time_ref="R")
            l1.write_sca1b(tmp / names["SCA1B"], s, satellite=sat)
            r0 = np.floor((a_rcv.time.values[0] - CLK1B_MARGIN_S) / CLK1B_STEP_S) * CLK1B_STEP_S
            r1 = np.ceil((a_rcv.time.values[-1] + CLK1B_MARGIN_S) / CLK1B_STEP_S) * CLK1B_STEP_S
            r = np.arange(r0, r1 + CLK1B_STEP_S / 2, CLK1B_STEP_S)
            l1.write_clk1b(tmp / names["CLK1B"], r, _eps_of(r, t_ref), SIM_EPS_DRIFT, satellite=sat)
            o = np.arange(np.ceil(a_rcv.time.values[0] / TIM1B_STEP_S) * TIM1B_STEP_S,
                          a_rcv.time.values[-1], TIM1B_STEP_S)
            # OBC time kept on receiver time to a few hundred ns, as the real mapping shows
            l1.write_tim1b(tmp / names["TIM1B"], o, o + np.round(wrng.normal(0.0, 2e-7, o.size), 9),
                           satellite=sat)
            members_1b = [tmp / names[p] for p in ("SCA1B", "CLK1B", "TIM1B")]
            if mag is not None:
                mg = mag.isel(time=(mag.time.values >= lo) & (mag.time.values < hi))
                l1.write_mag1b(tmp / names["MAG1B"], mg, satellite=sat)
                members_1b.append(tmp / names["MAG1B"])
            pd_ = [p for p in pulses if lo <= p["start"] < hi]
            l1.write_thr1b(tmp / names["THR1B"], [p["start"] for p in pd_], [_pulse_label(p) for p in pd_],
                           [np.rint((p["stop"] - p["start"]) * 1e3) for p in pd_], satellite=sat)
            members_1b.append(tmp / names["THR1B"])
            members_1a = [tmp / names["ACC1A"]]
            p1a = out / archive_relpath("1A", day)
            p1b = out / archive_relpath("1B", day)
            l1.write_daily_archive(p1a, [x for m in members_1a for x in (m, _write_report(m))])
            l1.write_daily_archive(p1b, [x for m in members_1b for x in (m, _write_report(m))])
            files.append({"day": day.isoformat(), "level1a": str(p1a.relative_to(out)),
                          "level1b": str(p1b.relative_to(out)), "acc1a": names["ACC1A"],
                          "sca1b": names["SCA1B"], "clk1b": names["CLK1B"], "thr1b": names["THR1B"],
                          "coverage_start": float(a.time.values[0]), "coverage_stop": float(a.time.values[-1]),
                          "n_acc": int(a.sizes["time"]), "n_sca": int(s.sizes["time"]),
                          "n_thr": len(pd_),
                          "bytes_1a": p1a.stat().st_size, "bytes_1b": p1b.stat().st_size})
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    truth.pop("signals")
    truth["files"] = files
    truth["n_sca_sign_flip_blocks"] = n_flips
    truth["clock"] = {"eps0_s": SIM_EPS0_S, "eps_drift": SIM_EPS_DRIFT, "t_ref_gps": t_ref}
    truth["timing_s"] = {"simulate": t_sim, "total": _time.perf_counter() - t_start}
    return truth


# --- SOE --------------------------------------------------------------------------------------


#: the trim mass's travel per MTE step (mm), as the real MTEA records give it: 2487 steps = 6.2175 mm
#: (2018-07-18), 725 = 1.8125, 5453 = 13.6325, 1544 = 3.86 (TN-01_SOE, ../shared/real)
TRIM_MM_PER_STEP = 0.0025


def trim_moves(trims: pd.DataFrame, sat: str) -> list[dict]:
    """The trim-mass moves of one satellite: each trim of the table (a day's sum, as paper Table 2)
    as two equal moves eleven minutes apart (13:00 and 13:11 UTC), as the operators did them.

    Parameters
    ----------
    trims : pandas.DataFrame
        The satellite's trims (`read_trims`: ``t_gps`` = 00:00 UTC of the day, ``axis``, ``amount_um``).
    sat : str
        "C" or "D".

    Returns
    -------
    list of dict
        ``satellite``, ``time_gps``, ``axis`` (x, y, z of SRF), ``amount_um`` (the CoM change of
        the move), ``mm`` (the trim mass's move), ``steps``.
    """
    from cmoffset.io.soe import MTE_UM_PER_MM

    moves = []
    for _, tr in trims.iterrows():
        half = float(tr["amount_um"]) / 2.0
        for k, minute in enumerate((0, 11)):
            # the MTE moves whole steps: the MTEA record's mm is steps x 0.0025 mm (4 decimals, as
            # the real records), the CoM change the real log's ratio (µm per mm) of that travel
            steps = int(round(abs(half) / (MTE_UM_PER_MM * TRIM_MM_PER_STEP))) + k
            mm = float(np.sign(half)) * steps * TRIM_MM_PER_STEP
            moves.append({"satellite": sat, "time_gps": float(tr["t_gps"]) + 13 * 3600.0 + 60.0 * minute,
                          "axis": str(tr["axis"]).lower(), "amount_um": half, "mm": round(mm, 4),
                          "steps": steps})
    return moves


def sce_campaigns(events: list[dict], sat: str, rng, other_simulated: bool = False) -> list[dict]:
    """The CoM calibration campaigns of one satellite as the operators' log (TN-01a_SCE) states them.

    One campaign per event, its span the simulated calibration (``start``, ``stop``) and its
    manoeuvres the sub-manoeuvres (kind and start; the SCE gives minutes, UTC). The event of
    ``SPECIAL["split_bracket"]`` is logged as two campaigns split at its longest pause (the
    workflow must join them into one event). Unless ``other_simulated``, the other satellite's
    campaigns, a day or two later and without data, are logged too (the workflow must leave them
    out when only this satellite is configured); the random draws are made either way.

    Parameters
    ----------
    events : list of dict
        The satellite's event truths (from `simulate_and_write`), in time order; each gets
        ``sce_campaigns`` (the spans written).
    sat : str
        "C" or "D".
    rng : numpy.random.Generator
        Random generator (the other satellite's placeholder times).
    other_simulated : bool, optional
        The other satellite is simulated too (no placeholders); default False.

    Returns
    -------
    list of dict
        ``satellite``, ``start_gps``, ``stop_gps``, ``manoeuvres`` (list of ``kind``, ``start_gps``,
        ``stop_gps``), as `cmoffset.io.sce.write_sce` takes them.
    """
    other = "D" if sat == "C" else "C"
    out = []
    for k, ev in enumerate(events):
        mans = [{"kind": w["kind"], "start_gps": float(w["start"]), "stop_gps": float(w["stop"])}
                for w in ev["windows"]]
        parts = [(float(ev["start"]), float(ev["stop"]), mans)]
        if k == SPECIAL["split_bracket"] and len(mans) > 1:
            w = ev["windows"]
            g, i = max((w[i + 1]["start"] - w[i]["stop"], i) for i in range(len(w) - 1))
            if g > 900.0:
                mid_a = float(np.floor(w[i]["stop"] + 300.0))
                mid_b = float(np.ceil(w[i + 1]["start"] - 300.0))
                parts = [(float(ev["start"]), mid_a, mans[:i + 1]), (mid_b, float(ev["stop"]), mans[i + 1:])]
        ev["sce_campaigns"] = [[a, b] for a, b, _ in parts]
        out += [{"satellite": sat, "start_gps": a, "stop_gps": b, "manoeuvres": m} for a, b, m in parts]
        # the other satellite calibrates a day or two later (no data simulated for it)
        t_o = float(np.round((ev["start"] + rng.uniform(1.2, 2.5) * 86400.0) / 60.0) * 60.0)
        if not other_simulated:
            kinds = ["yaw", "roll", "pitch"]
            out.append({"satellite": other, "start_gps": t_o, "stop_gps": t_o + 3 * 3600.0,
                        "manoeuvres": [{"kind": kd, "start_gps": t_o + 600.0 + 3600.0 * n, "stop_gps": t_o + 780.0 + 3600.0 * n}
                                       for n, kd in enumerate(kinds)]})
    return out


def jpl_rows(events: list[dict], sat: str, rng, jpl_noise_um: float) -> list[dict]:
    """The simulated "JPL" CoM values (the jpl_file of the simulated mission): the truth plus noise,
    valid from the UTC day 2-30 h after each event.

    Parameters
    ----------
    events : list of dict
        The satellite's event truths, in time order; each gets ``jpl`` (date, values, noise).
    sat : str
        "C" or "D".
    rng : numpy.random.Generator
        Random generator of the delays and the noise.
    jpl_noise_um : float
        Standard deviation of the noise, µm per axis.

    Returns
    -------
    list of dict
        Rows of a jpl_file (`cmoffset.io.jpl.read_jpl_table`): satellite, date, x_um, y_um, z_um, frame.
    """
    rows = []
    for ev in events:
        t_valid = float(ev["stop"] + rng.uniform(2.0, 30.0) * 3600.0)
        noise = rng.normal(0.0, jpl_noise_um, 3)
        d_um = np.asarray(ev["d_srf_m"]) * 1e6 + noise
        date = gps_to_iso(t_valid)[:10]
        ev["jpl"] = {"date": date, "d_srf_m": (d_um * 1e-6).tolist(), "noise_um": noise.tolist()}
        rows.append({"satellite": sat, "date": date, "x_um": d_um[0], "y_um": d_um[1], "z_um": d_um[2],
                     "frame": "SRF"})
    return rows


def soe_records(events: list[dict], moves: list[dict], sat: str, rng, other_simulated: bool = False):
    """SOE records of satellite ``sat`` as GRACE-FO's SOE holds them.

    GRACE-FO's SOE has no CoM calibration records (those are in the SCE, :func:`sce_campaigns`) and
    its only VCM record is the all-zero default. What it holds: the initial defaults, the trim-mass
    moves (``MTEA 3 dX dY dZ``, mm, at the moves' times), thruster manoeuvres (``MANV``, between
    some events), IPU resets and deleted (superseded) lines.

    Parameters
    ----------
    events : list of dict
        The satellite's event truths (from `simulate_and_write`), in time order.
    moves : list of dict
        The satellite's trim-mass moves (:func:`trim_moves`).
    sat : str
        Satellite letter, "C" or "D".
    rng : numpy.random.Generator
        Random generator of the records.
    other_simulated : bool, optional
        The other satellite is simulated too (its defaults are written with its own records);
        default False.

    Returns
    -------
    records : list of dict
        Sorted by time, each with ``time`` (GPS s), ``spacecraft``, ``event``, ``values``,
        ``comment`` and optionally ``deleted``, as `cmoffset.io.soe.write_soe` takes them.
    """
    sc = f"GRACE{sat}"
    crafts = [sc] if other_simulated else [sc, "GRACED" if sat == "C" else "GRACEC"]
    recs = []
    for c in crafts:
        recs += [{"time": 0.0, "spacecraft": c, "event": "VCM", "values": [0.0, 0.0, 0.0], "comment": "Initial default"},
                 {"time": 0.0, "spacecraft": c, "event": "MTEA", "values": [0.0, 0.0, 0.0], "comment": "Initial default"},
                 {"time": 0.0, "spacecraft": c, "event": "IPU", "values": [1], "comment": "Initial default"}]
    for k, ev in enumerate(events):
        if k % 3 == 1:      # a thruster manoeuvre between calibrations (duration s, dv m/s, ...)
            t_x = float(np.round(ev["start"] - rng.uniform(3.0, 9.0) * 86400.0, 6))
            recs.append({"time": t_x, "spacecraft": sc, "event": "MANV", "values": [127.0, 0.0988, 0, 0.0],
                         "comment": "simulated orbit manoeuvre"})
        if k % 4 == 2:
            t_x = float(np.round(ev["stop"] + rng.uniform(4.0, 9.0) * 86400.0))
            recs.append({"time": t_x, "spacecraft": sc, "event": "IPU", "values": [3, 1, 0, 1],
                         "comment": "simulated IPU reset"})
        if k in (1, 7, 15):  # a deleted (superseded) record
            recs.append({"time": float(ev["start"] - 3600.0), "spacecraft": sc, "event": "IPUR",
                         "values": [3, 1, 0, 1], "comment": "superseded by a later entry", "deleted": True})
    for mv in moves:
        vals = [0.0, 0.0, 0.0]
        vals["xyz".index(mv["axis"])] = float(mv["mm"])
        recs.append({"time": float(mv["time_gps"]), "spacecraft": sc, "event": "MTEA", "values": vals,
                     "comment": f"by cmoffset-sim trim mass moved {mv['steps']} steps ({mv['mm']:+.4f} mm "
                                f"{mv['axis'].upper()})"})
    recs.sort(key=lambda r: r["time"])
    return recs


SOE_PREAMBLE = ()   # GRACE-FO's SOE starts with its records



# --- the mission ------------------------------------------------------------------------------


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _write_json_atomic(path: Path, obj) -> None:
    # the truth as the simulator holds it (NaN kept as NaN, unlike cmoffset.atomic.write_json_atomic)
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

    from cmoffset.io.jpl import write_jpl_table
    from cmoffset.simulate.sce_log import write_sce
    from cmoffset.io.soe import write_soe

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
    recs, campaigns, moves, jpl = [], [], [], []
    for sat in sats:    # C's records from the mission stream (as a C-only mission), D's from its own
        srng = rng if sat == "C" else np.random.default_rng(np.random.SeedSequence([int(sim["seed"]), 0xD, 1]))
        evs = [e for e in events if e["satellite"] == sat]
        mv = trim_moves(trims_by_sat[sat], sat)
        campaigns += sce_campaigns(evs, sat, srng, other_simulated=len(sats) > 1)
        jpl += jpl_rows(evs, sat, srng, jpl_noise_um)
        recs += soe_records(evs, mv, sat, srng, other_simulated=len(sats) > 1)
        moves += mv
    recs.sort(key=lambda r: r["time"])
    write_soe(out / "TN-01_SOE.txt", recs, preamble_lines=SOE_PREAMBLE)
    write_sce(out / "TN-01a_SCE.txt", campaigns, moves, wording_seed=int(sim["seed"]),
              note="SIMULATED MISSION (cmoffset.simulate): these entries are not the operators' log of GRACE-FO")
    write_jpl_table(out / JPL_TABLE_NAME, jpl, comment_lines=[
        "SIMULATED MISSION (cmoffset.simulate): the true CoM offset plus "
        f"{jpl_noise_um:g} um of noise per axis, not JPL's values"])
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

    from cmoffset.config import deep_update, load_config
    overlay: dict = {}
    for f in a.config[1:]:
        overlay = deep_update(overlay, yaml.safe_load(Path(f).read_text()) or {})
    cfg = load_config(a.config[0], overrides=overlay)
    out = Path(a.out) if a.out else Path(cfg.get("data_root", "data")) / "synthetic"
    truth = generate_mission(cfg, out, n_events=a.n_events, workers=a.workers)
    print(f"{truth['n_events']} simulated events, {truth['bytes_total'] / 1e6:.1f} MB, "
          f"{truth['generation_s']:.1f} s -> {out}")
    return 0
