"""Robust without throwing away the best data: strong windows stay, torquer edges are not pulses.

The strongest windows of an event (the high-latitude rolls) carry most of the SRF y information.
A torquer whose current follows each switch as a coil does (first order, time constant 0.15 s)
and an accelerometer with per-axis scale errors of 0.5 % give a misfit proportional to the signal:
neither may be taken for thruster pulses, and neither may drop the window. Thruster activations
from THR1B replace the detector's flags, the detector becomes their cross-check.
"""

import numpy as np
import pytest
from scipy import ndimage

from cmoffset.config import load_config
from cmoffset.estimator.pulses import activation_mask, cross_check_activations, pulse_intervals
from cmoffset.simulate.event import dipole_srf

FS, T = 10.0, 12.0


def test_first_order_torquer_follows_each_switch_with_its_time_constant():
    """m(e_k + τ) - c_k = (m(e_k) - c_k) / e, continuous at the edges, zero long after the stop."""
    tau = 0.15
    w = [{"start": 100.0, "stop": 136.0, "m_axis_srf": "Y", "m_first_sign": 1.0}]
    e = 100.0 + 6.0 * np.arange(7)
    m0 = dipole_srf(e, w, 27.5, T, tau_s=tau)[:, 1]
    m1 = dipole_srf(e + tau, w, 27.5, T, tau_s=tau)[:, 1]
    level = 27.5 * np.array([1, -1, 1, -1, 1, -1, 0.0])
    # after 6 s = 40 tau the previous switch has settled to exp(-40) of its step
    assert m0[0] == 0.0
    np.testing.assert_allclose(m0[1:], level[:-1], atol=1e-12 * 27.5)
    np.testing.assert_allclose(m1 - level, (m0 - level) / np.e, rtol=1e-12, atol=1e-12)
    left = dipole_srf(e[1:] - 1e-9, w, 27.5, T, tau_s=tau)[:, 1]
    np.testing.assert_allclose(left, m0[1:], atol=27.5 * 2e-8 / tau)   # continuous (slope 2 m/τ at most)
    assert dipole_srf(np.array([136.0 + 60 * tau]), w, 27.5, T, tau_s=tau)[0, 1] == 0.0
    with pytest.raises(ValueError, match="at most one"):
        dipole_srf(e, w, 27.5, T, rise_s=0.05, tau_s=tau)


def test_cross_check_activations_reports_both_sides():
    detected = [(10.0, 10.6), (50.0, 50.4)]
    acts = [(10.5, 10.7), (80.0, 80.2)]
    unmatched, missed = cross_check_activations(detected, acts, 1.0)
    assert unmatched == [(50.0, 50.4)] and missed == [(80.0, 80.2)]
    # within the tolerance: 0.9 s apart matches, 1.1 s does not
    assert cross_check_activations([(0.0, 0.1)], [(1.0, 1.1)], 1.0) == ([], [])
    assert cross_check_activations([(0.0, 0.1)], [(1.2, 1.3)], 1.0) == ([(0.0, 0.1)], [(1.2, 1.3)])
    t = np.arange(0.0, 20.0, 0.1)
    m = activation_mask(t, [(5.0, 5.2)], 0.5)
    assert t[m].min() == pytest.approx(4.5) and t[m].max() == pytest.approx(5.7)


@pytest.fixture(scope="module")
def strong_roll_event():
    """A simulated event with an inductive torquer (τ = 0.15 s), scale errors of 0.5 % on every
    linear and angular axis, the ACC noise x 0.02 (every window 50x stronger against the noise
    than the nominal simulation: the strongest SNR at which the 0.5 % scale errors are several
    noise sd, as in the roll windows of real GRACE-FO data; the previous release bridged 30
    "pulses" in each roll window and dropped both), one thruster pulse inside a roll window and
    the usual ones between the windows. Returned with the configuration of the previous
    release's rules beside today's."""
    import copy

    from cmoffset.estimator.prepare import prepare_event
    from cmoffset.simulate import simulate_event

    acc, sca, truth = simulate_event({"start_gps": 581_500_000.0 + 4 * 86400 * 3, "mtq_tau_s": 0.15,
                                      "lin_scale_af": (0.005, -0.005, 0.005), "ang_scale_af": (-0.005, 0.005, 0.005),
                                      "acc_noise_scale": 0.02, "thruster_inside_window": True,
                                      "thruster_inside_kind": "roll"}, np.random.default_rng(4))
    cfg = load_config(overrides={"source": "synthetic"})
    old = copy.deepcopy(cfg)
    old["estimate"]["residual_test"] = "drop"
    old["filters"]["pulse_max_per_window"] = -1
    wins = [{"kind": w["kind"], "axis": str(w.get("axis_af", "")), "start": w["start"], "stop": w["stop"]}
            for w in truth["windows"]]
    prep = prepare_event(acc, wins, cfg)
    return acc, sca, truth, cfg, wins, prep, old


