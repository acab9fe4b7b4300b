"""The torquer dipole m(t) from the MAG1B torquer currents: the coupling's regressor.

Per sub-manoeuvre the currents locked in against the window's square wave
(:func:`window_dipoles_srf`), the dipole square wave through the event's cascade like the
accelerations (:func:`filtered_dipole`, filtered.nc variable :data:`DIPOLE_VARIABLE`), from the
event's recorded MAG1B files (:func:`with_mag1b_dipole`).
"""

from __future__ import annotations

import logging

import numpy as np

from cmoffset.estimator import filters as flt
from cmoffset.config import with_defaults
from cmoffset.estimator.signal_model import square_wave

log = logging.getLogger(__name__)


#: filtered.nc variable of the torquer dipole m(t) (A m², SRF; MAG1B torquer currents × gain)
#: passed through the event's cascade like the accelerations: the coupling's regressor
DIPOLE_VARIABLE = "mtq_dipole_filtered"


#: MAG1B torquer coils -> the SRF axis of their dipole (torquer 1 X, 2 Y, 3 Z; A and B coils
#: of one torquer along the same axis). Assumed: not confirmed against flight documentation.
TORQUER_AXIS_SRF = {"1A": 0, "1B": 0, "2A": 1, "2B": 1, "3A": 2, "3B": 2}


#: A m² of dipole per mA of torquer current (assumed, as the simulator's MAG1B writer)
MTQ_GAIN_AM2_PER_MA = 0.25


def window_dipoles_srf(mag_ds, windows, period_s: float, gain_Am2_per_mA: float = MTQ_GAIN_AM2_PER_MA) -> np.ndarray:
    """The dipole amplitude vector of each sub-manoeuvre from the MAG1B torquer currents.

    The currents (1 Hz) locked in against the window's square wave, whose edges come from the ACC
    (windows.csv, ±0.1 s):

        m_w = gain Σ_k I(t_k) s_w(t_k) / Σ_k s_w(t_k)²,   per SRF axis (coils summed)    (cal-4)

    A MAG1B sample within δ of a switch has the other sign when the ACC edge is off by δ: the
    amplitude is then low by 2δ/(T/2), 3 % at δ = 0.1 s. The coils map to SRF axes by
    :data:`TORQUER_AXIS_SRF` (assumed); a window without MAG1B samples gets zero.

    Parameters
    ----------
    mag_ds : xarray.Dataset
        MAG1B (:func:`cmoffset.io.read_mag1b`): ``time``, ``mtq_current`` (time, torquer; mA),
        ``torquer`` names 1A .. 3B.
    windows : sequence of (float, float)
        (start, stop) of each window (GPS s).
    period_s : float
        Square-wave period (s).
    gain_Am2_per_mA : float, optional
        Dipole per torquer current (A m² per mA; assumed).

    Returns
    -------
    ndarray, shape (n_windows, 3)
        m_w (A m², SRF).
    """
    t = np.asarray(mag_ds["time"].values, float)
    cur = np.asarray(mag_ds["mtq_current"].values, float)
    names = [str(n) for n in mag_ds["torquer"].values]
    cur_srf = np.zeros((t.size, 3))
    for j, n in enumerate(names):
        cur_srf[:, TORQUER_AXIS_SRF[n]] += cur[:, j]
    out = np.zeros((len(windows), 3))
    for i, (start, stop) in enumerate(windows):
        s = square_wave(t, start, stop, period_s, end="stop")
        if np.sum(s * s) > 0:
            out[i] = gain_Am2_per_mA * (s @ cur_srf) / np.sum(s * s)
    return out


