"""One calibration event, both solutions: from its prepared datasets (:mod:`.datasets`: the
ACC-only solution of eq. 5-10 and the SCA1B solution, ``estimate.json``) and from its Level-1 files
(:mod:`.files`: the library's one call, :func:`cmoffset.estimate_event`).

Layer: :mod:`.datasets` stands on the base modules, :mod:`cmoffset.estimator` and
:mod:`cmoffset.attitude`; :mod:`.files` is the package's top (it also reads the files and records
the workflow's provenance), reached as ``cmoffset.estimate_event``, not exported here. The
functions of :mod:`.datasets` are exported here (``__all__``), each imported on first use
(:func:`cmoffset.lazy.lazy_exports`)."""

from cmoffset.lazy import lazy_exports

#: The functions users call on an event's datasets; each is imported on first access.
_EXPORTS = {name: ".datasets" for name in ("solve_event", "estimate_event_from_datasets", "write_estimate_json")}

__all__ = list(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
