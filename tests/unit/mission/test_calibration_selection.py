"""The window selection of the angular calibration (cmoffset.mission.angular_scale.angular_calibration)
does not bias K: it is made on the ACC amplitude β, not on the noisy SCA1B amplitude y.

Pure arrays, fast (CI). The windows are like the simulator's (one dominant axis, off-axis parts
of a few per cent), with true SCA1B SNRs of 4-25 around the default threshold of 10, where a
selection on the observed |y|/σ keeps the windows whose noise happened to enlarge |y|
(that old rule's bias, measured with this Monte Carlo, was about -0.1 % on K's diagonal, one
standard error: small, but a selection on β is unbiased by construction).
"""

import numpy as np

from cmoffset.mission import angular_scale as ang
from cmoffset.simulate.event import angular_gain_matrix

K_TRUE = angular_gain_matrix((0.03, -0.03, 0.02), (1.0e-3, -0.5e-3, 0.7e-3))


def _pairs(rng, n_windows=60, snr=(4.0, 25.0)):
    pairs = []
    for w in range(n_windows):
        main = w % 3
        y_true = rng.normal(0.0, 0.05e-5, 3)
        y_true[main] = rng.choice([-1.0, 1.0]) * rng.uniform(0.5e-5, 1.5e-5)
        sd_y = abs(y_true[main]) / rng.uniform(*snr) * np.ones(3)
        sd_b = sd_y / 100.0
        y = y_true + rng.normal(0.0, sd_y)
        beta = K_TRUE @ y_true + rng.normal(0.0, sd_b)
        pairs.append({"beta_af": beta, "var_beta_af": sd_b**2, "y_af": y, "var_y_af": sd_y**2,
                      "snr_sca": float(np.max(np.abs(y) / sd_y)),
                      "snr_sca_expected": ang.sca_snr_expected(beta, sd_y**2)})
    return pairs


def _mc(n_mc: int = 150):
    rng = np.random.default_rng(11)
    est = []
    for _ in range(n_mc):
        pairs = _pairs(rng)
        c = ang.angular_calibration(pairs, min_sca_snr=10.0, scale_sigma=1.0, misalign_sigma_rad=1.0)
        est.append(np.diag(c["K"]))
    est = np.array(est)
    return est.mean(axis=0), est.std(axis=0, ddof=1) / np.sqrt(n_mc)


def test_selection_on_the_acc_amplitude_leaves_k_unbiased():
    mean, se = _mc()
    # the mean of 150 draws within 3 standard errors of the truth, on every diagonal entry
    assert np.all(np.abs(mean - np.diag(K_TRUE)) < 3.0 * se), (mean, np.diag(K_TRUE), se)


def test_expected_snr_ignores_axes_without_a_usable_variance():
    assert ang.sca_snr_expected([2.0, 1.0, 4.0], [1.0, 0.0, np.nan]) == 2.0
    assert ang.sca_snr_expected([1.0, 1.0, 1.0], [0.0, -1.0, np.inf]) == 0.0
