"""The simulated mission's operators' log: a TN-01a_SCE file written in the real log's wordings.

The simulator writes its campaigns and trims as the operators do, in the wordings of the real
log (``../shared/real/TN-01a_SCE_*.txt``), rotating through them deterministically, so that the
same reader (:mod:`cmoffset.io.sce`) that reads the real log is tested on every one of them.
"""

from __future__ import annotations

import datetime as _dt

import numpy as np
import pandas as pd

from cmoffset.atomic import write_text_atomic
from cmoffset.io.sce import sat_code as _sat_code
from cmoffset.io.sce_trims import trim_steps_mm
from cmoffset.timeutil import gps_to_utc
from pathlib import Path

#: the header comment block of the real TN-01a_SCE.txt
SCE_HEADER = """\
# This file contains GRACE-FO SPACECRAFT_EVENTS, manually written by Level-1 Science Data System
# operators at NASA JPL, and updated with each weekly incremental data release. The contents of 
# this file augment the machine-readable Sequence of Events file [TN-01_SOE.txt].
#
# Formatting:
# - Each day entry starts with date in YYYY-MM-DD format.
# - Multiple entries per date (typically) start with a new line.
#
"""


def _finite(x):
    return x is not None and np.isfinite(float(x))

_KIND_NAME = {"pitch": "Pitch", "roll": "Roll", "yaw": "Yaw"}
_AUTHOR = "cmoffset-sim"
_SAME_DAY_WORDINGS = ("list", "cmcal", "fromto")
_MIDNIGHT_WORDINGS = ("until", "twoentry", "cmcal")


def _utc_minute(t_gps):
    """The UTC instant of ``t_gps`` rounded to the minute (the SCE's resolution)."""
    u = gps_to_utc(float(t_gps)) + _dt.timedelta(seconds=30)
    return u.replace(second=0, microsecond=0)


def _hm(t_gps):
    return f"{_utc_minute(t_gps):%H:%M}"


def _records(obj):
    if obj is None:
        return []
    if isinstance(obj, pd.DataFrame):
        return obj.to_dict("records")
    return [dict(r) for r in obj]


def _sorted_manoeuvres(c):
    return sorted((m for m in c.get("manoeuvres") or [] if _finite(m.get("start_gps"))),
                  key=lambda m: float(m["start_gps"]))


def _kind_lists(c):
    by_kind = {}
    for m in _sorted_manoeuvres(c):
        by_kind.setdefault(str(m["kind"]).lower(), []).append(_hm(m["start_gps"]))
    return by_kind


def _stop_form_lines(c):
    out = []
    for m in _sorted_manoeuvres(c):
        name = _KIND_NAME[str(m["kind"]).lower()]
        if _finite(m.get("stop_gps")):
            out.append(f"- {_hm(m['start_gps'])} - {_hm(m['stop_gps'])} {name} maneuver")
        else:
            out.append(f"- {name} maneuver at {_hm(m['start_gps'])}")
    return out


def _list_form_lines(c):
    out = []
    for kind, times in _kind_lists(c).items():
        plural = "s" if len(times) > 1 else ""
        out.append(f"- {_KIND_NAME[kind]} maneuver{plural} at {', '.join(times)}")
    return out


def _cmcal_block(c):
    sat = c["satellite"]
    u0, u1 = _utc_minute(c["start_gps"]), _utc_minute(c["stop_gps"])
    lines = [f"GRACE-{sat}: CMCal start: {u0:%Y%m%d %H:%M}, CMCal end: {u1:%Y%m%d %H:%M}"]
    kinds = list(_kind_lists(c).items())
    for i, (kind, times) in enumerate(kinds):
        lead = "         CMCal maneuvers: " if i == 0 else " " * 26
        lines.append(f"{lead}{_KIND_NAME[kind]}: {', '.join(times)}")
    return lines


def _test_word(c):
    return " test" if c.get("test") else ""


def _signed(lines):
    """The paragraph's lines with the operator's signature on the last, as in the real file."""
    return lines[:-1] + [f"{lines[-1]} - {_AUTHOR}"]


