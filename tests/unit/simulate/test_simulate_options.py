"""The simulator's own rotations and the options that make it hold what real data hold
: per-mission instrument errors, long events, torquer rise time, eclipse
transitions, star-camera-only SCA1B, torquer-locked coupling, MAG1B currents."""

from __future__ import annotations


import numpy as np
import pytest

from cmoffset.simulate import simulate_event
from cmoffset.simulate.event import angular_gain_matrix, dipole_srf
from cmoffset.simulate.orbit import R_EARTH_M, SUN_RADIUS_M, AU_M, sunlight_fraction
from cmoffset.simulate.rotations import (
    af_axes_in_srf,
    matrix_to_quat,
    quat_conj,
    quat_mul,
    quat_to_matrix,
    quat_to_rotation_vector,
    small_rotation_quat,
    srf_axis_in_af,
    vector_af_to_srf,
    vector_srf_to_af,
)
from cmoffset.timeutil import utc_to_gps

T0 = utc_to_gps("2018-06-06T02:00:00")
AX = {"X": 0, "Y": 1, "Z": 2}
S45 = np.sqrt(0.5)


# --- rotations, against hand-worked examples -------------------------------------------------


def test_quaternion_of_90_degrees_about_z():
    # q = (cos 45°, 0, 0, sin 45°). R(q) turns X into Y and Y into -X, leaves Z:
    # R = [[0, -1, 0], [1, 0, 0], [0, 0, 1]] (1 - 2 z² = 0, 2 w z = 1).
    q = np.array([S45, 0.0, 0.0, S45])
    R = quat_to_matrix(q)
    assert np.allclose(R, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    assert np.allclose(small_rotation_quat([0.0, 0.0, np.pi / 2]), q, atol=1e-15)
    assert np.allclose(matrix_to_quat(R), q, atol=1e-15)
    assert np.allclose(quat_to_rotation_vector(q), [0.0, 0.0, np.pi / 2], atol=1e-15)
    # twice: 180° about Z, q o q = (cos 90°, 0, 0, sin 90°) = (0, 0, 0, 1)
    assert np.allclose(quat_mul(q, q), [0, 0, 0, 1], atol=1e-15)
    assert np.allclose(quat_mul(q, quat_conj(q)), [1, 0, 0, 0], atol=1e-15)


def test_quaternion_product_composes_rotations():
    # qx: 90° about X (Y -> Z); qz: 90° about Z (X -> Y). R(qz o qx) = R(qz) R(qx):
    # e_y -> (qx) e_z -> (qz) e_z;  e_x -> (qx) e_x -> (qz) e_y;  e_z -> (qx) -e_y -> (qz) e_x.
    qx = np.array([S45, S45, 0.0, 0.0])
    qz = np.array([S45, 0.0, 0.0, S45])
    R = quat_to_matrix(quat_mul(qz, qx))
    assert np.allclose(R @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    assert np.allclose(R @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    assert np.allclose(R @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    # the same product by hand: (w1w2 - v1.v2, w1 v2 + w2 v1 + v1 x v2) with v1 = (0,0,s), v2 = (s,0,0):
    # (1/2, 1/2, 1/2, 1/2)  (a 120° rotation about (1,1,1): X -> Y -> Z -> X)
    assert np.allclose(quat_mul(qz, qx), [0.5, 0.5, 0.5, 0.5], atol=1e-15)


def test_grace_af_srf_permutation():
    # X_AF = Y_SRF, Y_AF = Z_SRF, Z_AF = X_SRF (docs/frames.md)
    M = af_axes_in_srf({"x": "+Y", "y": "+Z", "z": "+X"})
    assert np.array_equal(M, [[0, 0, 1], [1, 0, 0], [0, 1, 0]])
    # an SRF vector (1, 2, 3) has AF components (its Y, Z, X) = (2, 3, 1)
    assert np.array_equal(vector_srf_to_af([1.0, 2.0, 3.0]), [2.0, 3.0, 1.0])
    # an AF vector (1, 2, 3): X_SRF = Z_AF = 3, Y_SRF = X_AF = 1, Z_SRF = Y_AF = 2
    assert np.array_equal(vector_af_to_srf([1.0, 2.0, 3.0]), [3.0, 1.0, 2.0])
    assert [srf_axis_in_af(a) for a in "XYZ"] == ["z", "x", "y"]
    # a signed mapping: AF x = -Y, AF y = -X, AF z = -Z (det = -1 x ... : (-1)^3 x odd permutation = +1)
    assert np.array_equal(vector_srf_to_af([1.0, 2.0, 3.0], {"x": "-Y", "y": "-X", "z": "-Z"}), [-2.0, -1.0, -3.0])
    with pytest.raises(ValueError, match="proper rotation"):
        af_axes_in_srf({"x": "+X", "y": "+Y", "z": "-Z"})      # a reflection
    with pytest.raises(ValueError, match="proper rotation"):
        af_axes_in_srf({"x": "+X", "y": "+X", "z": "+Z"})


# --- 2. per-mission instrument errors ----------------------------------------------------------


def test_angular_gain_matrix_by_hand():
    # scales s = (3 %, -2 %, 1 %), a 1 mrad rotation about AF z: R = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    th = 1e-3
    K = angular_gain_matrix([0.03, -0.02, 0.01], [0.0, 0.0, th])
    c, s = np.cos(th), np.sin(th)
    assert np.allclose(K, [[1.03 * c, -1.03 * s, 0], [0.98 * s, 0.98 * c, 0], [0, 0, 1.01]], rtol=0, atol=1e-15)


def test_instrument_errors_enter_the_channels_as_stated():
    """noise_scale 0: lin = (1 + s_lin) a_AF + b, ang = K w'_AF + b, K by hand as above (the
    only differences are the last bits of the double products, ~1e-16 relative)."""
    spec = {"start_gps": T0, "pad_s": 300.0, "noise_scale": 0.0, "keep_signals": True, "thrusters": False,
            "lin_scale_af": (0.004, -0.003, 0.002), "ang_scale_af": (0.03, -0.02, 0.01),
            "ang_misalign_af_rad": (0.0, 0.0, 1e-3)}
    acc, _, truth = simulate_event(spec, np.random.default_rng(3))
    s = truth["signals"]
    wd = vector_srf_to_af(s["omega_dot_srf"])      # AF x = SRF Y, AF y = SRF Z, AF z = SRF X
    c, sn = np.cos(1e-3), np.sin(1e-3)
    b = np.array(truth["bias_ang_af_rad_s2"])
    expect = np.stack([1.03 * (c * wd[:, 0] - sn * wd[:, 1]), 0.98 * (sn * wd[:, 0] + c * wd[:, 1]),
                       1.01 * wd[:, 2]], axis=1) + b
    scale = np.max(np.abs(wd))
    assert np.max(np.abs(acc.ang_acc.values - expect)) < 1e-14 * scale
    lin = vector_srf_to_af(s["a_true_srf"]) * (1 + np.array([0.004, -0.003, 0.002])) + truth["bias_lin_af_m_s2"]
    assert np.max(np.abs(acc.lin_acc.values - lin)) < 1e-14 * np.max(np.abs(lin))
    assert truth["scale_factors_ang_af"] == [0.03, -0.02, 0.01]
    assert np.allclose(truth["ang_gain_matrix_af"], angular_gain_matrix([0.03, -0.02, 0.01], [0, 0, 1e-3]))


def _cfg(**sim):
    import yaml

    from testpaths import REPO_ROOT

    cfg = yaml.safe_load((REPO_ROOT / "config.yaml").read_text())
    cfg["trims_files"] = {s: str(REPO_ROOT / p) for s, p in cfg["trims_files"].items()}
    cfg["simulation"].update(sim)
    return cfg


def test_scale_factors_are_drawn_once_per_mission():
    from cmoffset.simulate.mission import plan_mission

    specs, _, _, _ = plan_mission(_cfg())
    assert len(specs) == 25
    for key in ("lin_scale_af", "ang_scale_af", "ang_misalign_af_rad"):
        assert len({tuple(s[key]) for s in specs}) == 1, key
    # explicit values are used as given, misalignment in mrad
    specs, _, _, _ = plan_mission(_cfg(ang_scale=[0.03, -0.03, 0.02], ang_misalign_mrad=[1.0, 0.0, -0.5]), 2)
    assert specs[1]["ang_scale_af"] == (0.03, -0.03, 0.02)
    assert specs[1]["ang_misalign_af_rad"] == (1e-3, 0.0, -5e-4)
    # another seed, another instrument; the draw's spread is the configured sd: over 300
    # missions x 3 axes the sample sd of N = 900 Gaussian values scatters by 1/sqrt(2N) = 2.4 %
    draws = np.array([plan_mission(_cfg(seed=k, ang_scale_sigma=0.03), 1)[0][0]["ang_scale_af"]
                      for k in range(300)])
    assert abs(draws.std() / 0.03 - 1.0) < 3 / np.sqrt(2 * draws.size)
    assert abs(draws.mean()) < 3 * 0.03 / np.sqrt(draws.size)


# --- 3. long events (paper Table 1) --------------------------------------------------------------


@pytest.fixture(scope="module")
def long_event():
    """A paper-like 8-12 h event, star-camera-only SCA1B, finite torquer rise."""
    spec = {"start_gps": utc_to_gps("2019-04-04T02:00:00"), "pad_s": 600.0, "span_h": (8.0, 12.0),
            "keep_signals": True, "sca_mode": "star_camera", "sca_white_srf_rad": (12e-6, 12e-6, 35e-6),
            "mtq_rise_s": 0.02}
    return simulate_event(spec, np.random.default_rng(21))


def test_long_event_spans_8_to_12_hours(long_event):
    _, _, truth = long_event
    w = truth["windows"]
    assert len(w) == 7
    # the planner aims the last centre at first centre + target - 1800 s (SPAN_OVERSHOOT_S)
    # and never places it earlier: span >= target - 1800 s less the +-5 s centre jitter.
    # Waiting for a slot of the right region and field geometry makes it longer: on the 25
    # demo events 7.9-12.3 h (target 8-12 h); more than two quarter orbits (47 min) beyond
    # 12 h would mean a whole orbit without an acceptable slot, a planner regression.
    assert truth["span_s"] >= truth["span_target_s"] - 1800.0 - 10.0
    quarter = 0.5 * np.pi / truth["orbit"]["orbital_rate_rad_s"]
    assert 8 * 3600.0 - 1810.0 <= truth["span_s"] <= 12 * 3600.0 + 2 * quarter
    assert np.all(np.diff([x["start"] for x in w]) > 0)


# --- 4. torquer rise time --------------------------------------------------------------------------


@pytest.fixture(scope="module", params=[0.02, 0.45])
def ramped(request):
    spec = {"start_gps": T0, "pad_s": 300.0, "ideal_instrument": True, "keep_signals": True,
            "thrusters": False, "mtq_rise_s": request.param}
    return request.param, simulate_event(spec, np.random.default_rng(5))


def _edges(w):
    return w["start"] + 0.5 * w["period_s"] * np.arange(int(round((w["stop"] - w["start"]) / (0.5 * w["period_s"]))) + 1)


def test_dipole_ramps_linearly_across_each_edge(ramped):
    """At every 10 Hz sample inside a ramp (e_k, e_k + rise), w' about the rotation axis lies
    on the straight line between its plateaus: (w' - w'_before) / (w'_after - w'_before) =
    (t - e_k) / rise. The plateaus are extrapolated linearly from the two samples on each
    side; what the straight line misses is the kink that the gyroscopic term w x I w (at
    most 2 % of w', test_simulate) gets at the edge where w turns: its slope changes by at
    most 2 x 2 % x w'/(3 s) (w ramps over a 6 s half-period), over <= rise + 0.1 s of
    extrapolation: < 0.013 x 0.55 = 0.7 % of the plateau, 0.4 % of the 2 w' jump. 1 % asked."""
    rise, (_, _, truth) = ramped
    s = truth["signals"]
    t = s["time"]
    n_inside = 0
    for w in truth["windows"]:
        i = AX[w["axis_srf"]]
        for e in _edges(w)[1:-1]:                      # the sign switches (full 2 w' jumps)
            inside = np.flatnonzero((t > e + 1e-6) & (t < e + rise - 1e-6))
            if inside.size == 0:
                continue
            j0 = np.searchsorted(t, e) - 1               # last sample before the edge
            j1 = np.searchsorted(t, e + rise)            # first sample after the ramp
            before = s["omega_dot_srf"][j0, i] + (s["omega_dot_srf"][j0, i] - s["omega_dot_srf"][j0 - 1, i]) \
                * (t[inside] - t[j0]) / 0.1
            after = s["omega_dot_srf"][j1, i] - (s["omega_dot_srf"][j1 + 1, i] - s["omega_dot_srf"][j1, i]) \
                * (t[j1] - t[inside]) / 0.1
            frac = (s["omega_dot_srf"][inside, i] - before) / (after - before)
            assert np.all(np.abs(frac - (t[inside] - e) / rise) < 0.01)
            n_inside += inside.size
    # 7 x 29 switches, each ramp holding on average rise / 0.1 s of the 10 Hz samples
    assert n_inside > 0.5 * 7 * 29 * rise / 0.1


def test_integration_is_consistent_across_the_ramps(ramped):
    """w' is the derivative of the integrated w also within and next to the ramps: central
    differences (h = 0.1 s) are exact for a w' linear in t, so wherever t +- h lies within
    one linear piece of the drive (no ramp corner within 0.1 s) the difference matches w' to
    the smooth-part error O(h² w''') of test_simulate (1e-3 of max |w'|)."""
    rise, (_, _, truth) = ramped
    s = truth["signals"]
    t, w, wd = s["time"], s["omega_srf"], s["omega_dot_srf"]
    corners = np.concatenate([np.concatenate([_edges(x), _edges(x) + rise]) for x in truth["windows"]])
    dist = np.min(np.abs(t[:, None] - corners[None, :]), axis=1)
    k = np.flatnonzero(dist[1:-1] > 0.1 + 1e-6) + 1
    in_ramp = np.zeros(t.size, bool)
    for x in truth["windows"]:
        for e in _edges(x)[1:-1]:
            in_ramp |= (t > e + 0.1) & (t < e + rise - 0.1)
    fd = (w[k + 1] - w[k - 1]) / 0.2
    assert np.max(np.abs(fd - wd[k])) < 1e-3 * np.max(np.abs(wd))
    if rise > 0.2:
        assert in_ramp[k].sum() > 100       # samples inside the ramps were checked too


def test_mag1b_currents_follow_the_same_dipole(ramped):
    """MAG1B torquer currents (mA, 1 Hz) x the torquer gain give the dipole, ramps included,
    reconstructed here from the truth's windows alone."""
    from cmoffset.simulate.mission import MTQ_GAIN_AM2_PER_MA, _mag1b_dataset

    rise, (_, _, truth) = ramped
    mag = _mag1b_dataset(truth, np.random.default_rng(0))
    t = mag.time.values
    expect = np.zeros((t.size, 3))
    for w in truth["windows"]:
        e = _edges(w)                                 # e_0 = start ... e_30 = stop
        level = w["dipole_Am2"] * w["m_first_sign"] * (-1.0) ** np.arange(e.size)
        level[-1] = 0.0                               # off after the stop
        for k in range(e.size):
            prev = level[k - 1] if k else 0.0
            end = e[k + 1] if k + 1 < e.size else e[k] + rise
            sel = (t >= e[k]) & (t < end)
            expect[sel, AX[w["m_axis_srf"]]] = prev + (level[k] - prev) * np.minimum((t[sel] - e[k]) / rise, 1.0)
    c = mag.mtq_current
    # the flight layout: the A branch the positive part, the B branch the negative one; their sum
    # per torquer is the signed current
    assert float(c.sel(torquer=["1A", "2A", "3A"]).min()) >= 0.0 and float(c.sel(torquer=["1B", "2B", "3B"]).max()) <= 0.0
    cur = np.column_stack([(c.sel(torquer=f"{k}A") + c.sel(torquer=f"{k}B")).values for k in "123"]) * MTQ_GAIN_AM2_PER_MA
    assert np.max(np.abs(cur - expect)) < 1e-12 * 27.5
    assert np.max(np.abs(cur)) == pytest.approx(27.5)


# --- 5. eclipse transitions ---------------------------------------------------------------------------


def test_conical_shadow_by_hand():
    """Sun along +X. Seen from r, the Earth's disc has angular radius b = asin(R/|r|); the
    Sun's a = asin(R_sun / |s - r|) = 4.65 mrad. With the satellite placed so that the Sun's
    centre sits on the Earth's limb (angle c = b between the two centres) the Earth covers
    half the solar disc, less the sliver cut off by the limb's curvature: its sagitta across
    the Sun, a²/(2 tan b) ~ 1e-5 rad = 0.2 % of a, changes the covered area by < 0.3 %."""
    a_orbit = R_EARTH_M + 490e3
    b = np.arcsin(R_EARTH_M / a_orbit)
    a_sun = np.arcsin(SUN_RADIUS_M / AU_M)
    r = np.array([0.0, -a_orbit, 0.0])                # the Earth's centre seen along +Y

    def nu_at(c):
        # the Sun at 1 AU from the satellite, its centre at angle c from the Earth's centre
        u = np.array([np.sin(c), np.cos(c), 0.0])
        S = r + AU_M * u
        return sunlight_fraction(r[None], (S / np.linalg.norm(S))[None], float(np.linalg.norm(S)))[0]

    assert nu_at(b) == pytest.approx(0.5, abs=0.003)
    assert nu_at(b + 1.5 * a_sun) == 1.0              # beyond either side of the penumbra
    assert nu_at(b - 1.5 * a_sun) == 0.0
    # inside the penumbra the visible fraction grows with c
    f = [nu_at(b + x * a_sun) for x in (-0.9, -0.5, 0.0, 0.5, 0.9)]
    assert np.all(np.diff(f) > 0)
    # the satellite on the sunlit side: full sun
    assert sunlight_fraction(np.array([[a_orbit, 0, 0]]), np.array([[1.0, 0, 0]]))[0] == 1.0


@pytest.fixture(scope="module")
def eclipsed():
    """An event in an eclipse season, windows preferred next to shadow transitions."""
    spec = {"start_gps": utc_to_gps("2018-06-06T02:00:00"), "pad_s": 300.0, "keep_signals": True,
            "eclipse_near_window": True, "eclipse_near_window_s": 180.0, "drag_m_s2": 0.0, "srp_m_s2": 3e-8,
            "thrusters": False}
    return simulate_event(spec, np.random.default_rng(8))


def test_shadow_transitions_recorded_with_penumbra_duration(eclipsed):
    """Each recorded transition is where the sunlit fraction crosses 1/2; its 10-90 %
    duration is at least the shortest possible passage: at zero beta angle the Earth's limb
    sweeps over the Sun at the orbital rate n, and 10-90 % of a disc's area lies within
    +-0.70 of its radius of a straight edge (segment area (t - sin t)/2pi = 0.1 at
    t = 1.59 rad, cos(t/2) = 0.70): 1.40 a / n = 5.8 s. Across it the SRP acceleration
    along the Sun direction (the Earth-radiation part added: 3e-9 nu along r) steps by
    srp_m_s2 within the slow change of the Earth-radiation projection over the
    +-max(60 s, 2 x duration) compared (2e-9 x n x that span, ~3e-10)."""
    _, _, truth = eclipsed
    s = truth["signals"]
    t, nu = s["time"], s["sunlight"]
    tr = truth["shadow_transitions"]
    assert len(tr) >= 4                       # a few orbits in the eclipse season: 2 a orbit
    n = truth["orbit"]["orbital_rate_rad_s"]
    a_sun = np.arcsin(SUN_RADIUS_M / AU_M)
    r_hat = s["r_srf_m"] / np.linalg.norm(s["r_srf_m"], axis=1, keepdims=True)
    for x in tr:
        i = np.searchsorted(t, x["time"])
        assert nu[i - 1] >= 0.5 >= nu[i] or nu[i - 1] <= 0.5 <= nu[i]
        assert x["duration_10_90_s"] >= 1.40 * a_sun / n - 0.2
        half = max(60.0, 2.0 * x["duration_10_90_s"])
        j0, j1 = np.searchsorted(t, [x["time"] - half, x["time"] + half])
        assert {float(nu[j0]), float(nu[j1])} == {0.0, 1.0}
        p = np.sum(s["a_ng_srf"] * s["sun_srf"], axis=1) - 3e-9 * nu * np.sum(r_hat * s["sun_srf"], axis=1)
        step = p[j1] - p[j0]
        # what is left besides -P d(nu): 2e-9 d(r.s), |d(r.s)/dt| <= n
        assert abs(abs(step) - 3e-8) <= 2e-9 * n * 2 * half
        assert np.sign(step) == (1.0 if x["kind"] == "entry" else -1.0)   # a_srp = -P nu s


def test_eclipse_near_window_option(eclipsed):
    """With the option the plan puts a transition inside or within 180 s of some window (the
    recorded distance is checked against the windows here), and the recorded distances agree."""
    _, _, truth = eclipsed
    tr = truth["shadow_transitions"]
    for x in tr:
        d = min(max(w["start"] - x["time"], x["time"] - w["stop"], 0.0) for w in truth["windows"])
        assert x["distance_to_window_s"] == pytest.approx(d, abs=1e-9)
    near = [x for x in tr if x["distance_to_window_s"] <= 180.0 + 30.0]   # 30 s: the plan's 2 s grid and the +-5 s jitter
    assert len(near) >= 1


# --- 6. star-camera-only SCA1B --------------------------------------------------------------------


def test_star_camera_only_noise_is_white_at_the_stated_level(long_event):
    """The SCA1B error (rotation vector of q_true^-1 q_meas, SRF) is white with the stated rms
    per axis: the sample rms of N Gaussian values scatters by 1/sqrt(2N), the lag-1
    autocorrelation by 1/sqrt(N); 3 sd asked."""
    _, sca, truth = long_event
    s = truth["signals"]
    assert truth["noise"]["sca_mode"] == "star_camera"
    err = quat_to_rotation_vector(quat_mul(quat_conj(s["sca_q_true"]), sca.quat.values))
    N = err.shape[0]
    rms = np.sqrt(np.mean(err**2, axis=0))
    assert np.all(np.abs(rms / np.array([12e-6, 12e-6, 35e-6]) - 1.0) < 3 / np.sqrt(2 * N))
    r1 = np.sum(err[1:] * err[:-1], axis=0) / np.sum(err**2, axis=0)
    assert np.all(np.abs(r1) < 3 / np.sqrt(N))
    assert truth["noise"]["sca_srf_rad"] == [0.0, 0.0, 0.0]


# --- 7. torquer-locked coupling into the linear channels ---------------------------------------------


def test_coupling_adds_C_m_to_the_linear_channels():
    """Ideal instrument, same random stream: with C[X_SRF][Y_SRF] = 2e-12 m/s² per A m² the
    only change is 2e-12 m_Y(t) in SRF X, i.e. in AF z (Z_AF = X_SRF); m_Y is the roll and
    yaw dipole, rebuilt here from the truth's windows."""
    base = {"start_gps": T0, "pad_s": 300.0, "ideal_instrument": True}
    C = ((0.0, 2e-12, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    a0, _, t0 = simulate_event(base, np.random.default_rng(9))
    a1, _, t1 = simulate_event({**base, "coupling_m_s2_per_Am2": C}, np.random.default_rng(9))
    assert t0["windows"] == t1["windows"]
    t = a1.time.values
    m = dipole_srf(t, t1["windows"], 27.5, 12.0)
    m_y = np.zeros(t.size)
    for w in t1["windows"]:
        if w["m_axis_srf"] == "Y":
            k = np.floor((t - w["start"]) / 6.0)
            inside = (t >= w["start"]) & (t < w["stop"])
            m_y[inside] = 27.5 * w["m_first_sign"] * (-1.0) ** k[inside]
    assert np.array_equal(m[:, 1], m_y)
    diff = a1.lin_acc.values - a0.lin_acc.values
    # (a + c) - a recovers c to the rounding of the larger a: a few ulp of max |a|
    assert np.max(np.abs(diff[:, 2] - 2e-12 * m_y)) < 4 * np.finfo(float).eps * np.max(np.abs(a0.lin_acc.values))
    assert np.all(diff[:, :2] == 0.0)
    assert t1["coupling_srf_m_s2_per_Am2"] == [list(r) for r in C]
    assert np.array_equal(a1.ang_acc.values, a0.ang_acc.values)


# --- 9. the harsh configuration ----------------------------------------------------------------


def test_harsh_overlay_is_valid_and_sets_what_it_says():
    import yaml

    from testpaths import REPO_ROOT
    from cmoffset.config import deep_update, validate_config
    from cmoffset.simulate.mission import event_options, plan_mission

    harsh = yaml.safe_load((REPO_ROOT / "config" / "simulation_harsh.yaml").read_text())
    assert list(harsh) == ["simulation"]                 # an overlay of simulation: keys only
    base = yaml.safe_load((REPO_ROOT / "config.yaml").read_text())
    cfg = validate_config(deep_update(base, harsh))
    opts = event_options(cfg["simulation"])
    assert opts["sca_mode"] == "star_camera" and opts["eclipse_near_window"] and (opts["mtq_rise_s"] > 0 or opts["mtq_tau_s"] > 0)
    assert cfg["simulation"]["sca_white_urad"] == [12.0, 12.0, 35.0]
    cfg["trims_files"] = {s: str(REPO_ROOT / p) for s, p in cfg["trims_files"].items()}
    specs, _, _, _ = plan_mission(cfg, 3)
    assert specs[0]["sca_mode"] == "star_camera" and specs[2]["span_h"] == (8.0, 12.0)
    assert specs[0]["ang_scale_af"] == specs[2]["ang_scale_af"]
    # angular scale factors as flight instruments have (0.1-1 %), within the estimator's own
    # scale-factor budget: the mission's draw (config seed) lies within 1 % on every axis
    assert cfg["simulation"]["ang_scale_sigma"] <= cfg["estimate"]["scale_factor_sigma"]
    assert np.max(np.abs(specs[0]["ang_scale_af"])) <= 0.01
    # the schema is closed: an unknown simulation key is an error
    bad = deep_update(base, {"simulation": {"sca_modus": "fused"}})
    with pytest.raises(Exception, match="sca_modus"):
        validate_config(bad)


def test_angular_scale_overlay_is_the_harsh_mission_with_per_cent_angular_scales():
    import yaml

    from testpaths import REPO_ROOT
    from cmoffset.config import deep_update, validate_config

    harsh = yaml.safe_load((REPO_ROOT / "config" / "simulation_harsh.yaml").read_text())
    over = yaml.safe_load((REPO_ROOT / "config" / "simulation_angular_scale.yaml").read_text())
    assert list(over) == ["simulation"]
    base = yaml.safe_load((REPO_ROOT / "config.yaml").read_text())
    cfg = validate_config(deep_update(base, over))
    # beyond the estimator's scale-factor budget: the case of the mission calibration (acc_cal)
    assert cfg["simulation"]["ang_scale_sigma"] == 0.03 > 2 * cfg["estimate"]["scale_factor_sigma"]
    # everything else is the harsh mission's
    same = set(harsh["simulation"]) - {"ang_scale_sigma"}
    assert set(over["simulation"]) == set(harsh["simulation"])
    assert {k: over["simulation"][k] for k in same} == {k: harsh["simulation"][k] for k in same}


def test_the_overlays_of_the_calibration_acceptance_are_within_and_beyond_the_budget():
    """angular_scale_small and angular_scale_fused: the demo's mission (fused SCA1B) with angular scales of
    0.3 % (within the 0.6 % budget) and of 3 % (beyond it), the same but for that size."""
    import yaml

    from testpaths import REPO_ROOT
    from cmoffset.config import deep_update, validate_config

    def overlay(name):
        return yaml.safe_load((REPO_ROOT / "config" / f"simulation_{name}.yaml").read_text())

    small, fused = overlay("angular_scale_small"), overlay("angular_scale_fused")
    base = yaml.safe_load((REPO_ROOT / "config.yaml").read_text())
    budget = base["estimate"]["scale_factor_sigma"]
    assert np.allclose(np.abs(validate_config(deep_update(base, small))["simulation"]["ang_scale"]), 0.003)
    assert 0.003 < budget
    assert {k: v for k, v in small["simulation"].items() if k != "ang_scale"} == \
        {k: v for k, v in fused["simulation"].items() if k != "ang_scale"}
    cfg = validate_config(deep_update(base, fused))
    assert np.all(np.abs(cfg["simulation"]["ang_scale"]) == 0.03) and 0.03 > 2 * budget
    assert cfg["simulation"]["lin_scale"] == [0.0, 0.0, 0.0] and cfg["simulation"]["sca_mode"] == "fused"
    assert set(fused["simulation"]) == {"lin_scale", "ang_scale", "ang_misalign_mrad"}


def test_star_camera_overlay_changes_only_the_sca1b_of_the_demo():
    import yaml

    from testpaths import REPO_ROOT
    from cmoffset.config import deep_update, validate_config
    from cmoffset.simulate.mission import plan_mission

    over = yaml.safe_load((REPO_ROOT / "config" / "simulation_star_camera.yaml").read_text())
    assert list(over) == ["simulation"]
    base = yaml.safe_load((REPO_ROOT / "config.yaml").read_text())
    demo = validate_config(base)
    cfg = validate_config(deep_update(base, over))
    for c in (demo, cfg):
        c["trims_files"] = {s: str(REPO_ROOT / p) for s, p in c["trims_files"].items()}
    a, _, _, _ = plan_mission(demo, 3)
    b, _, _, _ = plan_mission(cfg, 3)
    for sa, sb in zip(a, b):
        assert sb["sca_mode"] == "star_camera" and sb["sca_white_srf_rad"] == pytest.approx((12e-6, 12e-6, 35e-6))
        # everything else of the event plan is the demo's
        keep = set(sa) - {"sca_mode", "sca_white_srf_rad"}
        assert {k: sa[k] for k in keep} == {k: sb[k] for k in keep}


def test_yaw_roll_led_option_puts_yaws_where_the_roll_response_leads():
    """The operators' low-latitude yaws as the flight data show them: the commanded torque m x B mostly
    about Z (a yaw), the motion mostly about X (its small roll torque m_y B_z over I_xx ~ I_zz / 5)."""
    _, _, truth = simulate_event({"start_gps": T0, "pad_s": 600.0, "keep_signals": True, "yaw_roll_led": True},
                                 np.random.default_rng(4))
    s = truth["signals"]
    yaws = [w for w in truth["windows"] if w["kind"] == "yaw"]
    assert len(yaws) == 2
    for w in yaws:
        m = (s["time"] >= w["start"]) & (s["time"] < w["stop"])
        tau = np.sqrt(np.mean(s["tau_mtq"][m] ** 2, axis=0))
        wd = np.sqrt(np.mean(s["omega_dot_srf"][m] ** 2, axis=0))
        assert tau[2] > max(tau[0], tau[1])            # the torque: a yaw
        assert wd[0] > wd[2]                           # the response: roll
        assert w["abs_lat_max_deg"] < 30.0             # at low latitude
