"""Eq. 5-10 on small synthetic signals: design matrix, WLS, sigma, identifiability, gaps."""

import copy
import json

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from cmoffset.event import estimate_event_from_datasets, solve_event, write_estimate_json
from cmoffset.estimator.kinematics import design_matrix
from cmoffset.estimator.lsq import covariance, unit_weight_sigma, weighted_least_squares
from cmoffset.estimator.prepare import prepare_event
from cmoffset.frames import af_to_srf_vector

FS = 10.0
CFG = {
    "af_to_srf": {"x": "+Y", "y": "+Z", "z": "+X"},
    "windows": {"period_s": 12.0, "duration_s": 180.0, "min_snr": 8.0},
    "filters": {"detrend": "linear", "zero_phase": True,
                "cascade": [{"btype": "highpass", "order": 3, "cutoff_hz": 0.030},
                            {"btype": "highpass", "order": 5, "cutoff_hz": 0.040},
                            {"btype": "lowpass", "order": 4, "cutoff_hz": 0.166}]},
    "estimate": {"weights_af": [0.01, 1.0, 1.0], "sigma": "hac", "guard_s": 120.0},
}
LIN_ASD = np.array([1e-9, 1e-10, 1e-10])  # m/s^2/sqrt(Hz), AF x less sensitive
D_AF = np.array([-99e-6, 45e-6, 97e-6])   # = SRF (97, -99, 45) µm


def synthetic_event(seed=0, axes="zzxxxyy", amp=1e-5, spacing_s=700.0, noise=True, drop=(), amps=None):
    """Square-wave ω̇ bursts (12 s, 180 s) about the given AF axes; a = -ω̇×d - ω×(ω×d)
    + slow junk + white noise of the given ASD (sd = ASD sqrt(fs/2)). ``amps``: one ω̇
    amplitude per burst (default ``amp`` for all)."""
    rng = np.random.default_rng(seed)
    n_win = len(axes)
    t = 6e8 + np.arange(int((n_win + 2) * spacing_s * FS)) / FS
    wd = np.zeros((t.size, 3))
    wins = []
    for k, ax in enumerate(axes):
        s = t[0] + (k + 1) * spacing_s
        m = (t >= s) & (t < s + 180.0)
        a_k = amp if amps is None else amps[k]
        wd[m, "xyz".index(ax)] = a_k * np.where(np.mod(t[m] - s, 12.0) < 6.0, 1.0, -1.0)
        wins.append({"kind": {"z": "roll", "x": "pitch", "y": "yaw"}[ax], "axis": ax,
                     "start": s, "stop": s + 180.0, "score": 100.0})
    w = np.cumsum(wd, axis=0) / FS
    lin = -np.cross(wd, D_AF) - np.cross(w, np.cross(w, D_AF))
    lin += 1e-8 * np.sin(2 * np.pi * (t - t[0]) / 5400.0)[:, None] * np.array([1.0, 2.0, 3.0])
    ang = wd + 1e-7 * np.sin(2 * np.pi * (t - t[0]) / 3000.0)[:, None]
    if noise:
        lin = lin + rng.standard_normal(lin.shape) * LIN_ASD * np.sqrt(FS / 2)
        ang = ang + rng.standard_normal(ang.shape) * 1e-8 * np.sqrt(FS / 2)
    keep = np.ones(t.size, bool)
    for a, b in drop:
        keep &= ~((t >= a) & (t < b))
    gs = [a for a, b in drop]
    ge = [b for a, b in drop]
    ds = xr.Dataset({"lin_acc": (("time", "axis"), lin[keep]), "ang_acc": (("time", "axis"), ang[keep])},
                    coords={"time": t[keep], "axis": ["x", "y", "z"]},
                    attrs={"sampling_hz": FS, "satellite": "C", "frame": "AF",
                           "gap_starts": np.array(gs, float), "gap_stops": np.array(ge, float)})
    return ds, pd.DataFrame(wins)


def test_design_matrix_is_eq5():
    rng = np.random.default_rng(1)
    w, wd, d = rng.standard_normal((50, 3)), rng.standard_normal((50, 3)), rng.standard_normal(3)
    A = design_matrix(w, wd)
    direct = -np.cross(wd, d) - np.cross(w, np.cross(w, d))
    assert np.allclose(np.einsum("kij,j->ki", A, d), direct, rtol=0, atol=1e-13)


def test_wls_noise_free_recovers_d_to_rounding():
    rng = np.random.default_rng(2)
    A = design_matrix(1e-5 * rng.standard_normal((3000, 3)), 1e-5 * rng.standard_normal((3000, 3)))
    l = np.einsum("kij,j->ki", A, D_AF)
    d, _ = weighted_least_squares(A, l, [0.01, 1.0, 1.0])
    assert np.allclose(d, D_AF, rtol=1e-10, atol=0)


