"""The SCA1B solution with a noisy star camera.

With white attitude noise of 12, 12, 35 µrad per 1 Hz sample about SRF X, Y, Z (a star camera
alone, as during a manoeuvre), the rates differentiated from the quaternions carry noise of
the order of the manoeuvre's own ω̇ in the band, and a least-squares solution that treats
them as exact shrinks toward zero (errors in variables). The parametric solution fits a
square-wave attitude model per window to the SCA1B attitude alone and corrects the
remaining amplitude noise, each window weighted by its own attitude and linear noise
(cmoffset.attitude.eiv.amplitude_gls). Checked here by Monte Carlo
over attitude and accelerometer noise on one event: unbiased, and σ honest."""


import numpy as np
import pandas as pd
import pytest
import yaml

from cmoffset.attitude.quaternions import quat_multiply
from cmoffset.event import estimate_event_from_datasets
from cmoffset.simulate import simulate_event
from cmoffset.simulate import instruments as ins
from testpaths import REPO_ROOT

# Monte Carlo over star-camera noise draws: minutes; run by `make test-all`, not by `make test` (CI)
pytestmark = pytest.mark.slow

CFG = yaml.safe_load((REPO_ROOT / "config.yaml").read_text())
WHITE_SRF_RAD = np.array([12e-6, 12e-6, 35e-6])
N_MC = 30


def _exp(theta):
    a = np.linalg.norm(theta, axis=-1, keepdims=True)
    k = np.where(a > 0, np.sin(a / 2) / np.where(a > 0, a, 1), 0.5)
    return np.concatenate([np.cos(a / 2), theta * k], axis=-1)


@pytest.fixture(scope="module")
def mc():
    acc0, sca0, truth = simulate_event({"start_gps": 581_500_000.0 + 4 * 86400 * 37, "ideal_instrument": True,
                                        "thrusters": False}, np.random.default_rng(4))
    ws = pd.DataFrame([{"kind": w["kind"], "axis": w["axis_af"], "start": w["start"], "stop": w["stop"],
                        "score": 1.0} for w in truth["windows"]])
    lo, hi = ws["start"].min() - 900.0, ws["stop"].max() + 900.0
    acc0 = acc0.sel(time=slice(lo, hi))
    sca0 = sca0.sel(time=slice(lo, hi))
    rng = np.random.default_rng(99)
    n, q0 = acc0.sizes["time"], sca0["quat"].values
    out = {"par": [], "sig": [], "crb": [], "crb_acc": []}
    for k in range(N_MC):
        acc = acc0.copy(deep=True)
        for j in range(3):
            acc["lin_acc"].values[:, j] += ins.coloured_noise(n, 10.0, ins.LIN_ASD_AF[j], ins.NOISE_CORNER_HZ, rng)
            acc["ang_acc"].values[:, j] += ins.coloured_noise(n, 10.0, ins.ANG_ASD_AF[j], ins.NOISE_CORNER_HZ, rng)
        sca = sca0.copy(deep=True)
        sca["quat"].values[:] = quat_multiply(q0, _exp(rng.standard_normal((q0.shape[0], 3)) * WHITE_SRF_RAD))
        r = estimate_event_from_datasets(acc, ws, CFG, sca_ds=sca)
        s = r["sca1b"]
        out["par"].append(np.array(s["d_srf_um"], float))
        out["sig"].append(np.array(s["sigma_srf_um"], float))
        out["crb"].append(np.array(s["crb_srf_um"], float))
        out["crb_acc"].append(np.array(r["acc"]["crb_srf_um"], float))
    out = {k: np.array(v) for k, v in out.items()}
    out["d_true"] = np.asarray(truth["d_srf_m"]) * 1e6
    return out


def test_parametric_sca1b_is_unbiased_and_its_sigma_honest(mc):
    err = mc["par"] - mc["d_true"]
    spread = np.std(err, axis=0, ddof=1)
    # unbiased: the mean error over N_MC draws within 3 of its standard error
    assert np.all(np.abs(err.mean(axis=0)) < 3 * spread / np.sqrt(N_MC))
    # honest σ: the sample sd of N_MC values scatters by 1/sqrt(2 (N_MC - 1)) (13 %), the
    # mean reported σ by its own relative sd / sqrt(N_MC): 3 of the combined sd
    ratio = mc["sig"].mean(axis=0) / spread
    rel_sd = np.sqrt(1 / (2 * (N_MC - 1)) + (mc["sig"].std(axis=0) / mc["sig"].mean(axis=0)) ** 2 / N_MC)
    assert np.all(np.abs(ratio - 1.0) < 3 * rel_sd), (ratio, rel_sd)
    # the joint (ACC linear + SCA1B) Cramér–Rao bound is reported beside the ACC one; no
    # unbiased estimator beats it: the spread is at least the bound, within the sd's scatter
    crb = np.sqrt(np.mean(mc["crb"] ** 2, axis=0))
    assert np.all(np.isfinite(crb)) and np.all(np.isfinite(mc["crb_acc"]))
    assert np.all(spread >= crb * (1 - 3 / np.sqrt(2 * (N_MC - 1))))
