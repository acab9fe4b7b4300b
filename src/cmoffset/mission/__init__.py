"""All events of a mission together: the tables of the paper (:mod:`.aggregate`), the mission
calibration of the angular scale K and the torquer coupling (:mod:`.calibration`), and the CoM time
series with its trim jumps (:mod:`.timeseries`).

Layer: above the per-event estimator (:mod:`cmoffset.event`); it reads per-event results but knows
nothing of the workflow that wrote them."""
