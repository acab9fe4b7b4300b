"""The CoM offset as a function of time (cmoffset.mission.timeseries): Kalman filter + RTS smoother
on pure arrays shaped like the mission (25 events ~6 weeks apart, σ ~ 1.5 µm), trims, and
the cm_timeseries.csv reader."""

import numpy as np
import pandas as pd
import pytest

from cmoffset.mission import timeseries as ts
from cmoffset.timeutil import iso_to_gps

DAY = 86400.0
T_FIRST = iso_to_gps("2018-06-06T06:00:00")
SIGMA_UM = 1.5


def _epochs(rng, n=25):
    return T_FIRST + np.concatenate([[0.0], np.cumsum(rng.uniform(35.0, 50.0, n - 1))]) * DAY


def test_smoother_matches_the_closed_form_for_two_events():
    # random walk between two measurements z0, z1 (variances r0, r1) Δ days apart: the
    # smoothed value at fraction f is the Brownian-bridge mix; at the nodes the smoothed
    # variance is r0 (q Δ + r1) / (r0 + q Δ + r1)
    q, dt, r0, r1 = 0.2, 40.0, 2.0, 3.0
    t = np.array([0.0, 10.0, dt])
    x, v, _ = ts.kalman_rts(t, np.array([1.0, np.nan, 5.0]), np.array([r0, np.nan, r1]), q)
    w = r0 / (r0 + q * dt + r1)
    # the filter starts from a diffuse state of variance DIFFUSE_UM² = 1e8 µm², not an
    # infinite one: relative departures of r0 / 1e8 = 2e-8 from the closed form
    tol = 10 * r0 / ts.DIFFUSE_UM**2
    assert x[0] == pytest.approx(1.0 + w * 4.0, rel=tol)
    assert v[0] == pytest.approx(r0 * (q * dt + r1) / (r0 + q * dt + r1), rel=tol)
    # the midpoint variance exceeds both nodes' (σ grows away from the events)
    assert v[1] > v[0] and v[1] > v[2]


def test_process_noise_estimated_from_the_events():
    rng = np.random.default_rng(1)
    q_true = 0.05                      # µm²/day: ~1.4 µm per 6 weeks, like the simulated drift
    est = []
    for _ in range(60):
        t = (_epochs(rng) - T_FIRST) / DAY
        x = np.cumsum(rng.normal(0.0, np.sqrt(q_true * np.diff(np.r_[0.0, t]))))
        z = x + rng.normal(0.0, SIGMA_UM, t.size)
        est.append(ts.estimate_process_noise(t, z, np.full(t.size, SIGMA_UM**2)))
    # ML in log q: its median over 60 missions within a factor 1.5 of the truth (the
    # sd of log q from 24 increments whose signal/noise variance ratio is q Δt / 2σ² ~ 0.5
    # is ~0.6; the median of 60 draws scatters by ~1.25 x 0.6 / sqrt(60) ~ 0.1 in ln q)
    assert abs(np.log(np.median(est) / q_true)) < np.log(1.5)


def test_series_at_event_epochs_within_sigma_and_honest():
    # many missions, random-walk truth, known q: (x̂ - x)/σ at the events and in between is
    # N(0, 1); its mean square over all nodes of 40 missions within 3 sd of 1
    rng = np.random.default_rng(2)
    q = 0.05
    z2_ev, z2_mid = [], []
    for _ in range(40):
        te = _epochs(rng)
        out = np.array([0.5 * (a + b) for a, b in zip(te[:-1], te[1:])])
        nodes = np.unique(np.r_[te, out])
        tdays = (nodes - nodes[0]) / DAY
        x = np.cumsum(rng.normal(0.0, np.sqrt(q * np.diff(np.r_[0.0, tdays])))) + 100.0
        iev = np.searchsorted(nodes, te)
        d = np.column_stack([x[iev] + rng.normal(0.0, SIGMA_UM, te.size)] * 3)
        tn, xs, sg, _ = ts.com_time_series(te, d, np.full_like(d, SIGMA_UM), q_um2_per_day=q, output_t_gps=out)
        assert np.array_equal(tn, nodes)
        z = (xs[:, 0] - x) / sg[:, 0]
        z2_ev += list(z[iev] ** 2)
        z2_mid += list(np.delete(z, iev) ** 2)
    for z2 in (np.array(z2_ev), np.array(z2_mid)):
        # the nodes of one mission are correlated: count the missions (40) as the
        # independent samples of a mean of χ²₁ values (sd sqrt(2/40)) for the bound
        assert abs(z2.mean() - 1.0) < 3.0 * np.sqrt(2.0 / 40)


def test_sigma_grows_between_events():
    rng = np.random.default_rng(3)
    te = _epochs(rng)
    d = np.column_stack([100.0 + 0.02 * (te - te[0]) / DAY] * 3)
    tn, xs, sg, q = ts.com_time_series(te, d + rng.normal(0, SIGMA_UM, d.shape), np.full_like(d, SIGMA_UM),
                                       q_um2_per_day=0.05)
    iev = np.searchsorted(tn, te)
    for k in range(len(te) - 1):
        seg = sg[iev[k]:iev[k + 1] + 1, 0]
        # σ rises from the event, peaks inside the gap and falls to the next event
        assert seg.max() > max(seg[0], seg[-1])
        assert seg[0] < SIGMA_UM and seg[-1] < SIGMA_UM


