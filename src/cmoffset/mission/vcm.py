"""The CoM offsets as the mission writes them: SOE ``VCM`` records (``results/vcm_records.txt``).

GRACE-FO's Sequence of Events (TN-01_SOE.txt, :mod:`cmoffset.io.soe`) records a CoM offset as a
``VCM`` line: ``<gps_seconds>  GRACEC VCM 3  x y z  comment`` (GPS seconds past J2000, the
CoM relative to the ACC proof mass in SRF, metres; the archive's only one is the all-zero
default ``0.0  GRACEC VCM 3  0.00000 0.00000 0.00000  Initial default by hywen``). This module
writes one such line per event and ACC method (``acc``, ``acc_cal``) of ``cm_offsets.csv``, so
that a user can append them to an SOE copy or hand them on without retyping: the epoch is the
event's (``cm_offsets.csv`` ``epoch``, GPS scale, whole seconds), x y z the offset in metres
with :data:`VCM_DECIMALS` decimals (1 nm: a thousandth of the µm of the CSV, far below the
1σ of about 1 µm), and the comment carries the method, the event, the 1σ (m) and the status.
A row without a finite offset on every axis is not written (it has no value to record).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from cmoffset.timeutil import iso_to_gps

#: the ACC methods of cm_offsets.csv written as VCM records
VCM_METHODS = ("acc", "acc_cal")
#: decimals of the metres written (1e-9 m = 0.001 µm)
VCM_DECIMALS = 9
#: the SOE spacecraft name of each satellite
SPACECRAFT_OF = {"C": "GRACEC", "D": "GRACED"}
_AXES = ("x", "y", "z")


def vcm_records(cm: pd.DataFrame, methods=VCM_METHODS) -> pd.DataFrame:
    """The SOE ``VCM`` records of the offsets: one per event and method with a finite offset.

    Parameters
    ----------
    cm : pandas.DataFrame
        cm_offsets.csv rows (``event_id, satellite, method, epoch`` ISO on the GPS scale,
        ``x_um .. z_um``, ``sigma_x_um .. sigma_z_um``, ``status``; µm, SRF).
    methods : sequence of str, optional
        The methods written (default ``acc``, ``acc_cal``), in this order within an event.

    Returns
    -------
    pandas.DataFrame
        Columns ``time`` (GPS s past J2000), ``spacecraft`` (GRACEC | GRACED), ``event``
        (``VCM``), ``values`` (x, y, z in m, rounded to :data:`VCM_DECIMALS`), ``comment``,
        ``event_id``, ``method``; sorted by time, then by the order of ``methods``.

    Raises
    ------
    ValueError
        A satellite other than C or D.
    """
    rows = []
    rank = {m: i for i, m in enumerate(methods)}
    for _, r in cm[cm["method"].isin(list(methods))].iterrows():
        d = np.array([float(r[f"{a}_um"]) for a in _AXES])
        if not np.all(np.isfinite(d)):
            continue
        sat = str(r["satellite"])
        if sat not in SPACECRAFT_OF:
            raise ValueError(f"{r['event_id']}: satellite {sat!r} is not one of {sorted(SPACECRAFT_OF)}")
        s = np.array([float(r[f"sigma_{a}_um"]) for a in _AXES])
        sigma = " ".join(f"{v * 1e-6:.{VCM_DECIMALS}f}" if np.isfinite(v) else "nan" for v in s)
        rows.append({"time": iso_to_gps(str(r["epoch"])), "spacecraft": SPACECRAFT_OF[sat], "event": "VCM",
                     "values": tuple(round(float(v) * 1e-6, VCM_DECIMALS) for v in d),
                     "comment": (f"CoM offset {r['method']} event {r['event_id']} sigma {sigma} m "
                                 f"(1-sigma, SRF, CoM rel. ACC proof mass) status {r['status']} by cmoffset"),
                     "event_id": r["event_id"], "method": r["method"], "_rank": rank[r["method"]]})
    out = pd.DataFrame(rows, columns=["time", "spacecraft", "event", "values", "comment", "event_id", "method",
                                      "_rank"])
    out = out.sort_values(["time", "_rank"], kind="stable").drop(columns="_rank").reset_index(drop=True)
    return out


def vcm_text(records: pd.DataFrame) -> str:
    """The lines of ``vcm_records.txt``: ``<gps_s>  GRACEC VCM 3  x y z  comment``, one a record.

    The layout of the SOE's own lines (two blanks around the spacecraft and the values); the
    time with one decimal, the metres with :data:`VCM_DECIMALS` decimals.

    Parameters
    ----------
    records : pandas.DataFrame
        :func:`vcm_records`.

    Returns
    -------
    str
        The text, one line per record, each ending in a newline ("" for no record).
    """
    lines = []
    for _, r in records.iterrows():
        vals = " ".join(f"{v:.{VCM_DECIMALS}f}" for v in r["values"])
        lines.append(f"{float(r['time']):.1f}  {r['spacecraft']} {r['event']} {len(r['values'])}  {vals}  "
                     f"{r['comment']}")
    return "".join(line + "\n" for line in lines)


def write_vcm_records(path, cm: pd.DataFrame, methods=VCM_METHODS):
    """Write ``vcm_records.txt`` atomically (:func:`vcm_records`, :func:`vcm_text`).

    Parameters
    ----------
    path : str or Path
        The file to write.
    cm : pandas.DataFrame
        cm_offsets.csv rows.
    methods : sequence of str, optional
        The methods written (default ``acc``, ``acc_cal``).

    Returns
    -------
    int
        The number of records written.
    """
    from cmoffset.atomic import write_text_atomic

    records = vcm_records(cm, methods)
    write_text_atomic(path, vcm_text(records))
    return len(records)
