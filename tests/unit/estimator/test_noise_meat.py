"""The HAC sandwich meat against its definition written out lag by lag."""

import numpy as np
import pytest

from cmoffset.estimator.noise import sandwich_meat


@pytest.mark.parametrize("taper", ["none", "bartlett", "parzen"])
def test_sandwich_meat_is_the_lag_sum_written_out(taper):
    """M = Σ_a Σ_τ w(τ) γ_a(τ) Σ_k B_ka B_(k+τ)aᵀ, the τ > 0 terms with their transposes, with
    γ_a the biased autocovariance over the valid samples and invalid samples entering as zero
    (module docstring); by explicit loops, on data with gaps and a lag longer than the window."""
    rng = np.random.default_rng(11)
    m, p = 40, 4
    B = rng.normal(size=(m, 3, p))
    e = rng.normal(size=(m, 3))
    valid = rng.random(m) > 0.2
    for max_lag in (7, 100):
        L = min(max_lag, m - 1)
        x = np.arange(L + 1) / (L + 1)
        w = {"none": np.ones(L + 1), "bartlett": 1 - x,
             "parzen": np.where(x <= 0.5, 1 - 6 * x**2 + 6 * x**3, 2 * (1 - x) ** 3)}[taper]
        want = np.zeros((p, p))
        n = valid.sum()
        for a in range(3):
            ea = np.where(valid, e[:, a], 0.0)
            Ba = np.where(valid[:, None], B[:, a, :], 0.0)
            for tau in range(L + 1):
                gamma = np.sum(ea[: m - tau] * ea[tau:]) / n
                G = sum(np.outer(Ba[k], Ba[k + tau]) for k in range(m - tau))
                want += w[tau] * gamma * (G if tau == 0 else G + G.T)
        got = sandwich_meat(B, e, valid, max_lag, taper)
        assert np.allclose(got, 0.5 * (want + want.T), rtol=1e-12, atol=1e-12 * np.abs(want).max())