def _campaign_paragraphs(c, wording):
    """{utc date: [paragraph lines]} of one campaign in one wording (not 'cmcal')."""
    sat = c["satellite"]
    u0, u1 = _utc_minute(c["start_gps"]), _utc_minute(c["stop_gps"])
    tw = _test_word(c)
    if wording == "list":
        head = f"GRACE-{sat} performed CoM calibration{tw} - NOM-AH from {u0:%H:%M} - {u1:%H:%M}"
        body = _list_form_lines(c)
        pad = " " * (len(f"GRACE-{sat} performed CoM calibration{tw} "))
        return {u0.date(): _signed([head] + [pad + b for b in body])}
    if wording == "fromto":
        head = f"GRACE-{sat} performed a CoM calibration{tw} from {u0:%H:%M} to {u1:%H:%M}"
        return {u0.date(): _signed([head] + ["        " + b for b in _stop_form_lines(c)])}
    if wording == "until":
        head = f"Until {u1:%Y-%m-%d} GRACE-{sat} performed CoM calibration{tw}"
        body = [f"- NOM-AH {u0:%Y-%m-%d %H:%M} - {u1:%Y-%m-%d %H:%M}"] + _list_form_lines(c)
        return {u0.date(): _signed([head] + body)}
    if wording == "twoentry":
        head = (f"GRACE-{sat} performed a CoM calibration{tw} from {u0:%Y-%m-%d %H:%M} to "
                f"{u1:%Y-%m-%d %H:%M}")
        first = _signed([head] + ["        " + b for b in _stop_form_lines(c)])
        second = [f"GRACE-{sat} continued CoM calibration until {u1:%H:%M} - {_AUTHOR}"]
        return {u0.date(): first, u1.date(): second}
    raise ValueError(f"unknown SCE wording {wording!r}")


def _trim_paragraph(sat, moves, k):
    """Lines of one day's trim moves of one satellite ("performed mass trims" form)."""
    moves = sorted(moves, key=lambda m: float(m["time_gps"]))
    t_first, t_last = float(moves[0]["time_gps"]), float(moves[-1]["time_gps"])
    head = f"GRACE-{sat} performed mass trims - ACC commanded into LRM mode at {_hm(t_first - 300)}"
    pad = " " * len(f"GRACE-{sat} performed mass trims ")
    body = [f"- MTE-A switched on at {_hm(t_first - 120)}"]
    for j, m in enumerate(moves):
        if not (_finite(m.get("mm")) and _finite(m.get("steps"))):
            m = dict(m, **dict(zip(("steps", "mm"), trim_steps_mm(m["amount_um"]))))
        mm = float(m["mm"])
        amount = float(m["amount_um"])
        sign = "+" if (mm > 0 or (mm == 0 and amount >= 0)) else "-"
        what = (f"trim mass moved in {sign}{str(m['axis']).upper()} direction")
        tail = f"for a change in CoM of {amount:+.1f} microns"
        if (j + k) % 2 == 0:
            body.append(f"- At {_hm(m['time_gps'])} {what} {int(m['steps'])} steps ({mm:.1f} mm) {tail}")
        else:
            body.append(f"- {what[0].upper()}{what[1:]} by {int(m['steps'])} steps ({mm:.1f} mm) "
                        f"{tail} ({_hm(m['time_gps'])})")
    body.append(f"- ACC commanded into NRM mode at {_hm(t_last + 300)}")
    body.append(f"- MTE-A switched off at {_hm(t_last + 420)} - {_AUTHOR}")
    return [head] + [pad + b for b in body]


def _noise_paragraphs(first_day, last_day):
    """Look-alike entries that are not CoM calibrations (thruster, KBR, IPU, plateau test)."""
    before = first_day - _dt.timedelta(days=1)
    after = last_day + _dt.timedelta(days=1)
    return {
        before: [
            ["GRACE-C performed a calibration maneuver from 06:19:26 to 06:21:33 (2.0 cm/sec) "
             "using both OCT thrusters"],
            ["GRACE-D performed a drift stop  maneuver from 10:55:57 to 11:02:43 (6.0 cm/sec) "
             "using both OCT thrusters"],
        ],
        after: [
            ["GRACE-C and GRACE-D performed KBR calibration maneuvers from 04:10 to 04:40"],
            ["GRACE-D IPU reset at 11:00:00.0000, then KBR tracking start at 11:03"],
            [f"Thruster plateau test on both satellites beginning at ~13:30 - {_AUTHOR}"],
        ],
    }


