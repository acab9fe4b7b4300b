"""The star-camera (SCA1B) side: quaternions and body rates, the SCA1B angular acceleration, and the
SCA1B-based offset solution the paper compares against (:mod:`.sca1b`).

Layer: above :mod:`cmoffset.estimator`, whose filters, noise model and solver it reuses, so that
both solutions see the same band and weights."""
