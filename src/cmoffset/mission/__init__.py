"""All events of a mission together: the tables of the paper (:mod:`.aggregate`), the mission
calibration of the angular scale K and the torquer coupling (:mod:`.calibration`, with its parts
:mod:`.window_amplitudes`, :mod:`.angular_scale`, :mod:`.event_design`, :mod:`.dipole`,
:mod:`.coupling`, :mod:`.calibrated_offset`), and the CoM time
series with its trim jumps (:mod:`.timeseries`).

Layer: on :mod:`cmoffset.estimator` (its filters, kinematics, noise model and square-wave model),
:mod:`cmoffset.io` (the JPL table, the SOE, MAG1B) and the base modules. It never imports
:mod:`cmoffset.event` or :mod:`cmoffset.attitude`: it reads the per-event results as the tables and
files they were written to, and knows nothing of the workflow that wrote them."""