def filtered_dipole(filtered, mag_ds, cfg: dict, gain_Am2_per_mA: float = MTQ_GAIN_AM2_PER_MA):
    """The coupling's regressor for filtered.nc (:data:`DIPOLE_VARIABLE`).

    m(t) = Σ_w m_w s_w(t) (cal-4; edges from the ACC windows, axis, sign and amplitude from the
    MAG1B torquer currents, :func:`window_dipoles_srf`), detrended and band-passed segment by
    segment by the event's own cascade (attrs ``sos``, ``zero_phase``), exactly as the
    accelerations were.

    Parameters
    ----------
    filtered : xarray.Dataset
        The event's filtered.nc (``time``, ``segment``, attrs ``windows_start``, ``windows_stop``,
        ``sos``, ``zero_phase``).
    mag_ds : xarray.Dataset
        MAG1B over the event (:func:`cmoffset.io.read_mag1b_files`).
    cfg : dict
        The configuration (``windows.period_s``, ``filters.detrend``).
    gain_Am2_per_mA : float, optional
        Dipole per torquer current (A m² per mA; assumed).

    Returns
    -------
    xarray.Dataset
        ``filtered`` with :data:`DIPOLE_VARIABLE` (time, axis_srf; A m², SRF) added.
    """
    t = np.asarray(filtered["time"].values, float)
    starts = np.atleast_1d(np.asarray(filtered.attrs["windows_start"], float))
    stops = np.atleast_1d(np.asarray(filtered.attrs["windows_stop"], float))
    period = float(with_defaults(cfg, "windows")["period_s"])
    amps = window_dipoles_srf(mag_ds, list(zip(starts, stops)), period, gain_Am2_per_mA)
    m = np.zeros((t.size, 3))
    for (a, b), mw in zip(zip(starts, stops), amps):
        m += square_wave(t, a, b, period, end="stop")[:, None] * mw[None, :]
    seg = np.asarray(filtered["segment"].values, int)
    segments = [slice(int(np.flatnonzero(seg == k)[0]), int(np.flatnonzero(seg == k)[-1]) + 1)
                for k in np.unique(seg[seg >= 0])]
    sos = np.asarray(filtered.attrs["sos"], float).reshape(-1, 6)
    detrend = str(with_defaults(cfg, "filters")["detrend"])
    m_f = flt.filter_segments(m, segments, sos, detrend, bool(int(filtered.attrs.get("zero_phase", 1))))
    return filtered.assign({DIPOLE_VARIABLE: (("time", "axis_srf"), m_f,
                                              {"units": "A m2", "long_name": "band-passed torquer dipole (SRF), "
                                               "MAG1B currents on the ACC square wave", "frame": "SRF"})})


def with_mag1b_dipole(filtered, inputs_json, cfg: dict):
    """filtered.nc with the coupling's regressor from the event's MAG1B files.

    The MAG1B files are those listed in the event's inputs.json by the fetch step (their bytes
    verified, like the ACC1A the preparation read); :func:`filtered_dipole` over the span of
    filtered.nc. Unchanged, with a log line, where the event has no MAG1B (it is optional input).

    Parameters
    ----------
    filtered : xarray.Dataset
        The event's filtered.nc.
    inputs_json : str or Path
        The event's inputs.json (a missing file counts as no MAG1B).
    cfg : dict
        The configuration (``windows``, ``filters``).

    Returns
    -------
    xarray.Dataset
        ``filtered`` with :data:`DIPOLE_VARIABLE`, or ``filtered`` itself.

    Raises
    ------
    cmoffset.errors.Level1ChangedError
        If a recorded MAG1B file is missing or its bytes differ from those recorded at fetch
        (:func:`cmoffset.steps.provenance.verified_inputs`).
    """
    import json
    from pathlib import Path

    from cmoffset.io import read_mag1b_files
    from cmoffset.identity import verified_inputs

    doc = json.loads(Path(inputs_json).read_text()) if Path(inputs_json).is_file() else {}
    # the bytes the fetch step recorded, or an error naming the file (as for ACC1A and SCA1B)
    paths = verified_inputs(doc, "MAG1B") if (doc.get("files") or {}).get("MAG1B") else []
    if not paths:
        log.info("%s: no MAG1B: the coupling has no regressor for this event", inputs_json)
        return filtered
    t = filtered["time"].values
    mag = read_mag1b_files(paths, float(t[0]), float(t[-1]))
    return filtered_dipole(filtered, mag, cfg)
