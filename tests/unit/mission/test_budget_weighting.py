"""acc_cal's K weighed against the ACC scale budget by information (eqs. cal-4, cal-5), on constructed K.

The measured K of each case is built from a data-only scale error e_a of σ_d,a and the weak prior
σ_p, as :func:`angular_calibration` gives it: C_aa = 1 / (1/σ_d² + 1/σ_p²), K_aa − 1 = C_aa e_a / σ_d².
With the budget σ_b in place of the weak prior the posterior of one axis is, in closed form,
σ'² = 1 / (1/σ_d² + 1/σ_b²) and K'_aa − 1 = σ'² e_a / σ_d².
"""

import numpy as np
import pytest

from cmoffset.mission import angular_scale as ang
from cmoffset.mission import calibration as cal

SB, SP = 0.006, 0.05           # the scale budget (estimate.scale_factor_sigma) and the weak prior


def _measured(sigma_d, e, off_sigma=1e-3):
    """A measured calibration: scales 1 + C e/σ_d² with C the data and the weak prior combined."""
    sigma_d, e = np.asarray(sigma_d, float), np.asarray(e, float)
    c = 1.0 / (1.0 / sigma_d**2 + 1.0 / SP**2)
    K = np.eye(3) + np.diag(c * e / sigma_d**2)
    cov = np.diag(np.full(9, off_sigma**2))
    cov[[0, 4, 8], [0, 4, 8]] = c
    return {"K": K, "cov_k": cov, "prior_scale_sigma": SP}


def _closed_form(sigma_d, e):
    post = 1.0 / (1.0 / np.asarray(sigma_d, float) ** 2 + 1.0 / SB**2)
    return post * np.asarray(e, float) / np.asarray(sigma_d, float) ** 2, np.sqrt(post)


def test_the_budget_decides_where_K_is_poorly_measured_and_the_data_where_well():
    ratio = 100.0
    sd = np.array([ratio * SB, SB, SB / ratio])            # K measured at σ ≫, =, ≪ the budget
    e = 0.5 * np.sqrt(sd**2 + SB**2)                       # half a predicted σ: inside the budget (eq. cal-5)
    m = _measured(sd, e)
    out = ang.budget_weighted_calibration(m, SB, 0.01)
    k, s = np.diag(out["K"]) - 1.0, np.diag(out["sigma_K"])
    k_cf, s_cf = _closed_form(sd, e)
    # the GLS combination exactly (the weak prior replaced by the budget, not added to it)
    assert np.allclose(k, k_cf, rtol=1e-9, atol=0) and np.allclose(s, s_cf, rtol=1e-9)
    assert out["weighting"]["within_budget"].all()
    # σ_d ≫ σ_b: K → I and σ → σ_b, to the relative order (σ_b/σ_d)²
    assert abs(k[0]) <= abs(e[0]) / ratio**2 and s[0] == pytest.approx(SB, rel=1.0 / ratio**2)
    # σ_d = σ_b: halfway, σ_b/√2
    assert k[1] == pytest.approx(e[1] / 2, rel=1e-9) and s[1] == pytest.approx(SB / np.sqrt(2), rel=1e-9)
    # σ_d ≪ σ_b: the measured K (itself e to 1 + (σ_d/σ_p)²) and its σ, to the relative order (σ_d/σ_b)²
    meas = np.diag(m["K"])[2] - 1.0
    assert k[2] == pytest.approx(meas, rel=1.0 / ratio**2) and s[2] == pytest.approx(sd[2], rel=1.0 / ratio**2)
    # the weight of the measured scale: r / (C + r), the closed form's σ'² / C
    assert np.allclose(out["weighting"]["measured_weight"], s_cf**2 / np.diag(m["cov_k"])[[0, 4, 8]], rtol=1e-9)
    # the measured calibration is kept beside the weighed one; the misalignments are left as measured
    assert np.array_equal(out["K_measured"], m["K"])
    assert np.allclose(np.delete(out["K"].ravel(), [0, 4, 8]), np.delete(m["K"].ravel(), [0, 4, 8]))


def test_an_entry_the_data_do_not_inform_gets_the_budget():
    """Held at the weak prior (K = 1, σ_p): the budget replaces it, K = 1 with σ = σ_b exactly."""
    m = _measured([1.0, 1.0, 1.0], [0.0, 0.0, 0.0])
    m["cov_k"][[0, 4, 8], [0, 4, 8]] = SP**2
    out = ang.budget_weighted_calibration(m, SB)
    assert np.allclose(np.diag(out["K"]), 1.0) and np.allclose(np.diag(out["sigma_K"]), SB, rtol=1e-12)


def test_a_scale_outside_the_budget_is_kept_as_measured():
    """A 3 % scale measured to 0.3 %: z = 0.03 / √(0.003² + 0.006²) = 4.5 > Φ⁻¹(1 − 0.005) = 2.58."""
    sd = np.array([0.003, 0.003, 0.003])
    m = _measured(sd, [0.03, 0.0, 0.0])
    out = ang.budget_weighted_calibration(m, SB, 0.01)
    w = out["weighting"]
    assert w["within_budget"].tolist() == [False, True, True]
    assert abs(w["z"][0]) == pytest.approx((m["K"][0, 0] - 1.0) / np.sqrt(m["cov_k"][0, 0] + SB**2), rel=1e-12)
    assert out["K"][0, 0] == m["K"][0, 0] and out["sigma_K"][0, 0] == np.sqrt(m["cov_k"][0, 0])
    assert out["sigma_K"][1, 1] < np.sqrt(m["cov_k"][4, 4])          # the others weighed
    # the rejection is at the stated rate: at α = 1e-6 (|z| > 4.9) the 4.5σ scale is within the budget
    assert ang.budget_weighted_calibration(m, SB, 1e-6)["weighting"]["within_budget"].all()


def test_k_prior_weak_keeps_the_measured_K_and_the_report_says_which():
    m = _measured([0.004, 0.004, 0.004], [0.002, -0.001, 0.0])
    cfg_w = {"mission": {"k_prior": "weak"}, "estimate": {"scale_factor_sigma": SB}}
    cfg_b = {"mission": {"k_prior": "scale_budget", "budget_false_alarm": 0.01}, "estimate": {"scale_factor_sigma": SB}}
    weak = cal.weighed_calibration(m, cfg_w)
    assert np.array_equal(weak["K"], m["K"]) and weak["weighting"]["method"] == "weak"
    assert "measured K" in cal.weighting_line("C", {**weak, "prior_scale_sigma": SP})
    weighed = cal.weighed_calibration(m, cfg_b)
    line = cal.weighting_line("C", weighed)
    assert line.startswith("GRACE-FO C: acc_cal's K weighed against the ACC scale budget ±0.6 %")
    assert line.count("measured weight") == 3
