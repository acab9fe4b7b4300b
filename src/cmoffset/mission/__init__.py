"""All events of a mission together: the tables of the paper (:mod:`.aggregate`), the mission
calibration of the angular scale K and the torquer coupling (:mod:`.calibration`, with its parts
:mod:`.window_amplitudes`, :mod:`.angular_scale`, :mod:`.event_design`, :mod:`.dipole`,
:mod:`.coupling`, :mod:`.calibrated_offset`), and the CoM time
series with its trim jumps (:mod:`.timeseries`).

Layer: on :mod:`cmoffset.estimator` (its filters, kinematics, noise model and square-wave model),
:mod:`cmoffset.io` (the JPL table, the SOE, MAG1B) and the base modules. It never imports
:mod:`cmoffset.event` or :mod:`cmoffset.attitude`: it reads the per-event results as the tables and
files they were written to, and knows nothing of the workflow that wrote them.

The functions users call are exported here (``__all__``, e.g. ``cmoffset.mission.table1(...)``), each imported from its
module on first use (:func:`cmoffset.lazy.lazy_exports`): ``import cmoffset.mission`` loads none
of them. Monkeypatch a name in the module that holds it."""

from cmoffset.lazy import lazy_exports

#: The functions users call, by module; each is imported on first access.
_EXPORTS = {name: f".{module}" for module, names in {
    "aggregate": ("load_estimate", "cm_offsets_table", "comparison_table", "events_table", "windows_missing_table",
                  "all_windows", "run_trims", "read_trims", "trims_table", "table1", "table2"),
    "calibration": ("mission_config", "calibrate_mission", "calibration_table", "acc_cal_rows"),
    "timeseries": ("com_time_series", "cm_timeseries_table", "cm_offset_at"),
    "trim_advice": ("trim_advice_table",),
    "vcm": ("vcm_records", "vcm_text", "write_vcm_records"),
}.items() for name in names}

__all__ = list(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
