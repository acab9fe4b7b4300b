"""cmoffset: GRACE-FO centre-of-mass offset calibration from accelerometer data alone.

After Liu, Gu, Huang, Wang & Liu (2024), "Calibrating the in-orbit center-of-mass offset
of gravity satellite by accelerometer data". The library is the science; the Snakemake
rules and the papermill notebooks only call it.

:func:`estimate_event` (:mod:`cmoffset.event.files`) is the one call for users outside Snakemake: the
CoM offset of one event from its ACC1A (and SCA1B) files. It is imported on first use, so that
``import cmoffset`` stays cheap (numpy, scipy and xarray load only when it is called).
"""

from cmoffset.lazy import lazy_exports
from cmoffset.version import __version__  # noqa: F401

#: J2000 epoch of GRACE-FO Level-1 time tags (GPS seconds past 2000-01-01 12:00:00).
GPS_EPOCH = "2000-01-01T12:00:00"

#: Names this package exports from its submodules, loaded on first access (PEP 562).
_LAZY = {"estimate_event": "cmoffset.event.files", "library_config": "cmoffset.event.files"}

__all__ = ["GPS_EPOCH", "__version__", *_LAZY]
__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
