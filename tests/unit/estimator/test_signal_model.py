"""The one square-wave model of the MTQ manoeuvre (cmoffset.estimator.signal_model), against
values worked by hand, and the equivalences its callers rely on."""

import numpy as np
import pytest

from cmoffset.estimator.signal_model import (
    square_wave,
    square_wave_attitude_basis,
    square_wave_edges,
    square_wave_levels,
    square_wave_phase,
    square_wave_torque_basis,
)

T = 12.0


def test_edges_are_the_half_period_grid_ending_nearest_stop():
    # 180 s = 30 half-periods: 31 edges, the last on stop
    e = square_wave_edges(100.0, 280.0, T)
    assert e.size == 31 and e[0] == 100.0 and e[-1] == 280.0
    assert np.all(np.diff(e) == 6.0)
    # stop off the grid: the nearest grid point (176 s -> 29.33 half-periods -> 29)
    assert square_wave_edges(0.0, 176.0, T)[-1] == 174.0
    # 177 s -> 29.5 -> round half to even: 30 half-periods (180 s)
    assert square_wave_edges(0.0, 177.0, T)[-1] == 180.0
    # at least one half-period, even for stop <= start
    np.testing.assert_array_equal(square_wave_edges(5.0, 5.0, T), [5.0, 11.0])


def test_levels_between_edges():
    np.testing.assert_array_equal(square_wave_levels(4), [0.0, 1.0, -1.0, 1.0, 0.0])
    np.testing.assert_array_equal(square_wave_levels(2), [0.0, 1.0, 0.0])


def test_windowed_wave_first_half_positive_closed_at_start_open_at_end():
    t = np.array([-0.1, 0.0, 5.9, 6.0, 11.9, 12.0, 17.9, 18.0, 24.0])
    # start 0, stop 18: edges 0, 6, 12, 18
    s = square_wave(t, 0.0, 18.0, T)
    np.testing.assert_array_equal(s, [0, 1, 1, -1, -1, 1, 1, 0, 0])


def test_end_at_stop_differs_from_last_edge_only_off_the_grid():
    t = np.arange(0.0, 200.0, 0.1)
    # on the grid: the same wave
    np.testing.assert_array_equal(square_wave(t, 0.0, 180.0, T, end="stop"), square_wave(t, 0.0, 180.0, T))
    # stop = 177 s: the last edge is 180 s; "stop" ends at 177 s, the grid's parity continued
    a = square_wave(t, 0.0, 177.0, T)
    b = square_wave(t, 0.0, 177.0, T, end="stop")
    differ = a != b
    np.testing.assert_allclose(t[differ][[0, -1]], [177.0, 179.9])
    assert np.all(a[differ] == -1.0) and np.all(b[differ] == 0.0)   # [174, 180) is the 30th half-period: -1
    # stop = 183 s (30.5 -> 30 half-periods): "stop" runs past the last edge at 180 s into +1
    c = square_wave(t, 0.0, 183.0, T, end="stop")
    np.testing.assert_array_equal(c[(t >= 180.0) & (t < 183.0)], 1.0)
    assert np.all(square_wave(t, 0.0, 183.0, T)[t >= 180.0] == 0.0)
    with pytest.raises(ValueError, match="end must be"):
        square_wave(t, 0.0, 180.0, T, end="edge")


def test_the_floor_form_of_the_mission_dipole_agrees_to_the_sample():
    # the form the MAG1B dipole lock-in used: parity of floor((t - start) / (T/2)), 0 outside [start, stop)
    rng = np.random.default_rng(3)
    for _ in range(50):
        start = 6.3e8 + np.round(rng.uniform(0, 1e5), 2)
        stop = start + np.round(rng.uniform(100.0, 300.0), 1)
        t = start - 20.0 + np.arange(0, 400.0, 0.1)
        k = np.floor((t - start) / (0.5 * T))
        ref = np.where((t >= start) & (t < stop), np.where(k % 2 == 0, 1.0, -1.0), 0.0)
        np.testing.assert_array_equal(square_wave(t, start, stop, T, end="stop"), ref)


def test_unbounded_phase_wave_matches_the_windowed_one_inside_the_window():
    t = np.arange(-30.0, 210.0, 0.1)
    ph = square_wave_phase(t, 0.0, T)
    np.testing.assert_array_equal(ph[[300, 359, 360, 419]], [1.0, 1.0, -1.0, -1.0])   # t = 0, 5.9, 6.0, 11.9
    assert ph[299] == -1.0   # t = -0.1: the wave goes on before t0
    inside = (t >= 0.0) & (t < 180.0)
    np.testing.assert_array_equal(ph[inside], square_wave(t, 0.0, 180.0, T)[inside])


def test_torque_basis_square_wave_and_its_drift():
    t = np.array([0.0, 3.0, 6.0, 9.0, 12.0, 15.0, 18.0])
    # edges 0, 6, 12, 18: tc = 9, T_w/2 = 9
    B = square_wave_torque_basis(t, 0.0, 18.0, T)
    np.testing.assert_array_equal(B[:, 0], [1, 1, -1, -1, 1, 1, 0])
    np.testing.assert_allclose(B[:, 1], [-1.0, -2.0 / 3.0, 1.0 / 3.0, 0.0, 1.0 / 3.0, 2.0 / 3.0, 0.0])


def test_attitude_basis_is_the_double_integral_of_the_torque_basis():
    # one full period [0, 12): ∫∫ s = t²/2 on [0, 6], 18 + 6 (t-6) - (t-6)²/2 on [6, 12], then constant rate 0
    t = np.array([0.0, 3.0, 6.0, 9.0, 12.0, 20.0])
    B = square_wave_attitude_basis(t, 0.0, 12.0, T)
    np.testing.assert_allclose(B[:, 0], [0.0, 4.5, 18.0, 31.5, 36.0, 36.0])
    # numerically: twice the cumulative integral of the torque basis (drift column too)
    tf = np.arange(0.0, 40.0, 1e-3)
    W = square_wave_torque_basis(tf, 0.0, 30.0, T)
    theta = np.cumsum(np.cumsum(W, axis=0) * 1e-3, axis=0) * 1e-3
    np.testing.assert_allclose(square_wave_attitude_basis(tf, 0.0, 30.0, T), theta, atol=0.05)