def test_wls_white_noise_sigma_matches_theory():
    rng = np.random.default_rng(3)
    n = 2000
    sig = np.array([1e-9, 1e-10, 1e-10])
    A = design_matrix(1e-5 * rng.standard_normal((n, 3)), 1e-5 * rng.standard_normal((n, 3)))
    l = np.einsum("kij,j->ki", A, D_AF) + rng.standard_normal((n, 3)) * sig
    P = np.array([0.01, 1.0, 1.0])  # = (1e-10 / sig)^2: the right relative weights
    d, N = weighted_least_squares(A, l, P)
    s0 = unit_weight_sigma(A, l, P, d)
    cov = covariance(N, s0)
    # σ0 estimates the unit-weight noise (1e-10) with a relative sd of 1/sqrt(2 (3n - 3)) = 0.9 %:
    # 3 of those asked
    rel = 3.0 / np.sqrt(2 * (3 * n - 3))
    assert s0 == pytest.approx(1e-10, rel=rel)
    # cov = σ0² N⁻¹ = (σ0 / 1e-10)² (Aᵀ Σ⁻¹ A)⁻¹: the sigmas scale with σ0 / 1e-10, same bound
    theory = np.sqrt(np.diag(np.linalg.inv(np.einsum("kai,a,kaj->ij", A, 1 / sig**2, A))))
    assert np.allclose(np.sqrt(np.diag(cov)), theory, rtol=rel, atol=0)
    assert np.all(np.abs(d - D_AF) < 3 * np.sqrt(np.diag(cov)))


def test_event_recovers_d_and_paper_sigma_is_too_small():
    ds, win = synthetic_event(seed=4)
    r = estimate_event_from_datasets(ds, win, CFG)
    acc = r["acc"]
    assert acc["status"] == "ok" and len(acc["windows_used"]) == 7
    err = np.array(acc["d_srf_um"]) - af_to_srf_vector(D_AF) * 1e6
    sig = np.array(acc["sigma_srf_um"])
    assert np.all(np.abs(err) < 3 * sig)
    # the band-pass leaves ~2 x 0.14 Hz x T independent values instead of 10 T: the
    # paper's eq. 9 sigma is too small by about sqrt(10 / 0.27) ~ 6 (at least 3)
    assert np.all(sig / np.array(acc["sigma_paper_srf_um"]) > 3)
    # the CRB bounds the spread from below; the honest sigma of one realisation scatters
    # about its expectation by ~10-25 % (hac over 7 windows of ~50 independent values)
    ratio = sig / np.array(acc["crb_srf_um"])
    assert np.all((ratio > 0.6) & (ratio < 2.0))
    assert acc["dof"] == 3 * acc["n_samples"] - 3


# These synthetic events hold no thruster pulses; the pulse search is switched off so that
# the identifiability tests do not depend on how the square-wave edges are told from pulses.
CFG_NO_PULSES = {**CFG, "estimate": {**CFG["estimate"], "pulse_action": "none"}}


def test_single_kind_is_underdetermined_not_an_exception():
    ds, win = synthetic_event(seed=5, axes="zz")  # roll only: about AF z = SRF X
    acc = estimate_event_from_datasets(ds, win, CFG_NO_PULSES)["acc"]
    assert acc["status"] == "underdetermined: x (SRF)"
    assert acc["d_srf_um"][0] is None and acc["sigma_srf_um"][0] is None
    assert acc["identifiability"]["undetermined_srf"] == ["x"]
    assert all(set(w["constrains_srf"]) == {"y", "z"} for w in acc["identifiability"]["per_window"])
    err = np.array(acc["d_srf_um"][1:]) - af_to_srf_vector(D_AF)[1:] * 1e6
    assert np.all(np.abs(err) < 3 * np.array(acc["sigma_srf_um"][1:]))


def test_single_roll_window_leaves_the_roll_axis_undetermined_from_information():
    ds, win = synthetic_event(seed=15, axes="z")  # one roll window about AF z = SRF X
    acc = estimate_event_from_datasets(ds, win, CFG_NO_PULSES)["acc"]
    ident = acc["identifiability"]
    assert ident["basis"] == "fisher"
    assert acc["status"] == "underdetermined: x (SRF)"
    # the weakest direction is AF z and its information is that of the angular channels'
    # own noise: the regressor-noise fraction is 1 within the scatter of the measured
    # expectation (> 1/2 is the criterion), its σ far above the 100 µm a priori
    k = int(np.argmin(ident["eigenvalues_af"]))
    v = np.abs(np.array(ident["eigenvectors_af"])[:, k])
    assert int(np.argmax(v)) == 2
    assert ident["regressor_noise_fraction"][k] > 0.5
    assert ident["sigma_eigen_af_um"][k] > 100.0


def test_weak_but_real_second_axis_determines_the_roll_axis():
    # one roll window (1e-5 rad/s²) and one yaw window ten times weaker (AF y = SRF Z):
    # the yaw ω̇ senses the SRF X offset through l = -ω̇ × d, though its information is
    # 1 % of the roll's; kinds do not decide, the information does
    ds, win = synthetic_event(seed=16, axes="zy", amps=[1e-5, 1e-6])
    acc = estimate_event_from_datasets(ds, win, CFG_NO_PULSES)["acc"]
    assert acc["status"] == "ok"
    err = np.array(acc["d_srf_um"]) - af_to_srf_vector(D_AF) * 1e6
    assert np.all(np.abs(err) < 3 * np.array(acc["sigma_srf_um"]))
    assert max(acc["identifiability"]["regressor_noise_fraction"]) < 0.5


