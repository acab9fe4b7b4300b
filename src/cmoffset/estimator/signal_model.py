"""The square wave of the magnetorquer (MTQ) manoeuvre: the one model of the torque's shape.

A sub-manoeuvre drives one torquer with a square wave of period T (``windows.period_s`` = 12 s,
the 83 mHz line). It switches on at ``start``, is +1 during the first half-period, alternates
every T/2, and switches off at its last edge. Its switching instants (edges) are

    e_k = start + k T/2,   k = 0 .. n,   n = max(1, round((stop - start) / (T/2)))      (sw-1)

so the last edge is the half-period grid point nearest ``stop``, and the unit wave is

    s(t) = (-1)^k  on [e_k, e_{k+1}),   0 before e_0 and from e_n on                      (sw-2)

(each half-period closed at its start, open at its end). Every part of the package that needs
the torque's shape takes it from here: the ACC window search (:mod:`cmoffset.estimator.windows`,
the unbounded wave :func:`square_wave_phase`), the edge-template model of the pulse detector
(:func:`cmoffset.estimator.pulses.mtq_square_wave_model`: :func:`square_wave_edges`,
:func:`square_wave_levels`), the SCA1B attitude model (:mod:`cmoffset.attitude.parametric`:
:func:`square_wave_torque_basis`, :func:`square_wave_attitude_basis`), the mission's filtered
square-wave basis (:mod:`cmoffset.mission.window_amplitudes`) and its MAG1B dipole
(:mod:`cmoffset.mission.dipole`: :func:`square_wave` ending at ``stop`` itself).

Where the callers' copies differed, the difference is a parameter: the window search's wave is
unbounded (:func:`square_wave_phase`; the same values as :func:`square_wave` inside the window),
and the dipole's wave ends at ``stop`` rather than at the last edge (``end="stop"``; the same
wave whenever ``stop`` lies on the half-period grid, as the refined windows' stops do).

Layer: the bottom of the estimator; imports nothing from the package.
"""

from __future__ import annotations

import numpy as np


def square_wave_edges(start: float, stop: float, period_s: float) -> np.ndarray:
    """Switching instants of the MTQ square wave of a sub-manoeuvre (eq. sw-1).

    e_k = start + k T/2, k = 0 .. n with n = round((stop - start) / (T/2)), at least 1, so the
    last edge is the half-period grid point closest to ``stop``.

    Parameters
    ----------
    start, stop : float
        The sub-manoeuvre's first and last switch (GPS s).
    period_s : float
        Period T of the square wave (s; 12 s for the 83 mHz line).

    Returns
    -------
    ndarray, shape (n + 1,)
        The switching instants (GPS s), from ``start`` in steps of T/2.
    """
    half = 0.5 * float(period_s)
    n = max(1, int(round((float(stop) - float(start)) / half)))
    return float(start) + half * np.arange(n + 1)


def square_wave_levels(n_edges: int) -> np.ndarray:
    """The levels of the unit square wave between its edges: before edge k (k = 0 .. n_edges - 1)
    and after the last, 0, +1, -1, ..., ±1, 0 (eq. sw-2 sampled once per half-period).

    Parameters
    ----------
    n_edges : int
        Number of edges (:func:`square_wave_edges` returns n + 1 of them).

    Returns
    -------
    ndarray, shape (n_edges + 1,)
        Level before each edge and after the last.
    """
    lv = np.zeros(n_edges + 1)
    lv[1:n_edges] = np.where(np.arange(n_edges - 1) % 2 == 0, 1.0, -1.0)
    return lv


def square_wave_phase(t, t0: float, period_s: float) -> np.ndarray:
    """The unbounded ±1 square wave with a rising edge at t0: +1 on [t0, t0 + T/2), -1 on
    [t0 + T/2, t0 + T), repeated with period T on both sides of t0.

    The matched filter of the window search (its phase t0 is what is searched for).

    Parameters
    ----------
    t : array_like
        Times (s).
    t0 : float
        A rising edge (s).
    period_s : float
        Period T (s).

    Returns
    -------
    ndarray
        +1 or -1 at each time, same shape as ``t``.
    """
    ph = np.mod(np.asarray(t) - t0, period_s)
    return np.where(ph < period_s / 2, 1.0, -1.0)


