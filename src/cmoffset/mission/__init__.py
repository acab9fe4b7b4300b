"""All events of a mission together: the tables of the paper (:mod:`.aggregate`), the mission
calibration of the angular scale K and the torquer coupling (:mod:`.calibration`, with its parts
:mod:`.window_amplitudes`, :mod:`.angular_scale`, :mod:`.event_design`, :mod:`.dipole`,
:mod:`.coupling`, :mod:`.calibrated_offset`), and the CoM time
series with its trim jumps (:mod:`.timeseries`).

Layer: above the per-event estimator (:mod:`cmoffset.event`); it reads per-event results but knows
nothing of the workflow that wrote them."""
