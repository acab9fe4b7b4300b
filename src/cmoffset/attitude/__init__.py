"""The star-camera (SCA1B) side: the SCA1B-based offset solution the paper compares against.

From the bottom: :mod:`.quaternions` (quaternion algebra, body rates, the integrated attitude,
time lags), :mod:`.rates` (SCA1B ω and ω̇ in AF, filtered like the ACC; the ``sca1b`` config),
:mod:`.conventions` (frames and signs checked against the ACC), :mod:`.eiv` (the
errors-in-variables amplitude solution and the joint Cramér–Rao bound), :mod:`.parametric`
(the square-wave attitude model and its solution), :mod:`.solution` (the entry point,
:func:`cmoffset.attitude.solution.sca1b_solution`, and the paper's differenced solution).

Layer: on :mod:`cmoffset.estimator` and the base modules alone: it reuses the estimator's filters,
noise model, solver and square-wave model (:mod:`cmoffset.estimator.signal_model`), so that both
solutions see the same band, weights and torque shape. Only :mod:`cmoffset.event` imports it."""