def square_wave(t, start: float, stop: float, period_s: float, end: str = "last_edge") -> np.ndarray:
    """The unit square wave s(t) of a sub-manoeuvre (eq. sw-2) at times ``t``.

    +1 in the first half-period after ``start``, alternating every T/2; 0 before ``start`` and
    from the end on. The end is the last edge of :func:`square_wave_edges` (``end="last_edge"``,
    the torque model of the attitude fits and the filtered basis) or ``stop`` itself
    (``end="stop"``, the MAG1B dipole's lock-in: exactly the window the ACC search reported).
    The two agree whenever ``stop`` lies on the half-period grid of ``start``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Epochs (GPS s).
    start, stop : float
        The window (GPS s).
    period_s : float
        Square-wave period T (s).
    end : {"last_edge", "stop"}, optional
        Where the wave switches off (default "last_edge").

    Returns
    -------
    ndarray, shape (n,)
        s(t) in {-1, 0, +1}.

    Raises
    ------
    ValueError
        If ``end`` is neither "last_edge" nor "stop".
    """
    t = np.asarray(t, float)
    e = square_wave_edges(start, stop, period_s)
    if end == "last_edge":
        t_end = e[-1]
    elif end == "stop":
        t_end = float(stop)
    else:
        raise ValueError(f"square_wave: end must be 'last_edge' or 'stop', got {end!r}")
    # half-period index k of t (e_k <= t < e_{k+1}); past the last edge the grid goes on
    k = np.searchsorted(e, t, side="right") - 1
    k = np.where(t >= e[-1], e.size - 1 + np.floor((t - e[-1]) / (0.5 * float(period_s))), k)
    inside = (t >= e[0]) & (t < t_end)
    return np.where(inside, np.where(k % 2 == 0, 1.0, -1.0), 0.0)


def square_wave_torque_basis(t, start: float, stop: float, period_s: float) -> np.ndarray:
    """The two ω̇ shapes of a sub-manoeuvre at epochs ``t``.

    The unit square wave s(t) (:func:`square_wave`: +1 in the first half-cycle, zero outside
    the edges [start, last edge) of :func:`square_wave_edges`) and s(t) (t - tc) / (T_w/2), its
    linear amplitude drift (the field turns slowly along the orbit), tc the window centre and
    T_w the window length between the first and last edge.

    Parameters
    ----------
    t : array_like, shape (n,)
        Epochs (GPS s).
    start, stop : float
        The window (GPS s).
    period_s : float
        Square-wave period (s).

    Returns
    -------
    ndarray, shape (n, 2)
        s(t) and its drift shape (dimensionless; times an amplitude in rad/s² gives ω̇).
    """
    t = np.asarray(t, float)
    e = square_wave_edges(start, stop, period_s)
    s = square_wave(t, start, stop, period_s)
    tc = 0.5 * (e[0] + e[-1])
    half_w = 0.5 * (e[-1] - e[0])
    return np.column_stack([s, s * (t - tc) / half_w])


def _ramp2(x):
    """∫∫ of the unit step at 0: max(x, 0)² / 2."""
    return 0.5 * np.maximum(x, 0.0) ** 2


def _ramp3(x, e_minus_tc):
    """∫∫ of (u - tc) H(u - e) at x = t - e: H(x) ((e - tc) x²/2 + x³/6)."""
    xp = np.maximum(x, 0.0)
    return e_minus_tc * xp**2 / 2.0 + xp**3 / 6.0


def square_wave_attitude_basis(t, start: float, stop: float, period_s: float) -> np.ndarray:
    """Exact double time integrals (from ``start``) of :func:`square_wave_torque_basis`.

    The attitude angle that each ω̇ shape produces, zero before ``start`` and continued past
    the last edge with the rate the square wave leaves.

    Parameters
    ----------
    t : array_like, shape (n,)
        Epochs (GPS s).
    start, stop : float
        The window (GPS s).
    period_s : float
        Square-wave period (s).

    Returns
    -------
    ndarray, shape (n, 2)
        B0, B1 (rad per rad/s², i.e. s²).
    """
    t = np.asarray(t, float)
    e = square_wave_edges(start, stop, period_s)
    tc = 0.5 * (e[0] + e[-1])
    half_w = 0.5 * (e[-1] - e[0])
    b0 = np.zeros(t.size)
    b1 = np.zeros(t.size)
    for k in range(e.size - 1):
        sgn = 1.0 if k % 2 == 0 else -1.0
        b0 += sgn * (_ramp2(t - e[k]) - _ramp2(t - e[k + 1]))
        b1 += sgn * (_ramp3(t - e[k], e[k] - tc) - _ramp3(t - e[k + 1], e[k + 1] - tc))
    return np.column_stack([b0, b1 / half_w])
