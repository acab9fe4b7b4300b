"""σ raised to the Cramér–Rao bound, and an SCA1B solution that says when it has no information.

No unbiased estimator scatters less than the Cramér–Rao bound, so a reported σ below it is too
small (:func:`cmoffset.estimator.solution.raise_to_bound`). A pooled noise Monte Carlo of the harsh simulated
mission (24 events × 4 draws) found the SCA1B errors-in-variables σ about 5 % above the joint bound
in 95 of 96 draws; in the last one the errors-in-variables normal matrix was not positive definite,
the time-domain least squares was kept, and its σ (linear noise only) was 0.3-0.6 × the bound, with
a 5σ error. Such an event has no SCA1B solution now (status underdetermined), and σ is never below
the joint bound."""


import numpy as np
import pandas as pd
import pytest
import yaml

from cmoffset.attitude.eiv import sigma_raised_to_joint_crb
from cmoffset.attitude.quaternions import quat_multiply
from cmoffset.event import estimate_event_from_datasets
from cmoffset.simulate import simulate_event
from cmoffset.simulate.rotations import small_rotation_quat
from cmoffset.estimator.solution import raise_to_bound
from testpaths import REPO_ROOT

CFG = yaml.safe_load((REPO_ROOT / "config.yaml").read_text())
WHITE_SRF_RAD = np.array([12e-6, 12e-6, 35e-6])  # star camera alone


def test_raise_to_bound_scales_rows_and_columns_and_keeps_correlations():
    sig = np.array([1.0, 2.0, 3.0])
    rho = np.array([[1.0, 0.3, -0.2], [0.3, 1.0, 0.5], [-0.2, 0.5, 1.0]])
    cov = rho * np.outer(sig, sig)
    crb = np.array([2.0, 1.0, np.nan])  # x below its bound, y above, z without one
    cov_r, sig_r = raise_to_bound(cov, sig, crb)
    np.testing.assert_allclose(sig_r, [2.0, 2.0, 3.0])
    np.testing.assert_allclose(np.sqrt(np.diag(cov_r)), sig_r)
    np.testing.assert_allclose(cov_r / np.outer(sig_r, sig_r), rho)


def test_sca1b_sigma_raised_to_joint_bound_with_total_in_quadrature():
    sol = {"sigma_srf_um": [0.73, 4.0, None], "crb_srf_um": [2.36, 3.0, None],
           "sigma_scale_srf_um": [0.5, 0.0, None],
           "cov_srf_um2": [[0.73**2, 0.1, None], [0.1, 16.0, None], [None, None, None]]}
    sigma_raised_to_joint_crb(sol)
    np.testing.assert_allclose(sol["sigma_srf_um"][:2], [2.36, 4.0])
    assert sol["sigma_srf_um"][2] is None and sol["sigma_raised_to_crb"] == [True, False, False]
    np.testing.assert_allclose(sol["sigma_total_srf_um"][0], np.hypot(2.36, 0.5))
    # the off-diagonal term scaled by the same factor as its row (correlation kept)
    np.testing.assert_allclose(sol["cov_srf_um2"][0][1], 0.1 * 2.36 / 0.73)


@pytest.fixture(scope="module")
def event():
    acc, sca, truth = simulate_event({"start_gps": 581_500_000.0 + 4 * 86400 * 37, "thrusters": False},
                                     np.random.default_rng(4))
    ws = pd.DataFrame([{"kind": w["kind"], "axis": w["axis_af"], "start": w["start"], "stop": w["stop"],
                        "score": 1.0} for w in truth["windows"]])
    lo, hi = ws["start"].min() - 900.0, ws["stop"].max() + 900.0
    return acc.sel(time=slice(lo, hi)), sca.sel(time=slice(lo, hi)), ws


@pytest.mark.parametrize("noise_factor", [1.0, 3.0])
def test_sca1b_sigma_never_below_bound_or_no_solution(event, noise_factor):
    """With the star camera's own noise (12/12/35 µrad) the yaw windows' attitude amplitudes have
    an SNR of about 2; three times that noise leaves the errors-in-variables information of this
    event non-positive. Either way the SCA1B result is honest: a solution with σ at or above the
    joint bound, or none (underdetermined, the time-domain least squares kept for inspection)."""
    acc, sca0, ws = event
    sca = sca0.copy(deep=True)
    q0 = sca0["quat"].values
    rng = np.random.default_rng(0)
    sca["quat"].values[:] = quat_multiply(q0, small_rotation_quat(rng.standard_normal((q0.shape[0], 3)) * WHITE_SRF_RAD * noise_factor))
    r = estimate_event_from_datasets(acc, ws, CFG, sca_ds=sca)
    s = r["sca1b"]
    assert r["acc"]["status"] == "ok"
    if noise_factor == 1.0:
        assert s["status"] == "ok" and s["weighting"].startswith("per-window amplitude noise")
        # the errors-in-variables σ itself respects the bound (no estimator beats it): not raised
        assert s["sigma_raised_to_crb"] == [False, False, False]
        assert np.all(np.array(s["sigma_srf_um"]) >= np.array(s["crb_srf_um"]))
    else:
        assert s["status"].startswith("underdetermined: x, y, z (SRF; errors in variables")
        assert s["d_srf_um"] == [None, None, None] and s["sigma_srf_um"] == [None, None, None]
        assert all(np.isfinite(v) for v in s["d_uncorrected_srf_um"])
