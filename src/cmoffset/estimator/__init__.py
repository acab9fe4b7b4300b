"""The accelerometer-only estimator of one event (Liu et al. 2024, §2): the Butterworth cascade and
the gaps (:mod:`.filters`), the thruster pulses (:mod:`.pulses`), the manoeuvre windows (:mod:`.windows`), the kinematics
of eq. 5 (:mod:`.kinematics`), the noise model and HAC sums (:mod:`.noise`), weighted least squares
(:mod:`.lsq`), the prepared event (:mod:`.prepare`), the solution of eq. 7 with its checks
(:mod:`.solution`), and the windows' cross-check against the SCE, MAG1B and ACC mode
(:mod:`.crosscheck`).

Layer: imports only the base modules (config, errors, frames, jsonable, atomic), not even
:mod:`cmoffset.io`: the readers' Datasets reach it as arguments. Two branches stand on it: the
SCA1B side (:mod:`cmoffset.attitude`, then :mod:`cmoffset.event`) and the mission
(:mod:`cmoffset.mission`, then the workflow). Inside, modules import downwards in the order
signal_model → filters → pulses → kinematics → noise → lsq → prepare → solution
(tests/package/test_layers.py).

The functions users call are exported here (``__all__``, e.g. ``cmoffset.estimator.prepare_event(...)``), each imported from its
module on first use (:func:`cmoffset.lazy.lazy_exports`): ``import cmoffset.estimator`` loads none
of them. Monkeypatch a name in the module that holds it."""

from cmoffset.lazy import lazy_exports

#: The functions users call, by module; each is imported on first access (``import cmoffset.estimator``
#: loads none of them, nor numpy).
_EXPORTS = {name: f".{module}" for module, names in {
    "filters": ("butterworth_cascade", "cascade_response", "group_delay_s", "detrend", "apply_cascade",
                "contiguous_segments", "bridge_short_gaps", "filter_segments", "edge_mask", "filter_config"),
    "pulses": ("detect_pulses", "detect_pulses_against_mtq", "mtq_square_wave_model", "pulse_intervals",
               "activation_mask", "cross_check_activations", "bridge_flagged"),
    "signal_model": ("square_wave_edges", "square_wave"),
    "kinematics": ("angular_rate", "omega_products", "design_matrix"),
    "noise": ("welch_psd", "psd_from_runs"),
    "lsq": ("weighted_least_squares", "covariance", "unit_weight_sigma", "identifiability"),
    "prepare": ("estimate_config", "pulse_step", "thruster_flags", "prepare_event", "select_windows",
                "detect_transitions", "noise_psd_outside_windows"),
    "solution": ("solve",),
    "windows": ("detect_windows", "compare_with_mag1b"),
    "window_table": ("read_windows_csv", "write_windows_csv"),
    "crosscheck": ("window_crosscheck", "windows_missing"),
}.items() for name in names}

__all__ = list(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
