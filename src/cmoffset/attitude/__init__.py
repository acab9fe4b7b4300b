"""The star-camera (SCA1B) side: the SCA1B-based offset solution the paper compares against.

From the bottom: :mod:`.quaternions` (quaternion algebra, body rates, the integrated attitude,
time lags), :mod:`.rates` (SCA1B ω and ω̇ in AF, filtered like the ACC; the ``sca1b`` config),
:mod:`.conventions` (frames and signs checked against the ACC), :mod:`.eiv` (the
errors-in-variables amplitude solution and the joint Cramér–Rao bound), :mod:`.parametric`
(the square-wave attitude model and its solution), :mod:`.solution` (the entry point,
:func:`cmoffset.attitude.solution.sca1b_solution`, and the paper's differenced solution).

Layer: on :mod:`cmoffset.estimator` and the base modules alone: it reuses the estimator's filters,
noise model, solver and square-wave model (:mod:`cmoffset.estimator.signal_model`), so that both
solutions see the same band, weights and torque shape. Only :mod:`cmoffset.event` imports it.

The functions users call are exported here (``__all__``, e.g. ``cmoffset.attitude.sca1b_solution(...)``), each imported from its
module on first use (:func:`cmoffset.lazy.lazy_exports`): ``import cmoffset.attitude`` loads none
of them. Monkeypatch a name in the module that holds it."""

from cmoffset.lazy import lazy_exports

#: The functions users call, by module; each is imported on first access.
_EXPORTS = {name: f".{module}" for module, names in {
    "quaternions": ("quat_multiply", "quat_conjugate", "quat_to_matrix", "body_rate", "sca_quaternions"),
    "rates": ("sca_config", "sca1b_rates_af", "filtered_sca1b_rates", "sca1b_angular_acceleration_af"),
    "conventions": ("convention_check",),
    "eiv": ("joint_crb",),
    "parametric": ("parametric_solution",),
    "solution": ("sca1b_solution", "differenced_solution"),
}.items() for name in names}

__all__ = list(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