def _samples_of(t, pulses, inside_only=None):
    m = np.zeros(t.size, bool)
    for p in pulses:
        if inside_only is None or (p["inside_window"] is not None) == inside_only:
            m |= (t >= p["start"]) & (t < p["stop"])
    return m


@pytest.mark.integration      # a whole 8-window event simulated and solved twice (about 25 s)
def test_strong_roll_window_inductive_torquer_scale_errors_no_flags_pulse_found_window_kept(strong_roll_event):
    from cmoffset.event import solve_event

    acc, sca, truth, cfg, wins, prep, old = strong_roll_event
    t = prep["time"].values
    flag = prep["pulse"].values.astype(bool)
    real = _samples_of(t, truth["thruster_pulses"], inside_only=True)
    assert real.any()
    # the real pulse inside the roll window is found, every sample of it
    assert flag[real].all()
    # nothing else flagged inside the roll windows: margin 0.5 s and a sample around the pulse
    # allowed (the other windows, at this SNR, keep one stretch at the burst's last switch, where
    # the pointing control switches back on: not a torquer edge, and not modelled)
    near = ndimage.binary_dilation(real, np.ones(2 * 6 + 1, bool))
    for w in [w for w in wins if w["kind"] == "roll"]:
        sel = (t >= w["start"]) & (t < w["stop"])
        assert not (flag & sel & ~near).any(), f"{w['kind']} window at {w['start']}: torquer edges flagged"
    import json

    retested = json.loads(prep.attrs["pulse_check"])["flags_withdrawn"]
    assert {r["start"] for r in retested} >= {w["start"] for w in wins if w["kind"] == "roll"}
    assert all(r["n_flagged"] > 5 for r in retested)   # the edges against the series' noise: dozens
    est = solve_event(prep, wins, cfg, sca_ds=sca, event_id=truth["event_id"])
    acc_sol = est["acc"]
    assert acc_sol["status"] == "ok"
    assert acc_sol["windows_dropped"] == []           # no window dropped, the rolls least of all
    info = acc_sol["information"]
    roll_share_y = sum(w["share_srf"][1] for w in info["per_window"] if w["kind"] == "roll")
    assert roll_share_y > 0.5                          # the rolls carry most of the SRF y information
    # a down-weighted window gives up 1 - 1/factor of its information, never all of it
    assert info["lost_share_srf"][1] < roll_share_y
    for w in acc_sol["windows_downweighted"]:
        assert w["p_value"] < 1e-3 and min(w["variance_factor_af"]) >= 1.0
    # the previous release's rules, same data: the rolls bridged away or dropped
    from cmoffset.estimator.prepare import prepare_event

    before = solve_event(prepare_event(acc, wins, old), wins, old, event_id=truth["event_id"])["acc"]
    assert {w["start"] for w in wins if w["kind"] == "roll"} <= {d["start"] for d in before["windows_dropped"]}


def test_thruster_intervals_replace_the_detector_which_cross_checks_them(strong_roll_event):
    from cmoffset.estimator.prepare import prepare_event

    acc, sca, truth, cfg, wins, prep_det, old = strong_roll_event
    pulses = truth["thruster_pulses"]
    inside = [p for p in pulses if p["inside_window"] is not None][0]
    acts = [(p["start"], p["stop"]) for p in pulses if p is not inside]      # THR1B without the inside pulse
    fake = (wins[0]["start"] - 400.0, wins[0]["start"] - 399.9)              # and one the ACC cannot see
    prep = prepare_event(acc, wins, cfg, thruster_intervals=acts + [fake])
    import json

    check = json.loads(prep.attrs["pulse_check"])
    assert prep.attrs["pulse_source"] == "thr1b" and check["source"] == "thr1b"
    t = prep["time"].values
    flag = prep["pulse"].values.astype(bool)
    expected = activation_mask(t, [a for a in acts + [fake] if a[1] >= t[0] and a[0] <= t[-1]], 0.5)
    assert np.array_equal(flag, expected)              # the activations are what is bridged
    # the detector saw the inside pulse that THR1B (here) lacks, and not the fake activation
    assert any(a - 1.0 <= inside["stop"] and inside["start"] - 1.0 <= b for a, b in check["detector_without_activation"])
    assert [fake[0], fake[1]] in check["activations_missed"]
    assert check["n_activations"] == len([a for a in acts + [fake] if a[1] >= t[0] and a[0] <= t[-1]])
    assert check["n_detected"] == len(pulse_intervals(prep_det["time"].values, prep_det["pulse"].values.astype(bool)))