def write_sce(path, campaigns, trims, wording_seed=0, note: str = "") -> Path:
    """Write a TN-01a-style SCE file (the real header, entries by date) atomically.

    The campaigns are written in the real wordings, rotating deterministically with
    ``wording_seed``: the "NOM-AH from HH:MM - HH:MM" list form, the "CMCal start:" form (the
    campaigns of both satellites that start on one UTC day in one entry), the "from HH:MM to
    HH:MM" form with "HH:MM - HH:MM Roll maneuver" lines; a campaign over midnight in the
    "Until YYYY-MM-DD" form, the two-entry "from <date> to <date>" + "continued CoM
    calibration until" form or the "CMCal start:" form. Trim moves are written in the
    "performed mass trims" form, one paragraph per satellite and UTC day, framed by ACC LRM
    mode 5 min before the first move and NRM mode 5 min after the last, and MTE-A on/off
    lines (the simulated log's narrative: :attr:`Sce.acc_modes` reads them back). Look-alike
    entries (a thruster calibration manoeuvre, a drift stop, a KBR calibration, an IPU
    reset, a thruster plateau test) go on the day before the first and after the last item.
    Times are rounded to the minute (UTC), as in the real file.

    Parameters
    ----------
    path : str or Path
        The file to write.
    campaigns : pandas.DataFrame or iterable of dict
        satellite ("C"/"D"), start_gps, stop_gps (GPS s), manoeuvres (list of dicts kind
        "pitch"/"roll"/"yaw", start_gps, stop_gps or None), test (optional bool).
    trims : pandas.DataFrame or iterable of dict
        Trim moves: satellite, time_gps, axis (X/Y/Z), amount_um (signed, µm), and optionally
        mm (signed) and steps (where absent or NaN: :func:`trim_steps_mm`).
    wording_seed : int, optional
        Shifts the rotation of the wordings (default 0).
    note : str, optional
        A comment line (``# ...``) written after the header, e.g. that the file is simulated.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        When a campaign has no finite start or stop, or names a satellite other than C/D.
    """
    camps = _records(campaigns)
    for c in camps:
        c["satellite"] = _sat_code(c["satellite"])
        if not (_finite(c.get("start_gps")) and _finite(c.get("stop_gps"))):
            raise ValueError(f"campaign of GRACE-{c['satellite']} needs a finite start_gps and "
                             f"stop_gps (got {c.get('start_gps')!r}, {c.get('stop_gps')!r})")
    camps.sort(key=lambda c: (float(c["start_gps"]), c["satellite"]))
    moves = _records(trims)
    for m in moves:
        m["satellite"] = _sat_code(m["satellite"])
    days: dict = {}

    def add(day, para):
        days.setdefault(day, []).append(para)

    groups: dict = {}
    for c in camps:
        groups.setdefault(_utc_minute(c["start_gps"]).date(), []).append(c)
    n_midnight = 0
    for g, (day, group) in enumerate(sorted(groups.items())):
        wording = _SAME_DAY_WORDINGS[(int(wording_seed) + g) % len(_SAME_DAY_WORDINGS)]
        tests = {bool(c.get("test")) for c in group}
        if wording == "cmcal" and len(tests) == 1:
            who = "both spacecraft" if len({c["satellite"] for c in group}) > 1 else \
                f"GRACE-{group[0]['satellite']}"
            over = any(_utc_minute(c["stop_gps"]).date() != day for c in group)
            head = (f"CoM calibration{' test' if tests == {True} else ''} on {who}"
                    f"{', extending into the next day' if over else ''} - {_AUTHOR}")
            add(day, [head])
            for c in group:
                add(day, _cmcal_block(c))
            continue
        for c in group:
            w = wording if wording != "cmcal" else "fromto"
            if _utc_minute(c["stop_gps"]).date() != _utc_minute(c["start_gps"]).date():
                w = _MIDNIGHT_WORDINGS[(int(wording_seed) + n_midnight) % len(_MIDNIGHT_WORDINGS)]
                n_midnight += 1
                if w == "cmcal":
                    add(day, [f"CoM calibration{_test_word(c)} on GRACE-{c['satellite']}, "
                              f"extending into the next day - {_AUTHOR}"])
                    add(day, _cmcal_block(c))
                    continue
            for d, para in _campaign_paragraphs(c, w).items():
                add(d, para)
    trim_days: dict = {}
    for m in moves:
        if not _finite(m.get("time_gps")):
            raise ValueError(f"trim move of GRACE-{m['satellite']} needs a finite time_gps")
        trim_days.setdefault((_utc_minute(m["time_gps"]).date(), m["satellite"]), []).append(m)
    for k, ((day, sat), ms) in enumerate(sorted(trim_days.items())):
        add(day, _trim_paragraph(sat, ms, k + int(wording_seed)))
    if days:
        for day, paras in _noise_paragraphs(min(days), max(days)).items():
            for p in paras:
                add(day, p)
    out = [SCE_HEADER.rstrip("\n")] + ([f"# {note}"] if note else [])
    for day in sorted(days):
        for i, para in enumerate(days[day]):
            lead = f"{day:%Y-%m-%d} " if i == 0 else " " * 11
            out.append(lead + para[0])
            out += [" " * 11 + line for line in para[1:]]
    return write_text_atomic(path, "\n".join(out) + "\n")