def test_gaps_bridged_split_and_reported():
    ds0, win = synthetic_event(seed=6)
    w2 = win.iloc[2]
    w4 = win.iloc[4]
    # a 0.5 s gap inside window 2 (bridged, masked) and a 100 s gap 60 s before window 4
    drop = [(w2["start"] + 50.0, w2["start"] + 50.5), (w4["start"] - 160.0, w4["start"] - 60.0)]
    ds, _ = synthetic_event(seed=6, drop=drop)
    acc = estimate_event_from_datasets(ds, win, CFG)["acc"]
    masked = {m["start"]: m for m in acc["windows_masked"]}
    assert masked[w2["start"]]["n_masked"] == 5
    # the samples within guard_s = 120 s of the gap's end are filter transients: masked;
    # 60 s of 180 s masked leaves 67 % > min_window_fraction: kept
    assert masked[w4["start"]]["n_masked"] == 600
    err = np.array(acc["d_srf_um"]) - af_to_srf_vector(D_AF) * 1e6
    assert np.all(np.abs(err) < 3 * np.array(acc["sigma_srf_um"]))
    # a gap inside the window's first 120 s leaves too little: dropped with a reason
    ds, _ = synthetic_event(seed=6, drop=[(w4["start"] + 80.0, w4["start"] + 100.0)])
    acc = estimate_event_from_datasets(ds, win, CFG)["acc"]
    assert [d["start"] for d in acc["windows_dropped"]] == [w4["start"]]
    assert "usable" in acc["windows_dropped"][0]["reason"]


def test_robust_option_and_json(tmp_path):
    ds, win = synthetic_event(seed=7)
    cfg = copy.deepcopy(CFG)
    cfg["estimate"]["robust"] = True
    r = estimate_event_from_datasets(ds, win, cfg, event_id="C_2019-01-01")
    err = np.array(r["acc"]["d_srf_um"]) - af_to_srf_vector(D_AF) * 1e6
    assert np.all(np.abs(err) < 3 * np.array(r["acc"]["sigma_srf_um"]))
    r["acc"]["chi2"] = float("nan")
    p = write_estimate_json(tmp_path / "e" / "estimate.json", r)
    back = json.loads(p.read_text())
    assert back["event_id"] == "C_2019-01-01" and back["acc"]["chi2"] is None
    assert not list((tmp_path / "e").glob("*.part"))


def test_prepare_event_dataset():
    ds, win = synthetic_event(seed=8, axes="zx")
    f = prepare_event(ds, win, CFG)
    assert set(f.data_vars) >= {"lin_acc_filtered", "ang_acc_filtered", "omega", "used", "window"}
    assert f["window"].values.max() == 1 and int(f["used"].sum()) == 2 * 1800
    # ω of a ±1e-5 rad/s² square wave with 6 s half-periods: a ±3e-5 rad/s triangle,
    # Σ_odd k 8/(π² k²) 3e-5 cos(2π k t / 12 s); zero-phase filtering scales harmonic k by
    # |H(k/12 Hz)|² (Butterworth prototypes, independent of the code under test)
    from test_filters import butterworth_power_gain
    k = np.arange(1, 80, 2)
    gain = butterworth_power_gain(k / 12.0)
    peak = np.sum(8 / (np.pi**2 * k**2) * 3e-5 * gain)  # all cosines peak together at t = 0
    # in the middle 60 s of the 180 s burst (>= 60 s from its edges, where the start/stop
    # transients of the 30-40 mHz high-passes are down to ~0.1 %) the steady-state peak holds
    t, s0 = f["time"].values, win["start"].iloc[0]
    w = f["omega"].sel(axis="z").values[(t >= s0 + 60.0) & (t < s0 + 120.0)]
    assert np.max(np.abs(w)) == pytest.approx(peak, rel=0.01)


def test_prepared_event_round_trips_through_netcdf(tmp_path):
    """filtered.nc is the real intermediate: the solution from the file read back is the
    solution from the prepared Dataset in memory (netCDF stores float64 exactly)."""
    ds, win = synthetic_event(seed=3, axes="zzxxyy")
    prepared = prepare_event(ds, win, CFG)
    assert prepared.attrs["Conventions"].startswith("CF-")
    for name, v in {**prepared.data_vars, **prepared.coords}.items():
        assert "long_name" in v.attrs and ("units" in v.attrs or v.dtype.kind in "OUS"), name
    path = tmp_path / "filtered.nc"
    prepared.to_netcdf(path)
    with xr.open_dataset(path) as back:
        back = back.load()
    r_mem = estimate_event_from_datasets(ds, win, CFG)
    r_file = solve_event(back, win, CFG)
    assert r_file["acc"]["d_srf_um"] == r_mem["acc"]["d_srf_um"]
    assert r_file["acc"]["sigma_srf_um"] == r_mem["acc"]["sigma_srf_um"]
