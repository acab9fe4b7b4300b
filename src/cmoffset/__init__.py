"""cmoffset: GRACE-FO centre-of-mass offset calibration from accelerometer data alone.

After Liu, Gu, Huang, Wang & Liu (2024), "Calibrating the in-orbit center-of-mass offset
of gravity satellite by accelerometer data". The library is the science; the Snakemake
rules and the papermill notebooks only call it.
"""

from cmoffset.version import __version__  # noqa: F401

#: J2000 epoch of GRACE-FO Level-1 time tags (GPS seconds past 2000-01-01 12:00:00).
GPS_EPOCH = "2000-01-01T12:00:00"
