"""The Cramér–Rao bound of all windows is that of the model the solution fits.

Where a step of the linear accelerations is regressed with d (three amplitudes per step, one
per AF axis), any estimator must estimate those amplitudes too: the honest bound of all windows
holds them, as the bound of the windows used does. A nuisance parameter can only take
information away: a regressor with exactly a window's own signal shape takes all that window
says about d (the bound is then that of the other windows alone), one that is zero over every
window takes nothing (the bound is that of d alone, and the report says so)."""

import numpy as np
import pytest

from cmoffset.estimator.prepare import PreparedEvent
from cmoffset.estimator.solution import information_report

FS, T = 10.0, 12.0
S_WHITE = np.array([1e-9, 1e-10, 1e-10]) ** 2     # one-sided PSD per AF axis, (m/s²)²/Hz


def _event():
    """Three 180 s square-wave ω̇ bursts about AF x, y and z (each informs two components of d),
    600 s apart, white noise PSD, the whole band counted."""
    t = np.arange(0.0, 2400.0, 1.0 / FS)
    wd = np.zeros((t.size, 3))
    wins = []
    for k, (ax, start) in enumerate(((0, 300.0), (1, 1000.0), (2, 1700.0))):
        m = (t >= start) & (t < start + 180.0)
        wd[m, ax] = 1e-5 * np.where(np.mod(t[m] - start, T) < T / 2, 1.0, -1.0)
        wins.append({"kind": "xyz"[ax], "axis": "xyz"[ax], "start": start, "stop": start + 180.0})
    n0, n3 = np.zeros(t.size, bool), np.zeros((t.size, 3))
    prep = PreparedEvent(time=t, lin_f=n3, omega_dot_f=wd, omega=n3, products_f=np.zeros((t.size, 6)),
                         bad=n0, bridged=n0, pulse=n0, segments=[slice(0, t.size)], pulses=[], fs=FS,
                         sos=np.zeros((0, 6)), zero_phase=True, delay_s=0.0, lin_raw=n3, ang_raw=wd)
    f_psd = np.linspace(0.0, FS / 2, 257)
    S_psd = np.broadcast_to(S_WHITE, (f_psd.size, 3)).copy()
    return prep, wd, np.zeros((t.size, 6)), wins, f_psd, S_psd


def _report(prep, wd, prod, wins, f_psd, S_psd, nuisance=None):
    return information_report(prep, wd, prod, wins, [], f_psd, S_psd, lambda f: np.ones(f.size, bool),
                              np.eye(3), [1.0, 1.0, 1.0], None, nuisance)


def test_a_nuisance_with_a_windows_own_signal_takes_all_its_information():
    prep, wd, prod, wins, f_psd, S_psd = _event()
    alone = _report(prep, wd, prod, wins, f_psd, S_psd)
    assert alone["crb_model"] == "d"
    # the z burst's ω̇ as a step-like regressor on every axis: l_b = ±ω̇_z d_c + g c_b in that
    # window, so c_b absorbs all of it; the bound is that of the x and y bursts alone
    g = wd[:, 2].copy()
    full = _report(prep, wd, prod, wins, f_psd, S_psd, nuisance=[g])
    others = _report(prep, wd, prod, wins[:2], f_psd, S_psd)
    assert full["crb_model"] == "d and 3 step amplitudes (nuisance)"
    np.testing.assert_allclose(full["crb_all_windows_srf_um"], others["crb_all_windows_srf_um"], rtol=1e-9)
    # and that is above the bound of d alone on the components the z burst informed (x, y)
    assert np.all(np.array(full["crb_all_windows_srf_um"])[:2] > np.array(alone["crb_all_windows_srf_um"])[:2])
    # the shares of the Fisher information (of d) are those of the windows' data, whatever the model
    assert [w["share_srf"] for w in full["per_window"]] == [w["share_srf"] for w in alone["per_window"]]


def test_a_nuisance_no_window_sees_leaves_the_bound_of_d_alone():
    prep, wd, prod, wins, f_psd, S_psd = _event()
    alone = _report(prep, wd, prod, wins, f_psd, S_psd)
    g = np.zeros(prep.time.size)
    g[(prep.time > 2000.0) & (prep.time < 2100.0)] = 1.0    # beyond every window
    far = _report(prep, wd, prod, wins, f_psd, S_psd, nuisance=[g])
    assert far["crb_model"] == "d"
    assert far["crb_all_windows_srf_um"] == pytest.approx(alone["crb_all_windows_srf_um"], rel=1e-12)


def test_a_partly_collinear_nuisance_raises_the_bound_by_its_schur_complement():
    from cmoffset.estimator import noise
    from cmoffset.estimator.kinematics import design_matrix

    prep, wd, prod, wins, f_psd, S_psd = _event()
    t = prep.time
    # a smooth step in the middle of the x burst: partly like its signal, partly not
    g = 0.5 * (1.0 + np.tanh((t - 390.0) / 5.0))
    full = _report(prep, wd, prod, wins, f_psd, S_psd, nuisance=[g])
    # the bound of d with the amplitudes unknown: (F_dd - F_dn F_nn⁻¹ F_nd)⁻¹ over all windows,
    # written out from the per-window information of the extended model
    F = np.zeros((6, 6))
    for w in wins:
        sl = slice(int(np.searchsorted(t, w["start"])), int(np.searchsorted(t, w["stop"])))
        A = design_matrix(None, wd[sl], prod[sl])
        X = np.zeros((A.shape[0], 3, 3))
        for a in range(3):
            X[:, a, a] = g[sl]
        F += noise.whittle_fisher(np.concatenate([A, X], axis=2), np.ones(A.shape[0], bool), f_psd, S_psd, FS,
                                  lambda f: np.ones(f.size, bool))
    schur = F[:3, :3] - F[:3, 3:] @ np.linalg.solve(F[3:, 3:], F[3:, :3])
    np.testing.assert_allclose(full["crb_all_windows_srf_um"], np.sqrt(np.diag(np.linalg.inv(schur))) * 1e6,
                               rtol=1e-9)
    alone = _report(prep, wd, prod, wins, f_psd, S_psd)
    assert np.all(np.array(full["crb_all_windows_srf_um"]) >= np.array(alone["crb_all_windows_srf_um"]) * (1 - 1e-12))