def test_band_covers_a_smooth_drift_and_jumps_at_the_trims():
    rng = np.random.default_rng(4)
    te = _epochs(rng)
    days = pd.date_range("2018-06-06", periods=2000, freq="D")
    # smooth truth: the simulated mission's drift (8 µm/yr) plus a slow seasonal term, and
    # two trims (paper Table 2 style: -20 µm on x, +15 µm on z) between events
    trims = pd.DataFrame({"date": ["2019-03-01", "2020-07-01"], "axis": ["x", "z"], "amount_um": [-20.0, 15.0]})
    trims["gps"] = [iso_to_gps(f"{d}T00:00:18") for d in trims["date"]]

    def truth(t):
        yr = (t - T_FIRST) / (365.25 * DAY)
        d = np.column_stack([97 + 8 * yr, -99 - 2 * yr + 1.5 * np.sin(2 * np.pi * yr), 45 + 9 * yr])
        for _, tr in trims.iterrows():
            d[t > tr["gps"], "xyz".index(tr["axis"])] += tr["amount_um"]
        return d

    z = truth(te) + rng.normal(0.0, SIGMA_UM, (te.size, 3))
    out = np.array([iso_to_gps(d.strftime("%Y-%m-%dT00:00:00")) for d in days if d <= pd.Timestamp("2021-04-01")])
    tn, xs, sg, q = ts.com_time_series(te, z, np.full_like(z, SIGMA_UM), trims, trim_sigma_um=100.0,
                                       output_t_gps=out)
    inside = (tn >= te[0]) & (tn <= te[-1])
    zz = np.abs(xs - truth(tn))[inside] / sg[inside]
    # a smooth drift is not a random walk, so no Gaussian quantile applies exactly; the
    # smoother's band (q estimated from the events) must still cover it: every day within 3σ
    assert np.all(zz < 3.0), zz.max()
    # the jumps: across each trim the series moves by the commanded amount within its σ
    for _, tr in trims.iterrows():
        a = "xyz".index(tr["axis"])
        k = int(np.searchsorted(tn, tr["gps"]))
        jump = xs[k, a] - xs[k - 1, a]
        drift = xs[k + 1, a] - xs[k, a]           # a day of drift, for scale
        assert abs(jump - tr["amount_um"]) < 3.0 * np.hypot(sg[k, a], sg[k - 1, a]) + abs(drift)


def test_integrated_random_walk_follows_a_linear_drift():
    rng = np.random.default_rng(5)
    te = _epochs(rng)
    d_true = np.column_stack([100.0 + 0.03 * (te - te[0]) / DAY] * 3)
    d = d_true + rng.normal(0.0, SIGMA_UM, d_true.shape)
    tn, xs, sg, q = ts.com_time_series(te, d, np.full_like(d, SIGMA_UM), model="integrated_random_walk")
    truth = 100.0 + 0.03 * (tn - te[0]) / DAY
    assert np.all(np.abs(xs[:, 0] - truth) < 3.0 * sg[:, 0])


def test_cm_offset_at_reads_the_series(tmp_path):
    rng = np.random.default_rng(6)
    te = _epochs(rng, 5)
    d = np.column_stack([np.linspace(90, 100, 5)] * 3) + rng.normal(0, SIGMA_UM, (5, 3))
    tn, xs, sg, _ = ts.com_time_series(te, d, np.full_like(d, SIGMA_UM))
    tab = ts.time_series_table("C", tn, xs, sg)
    # one row a day (00:00) from the first event's day to the last's, plus each event epoch
    midnight = tab["epoch"].str.endswith("T00:00:00")
    first, last = pd.Timestamp(tab["epoch"].iloc[0][:10]), pd.Timestamp(tab["epoch"].iloc[-1][:10])
    assert midnight.sum() == (last - first).days + 1
    assert (~midnight).sum() == te.size
    assert list(tab.columns) == ts.TS_COLUMNS
    p = tmp_path / "cm_timeseries.csv"
    tab.to_csv(p, index=False)
    got = ts.cm_offset_at(te, "C", path=p)
    # at the event epochs the rows themselves (ISO to the second: < 1 s of drift, ~1e-6 µm)
    iev = np.searchsorted(tn, te)
    assert np.allclose(got[["x_um", "y_um", "z_um"]].values, xs[iev], atol=1e-6)
    mid = 0.5 * (tn[3] + tn[4])
    assert ts.cm_offset_at([mid], "C", path=p)["x_um"].iloc[0] == pytest.approx(0.5 * (xs[3, 0] + xs[4, 0]))
    with pytest.raises(ValueError):
        ts.cm_offset_at([te[0] - 10 * DAY], "C", path=p)
    with pytest.raises(ValueError):
        ts.cm_offset_at([te[0]], "D", path=p)


def test_no_event_and_no_epoch_is_a_clear_error():
    from cmoffset.mission.timeseries import com_time_series

    with pytest.raises(ValueError, match="no event and no output epoch"):
        com_time_series(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)), None)
