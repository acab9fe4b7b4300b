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
(tests/package/test_layers.py)."""
