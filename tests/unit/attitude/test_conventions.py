"""Frames and signs checked on the data: the ACC angular channels against SCA1B.

A sign error on one ACC angular axis, or a wrong AF->SRF mapping, must give the event status
``convention_mismatch`` naming the axis, instead of being absorbed by the SCA1B-ACC lag search
(a sign flip looks like a half-period, 6 s, shift of the 12 s square wave)."""

import copy

import numpy as np
import pandas as pd
import pytest
import yaml

from cmoffset.event import estimate_event_from_datasets
from cmoffset.simulate import simulate_event
from cmoffset.estimator.windows import detect_windows
from testpaths import REPO_ROOT

CFG = yaml.safe_load((REPO_ROOT / "config.yaml").read_text())


@pytest.fixture(scope="module")
def event():
    acc, sca, truth = simulate_event({"start_gps": 581_500_000.0 + 5 * 86400 * 37}, np.random.default_rng(5))
    win = detect_windows(acc, pd.DataFrame([{"start": truth["start"], "stop": truth["stop"]}]), CFG)
    return acc, sca, truth, win


def test_consistent_event_passes_and_reports_gains(event):
    acc, sca, truth, win = event
    r = estimate_event_from_datasets(acc, win, CFG, sca_ds=sca)
    chk = r["sca1b"]["convention_check"]
    assert r.get("status") != "convention_mismatch" and not chk["mismatch"]
    assert abs(chk["lag_s"]) < 0.5 * 12.0 / 4  # far from a half-period shift
    nu = chk["independent_values"]
    for rec in chk["per_axis"]:
        if not rec["checked"]:
            continue
        # the simulated ACC angular scale factors are within ±1 % (uniform); the gain of a
        # regression with correlation ρ over ν independent values scatters by
        # sqrt((1 - ρ²) / ν) / ρ (relative): 3 of those on top
        rho = rec["expected_correlation"]
        tol = 0.01 + 3 * np.sqrt((1 - rho**2) / nu) / rho
        assert abs(rec["gain"] - 1.0) <= tol, rec
        assert r["angular_gain_acc_over_sca1b"][rec["axis_af"]] == rec["gain"]
    # the driven axes of this event (roll about AF z, pitch about AF x) have the SNR to be checked
    assert {rec["axis_af"] for rec in chk["per_axis"] if rec["checked"]} >= {"x", "z"}


@pytest.mark.parametrize("axis", ["x", "z"])
def test_flipped_acc_angular_sign_is_a_convention_mismatch(event, axis):
    acc, sca, truth, win = event
    bad = acc.copy(deep=True)
    j = "xyz".index(axis)
    bad["ang_acc"].values[:, j] *= -1.0
    r = estimate_event_from_datasets(bad, win, CFG, sca_ds=sca)
    assert r["status"] == "convention_mismatch"
    assert f"AF {axis}" in r["reason"]
    # the per-method rows (cm_offsets.csv, events.csv) say so too, and stay out of the statistics
    assert r["acc"]["status"] == r["sca1b"]["status"] == "convention_mismatch"
    rec = [p for p in r["sca1b"]["convention_check"]["per_axis"] if p["axis_af"] == axis][0]
    assert rec["gain"] < 0


def test_wrong_af_to_srf_is_a_convention_mismatch(event):
    acc, sca, truth, win = event
    cfg = copy.deepcopy(CFG)
    cfg["af_to_srf"] = {"x": "-Y", "y": "-Z", "z": "+X"}  # a proper rotation, but not GRACE's
    r = estimate_event_from_datasets(acc, win, cfg, sca_ds=sca)
    assert r["status"] == "convention_mismatch"
    assert "AF x" in r["reason"]


@pytest.mark.parametrize("gain, rho, rho_exp, checked, sd_z, expect", [
    # measured on the simulated missions (sd_z = 1/sqrt(nu - 3) of each event)
    (-1.01, -0.998, 0.997, True, 0.074, "negative"),   # demo event, ACC AF x sign flipped
    (-0.83, -0.976, 0.0, False, 0.15, "negative"),     # the same event, AF z flipped (its rho_exp unknown)
    (-0.03, -0.361, 0.129, False, 0.067, None),        # harsh, consistent: a roll leaking in through
                                                       # the ACC misalignment on a weak yaw axis
    (0.90, 0.8999, 0.954, True, 0.061, None),          # harsh, consistent: just below 0.9, far above 0
    (0.30, 0.20, 0.99, True, 0.07, "correlation"),     # a driven axis that SCA1B does not see: an axis error
    (0.95, 0.95, 0.99, True, 0.07, None),
])
def test_axis_verdict_tells_convention_errors_from_what_is_none(gain, rho, rho_exp, checked, sd_z, expect):
    from cmoffset.attitude.conventions import axis_convention_verdict
    v = axis_convention_verdict(gain, rho, rho_exp, checked, sd_z, 0.9)
    assert (v is None) if expect is None else (v is not None and v.startswith({"negative": "negative ACC/SCA1B angular gain",
                                                                               "correlation": "in-band"}[expect]))
