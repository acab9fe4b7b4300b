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
from cmoffset.io.sce_text import sat_code as _sat_code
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
#: the real log's wordings of a campaign within one UTC day (2018-06 .. 2020-05), and the
#: simulator's own variants "table" (``hh:mm:ss – hh:mm:ss / KIND / ...``) and "timeless" (a
#: mention whose times are not given: the reader searches the day); "cmcal" puts the campaigns of
#: both satellites that start on one day in one entry
_SAME_DAY_WORDINGS = ("list", "cmcal", "fromto", "will_end", "executed", "started_ended", "ongoing",
                      "table", "cmcal_maneuver", "timeless")
#: the real log's wordings of a campaign over midnight
_MIDNIGHT_WORDINGS = ("until", "twoentry", "cmcal", "following_day", "ended_on", "two_day_lists")
#: wordings that state no span: only for campaigns with manoeuvres
_NEEDS_MANOEUVRES = ("executed", "ongoing", "cmcal_maneuver", "two_day_lists")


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


def _kind_lists(c, mark_next_day=False, day=None):
    """{kind: ["HH:MM", ...]} in time order; with ``mark_next_day`` a time after ``day`` gets "(next day)"."""
    by_kind = {}
    for m in _sorted_manoeuvres(c):
        hm = _hm(m["start_gps"])
        if mark_next_day and day is not None and _utc_minute(m["start_gps"]).date() > day:
            hm += " (next day)"
        by_kind.setdefault(str(m["kind"]).lower(), []).append(hm)
    return by_kind


def _kind_word(kind, variant):
    """The kind as the log writes it: "Pitch", and in the variants "PITCH", "pitch"."""
    name = _KIND_NAME[kind]
    return (name, name.upper(), name.lower())[variant % 3]


def _colon_lists(c, variant=0, mark_next_day=False, day=None, pad="           "):
    """"Yaw: 17:04, 18:39" lines (the 2019-2020 real form), the kind in the case ``variant`` picks."""
    return [f"{pad}{_kind_word(k, variant)}: {', '.join(t)}"
            for k, t in _kind_lists(c, mark_next_day, day).items()]


def _day_lists(c, day):
    """The "Yaw: .." lines of the manoeuvres on one UTC day."""
    sub = dict(c, manoeuvres=[m for m in _sorted_manoeuvres(c) if _utc_minute(m["start_gps"]).date() == day])
    return _colon_lists(sub, pad="                   ")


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
    if wording in ("will_end", "started_ended", "following_day", "ended_on"):
        grace = "Grace" if wording in ("started_ended", "following_day") else "GRACE"
        end = {"will_end": f"will end at {u1:%H:%M}", "started_ended": f"ended at {u1:%H:%M}",
               "following_day": f"ended at {u1:%H:%M} the following day",
               "ended_on": f"ended on {u1:%Y-%m-%d} at {u1:%H:%M}"}[wording]
        added = f". Added by {_AUTHOR} on {u1.date() + _dt.timedelta(days=1)}, from Ops Status Report."
        head = f"{grace}-{sat} CMCal{tw} started at {u0:%H:%M} and {end}" + (
            added if wording in ("will_end", "ended_on") else f" - {_AUTHOR}")
        lists = _colon_lists(c, variant=("will_end", "started_ended", "following_day", "ended_on").index(wording),
                             mark_next_day=wording == "ended_on", day=u0.date())
        out = {u0.date(): [head] + lists}
        if wording == "following_day":  # and the next day's echo (the real 2019-07-25 entry)
            out[u1.date()] = [f"Grace-{sat} CMCal which started at {u0:%H:%M} the previous day ended at "
                              f"{u1:%H:%M} - {_AUTHOR}"]
        return out
    if wording == "executed":
        head = (f"GRACE-{sat} Center-of-Mass Calibrations (CMCal){tw} were performed as planned. CMCal "
                f"maneuvers were executed on {u0:%d-%b} at:")
        return {u0.date(): [head] + _colon_lists(c, pad="                   ")}
    if wording == "ongoing":
        lri = _utc_minute(c["start_gps"] - 2400.0)
        head = (f"GRACE-{sat} At {lri:%H:%M} LRI was powered on and at "
                f"{_utc_minute(c['start_gps'] - 1800.0):%H:%M} it entered science mode.")
        body = [f"                   Ongoing Center-of-Mass Calibrations (CMCal){tw}. The following CMCal "
                "maneuver are being executed (in NOM-AH):"] + _colon_lists(c, variant=1, pad="                   ")
        return {u0.date(): [head] + body}
    if wording == "cmcal_maneuver":
        return {u0.date(): _signed([f"GRACE-{sat} CMCal Center-of-Mass calibrations maneuver{tw}"]
                                   + _colon_lists(c, variant=2, pad="                   "))}
    if wording == "table":
        head = f"GRACE-{sat} performed a CoM calibration{tw} from {u0:%H:%M} to {u1:%H:%M}"
        rows = []
        for m in _sorted_manoeuvres(c):
            a = gps_to_utc(float(m["start_gps"]))
            b = gps_to_utc(float(m["stop_gps"]) if _finite(m.get("stop_gps")) else float(m["start_gps"]) + 180.0)
            rows.append(f"        {a:%H:%M:%S} – {b:%H:%M:%S} / {_KIND_NAME[str(m['kind']).lower()].upper()} / NOM-AH")
        return {u0.date(): _signed([head] + rows)}
    if wording == "two_day_lists":
        out = {}
        for d in sorted({_utc_minute(m["start_gps"]).date() for m in _sorted_manoeuvres(c)}):
            out[d] = [f"GRACE-{sat} Center-of-Mass Calibrations (CMCal){tw} were performed to verify the "
                      "recent mass trim movement.", f"                   CMCal maneuvers were executed on {d:%d-%b}:"] \
                + _day_lists(c, d)
            out[d][-1] += f"  - {_AUTHOR}"
        return out
    if wording == "timeless":
        return {u0.date(): [f"GRACE-{sat} CoM-calibration{tw} performed; maneuver times to follow with the Ops "
                            f"Status Report - {_AUTHOR}"]}
    if wording == "twoentry":
        head = (f"GRACE-{sat} performed a CoM calibration{tw} from {u0:%Y-%m-%d %H:%M} to "
                f"{u1:%Y-%m-%d %H:%M}")
        first = _signed([head] + ["        " + b for b in _stop_form_lines(c)])
        second = [f"GRACE-{sat} continued CoM calibration until {u1:%H:%M} - {_AUTHOR}"]
        return {u0.date(): first, u1.date(): second}
    raise ValueError(f"unknown SCE wording {wording!r}")


def _move_numbers(m):
    if not (_finite(m.get("mm")) and _finite(m.get("steps"))):
        m = dict(m, **dict(zip(("steps", "mm"), trim_steps_mm(m["amount_um"]))))
    mm, amount = float(m["mm"]), float(m["amount_um"])
    sign = "+" if (mm > 0 or (mm == 0 and amount >= 0)) else "-"
    return m, mm, amount, sign


def _trim_paragraph(sat, moves, k):
    """Lines of one day's trim moves of one satellite, in the real log's forms (rotating with ``k``).

    ``k % 3``: 0, the 2018 form ("performed mass trims - ACC commanded into LRM mode", "At 11:55 trim
    mass moved in +Y direction 2487 steps (6.2 mm) for a change in CoM of +51.5 microns", mm to
    0.1 mm); 1, the 2020 form ("At 12:45 the trim mass was moved in -x direction by 5453 steps (i.e.
    -13.633 mm) for a change in the center of mass of -113.0 µm."); 2, the 2020 form over three
    bullet lines.
    """
    moves = sorted(moves, key=lambda m: float(m["time_gps"]))
    t_first, t_last = float(moves[0]["time_gps"]), float(moves[-1]["time_gps"])
    form = k % 3
    if form == 0:
        head = f"GRACE-{sat} performed mass trims - ACC commanded into LRM mode at {_hm(t_first - 300)}"
        body = [f"- MTE-A switched on at {_hm(t_first - 120)}"]
    else:
        head = f"GRACE-{sat} performed mass trims - At {_hm(t_first - 240)} the Mass Trim Electronics (MTE-A) was switched on."
        body = []
    pad = " " * len(f"GRACE-{sat} performed mass trims ")
    for j, m in enumerate(moves):
        m, mm, amount, sign = _move_numbers(m)
        axis = str(m["axis"]).upper()
        if form == 0:
            what = f"trim mass moved in {sign}{axis} direction"
            tail = f"for a change in CoM of {amount:+.1f} microns"
            if (j + k) % 2 == 0:
                body.append(f"- At {_hm(m['time_gps'])} {what} {int(m['steps'])} steps ({mm:.1f} mm) {tail}")
            else:
                body.append(f"- {what[0].upper()}{what[1:]} by {int(m['steps'])} steps ({mm:.1f} mm) "
                            f"{tail} ({_hm(m['time_gps'])})")
        elif form == 1:
            body.append(f"- At {_hm(m['time_gps'])} the trim mass was moved in {sign}{axis.lower()} direction by "
                        f"{int(m['steps'])} steps (i.e. {mm:.3f} mm) for a change in the center of mass of "
                        f"{amount:.1f} µm.")
        else:
            body += [f"- At {_hm(m['time_gps'])} the trim mass was moved in {sign}{axis.lower()} direction",
                     f"  by {int(m['steps'])} steps (i.e. {mm:.3f} mm)",
                     f"  for a change in the center of mass of {amount:.1f} µm."]
    if form == 0:
        body.append(f"- ACC commanded into NRM mode at {_hm(t_last + 300)}")
        body.append(f"- MTE-A switched off at {_hm(t_last + 420)} - {_AUTHOR}")
    else:
        body.append(f"- At {_hm(t_last + 420)} the MTE-A was switched off. - {_AUTHOR}")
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

    The campaigns are written in the real log's wordings (2018-06 .. 2020-05), rotating
    deterministically with ``wording_seed``, within a day: the "NOM-AH from HH:MM - HH:MM" list
    form, the "CMCal start:" form (the campaigns of both satellites that start on one UTC day in one
    entry), the "from HH:MM to HH:MM" form with "HH:MM - HH:MM Roll maneuver" lines, "CMCal started
    at .. and will end at .. Added by .." with "Yaw: 17:04, 18:39" lists, "Center-of-Mass
    Calibrations (CMCal) were performed ... executed on 01-Feb at:" (no span), "Grace-C CMCal
    started at .. and ended at ..", "Ongoing Center-of-Mass Calibrations" under an LRI line with
    its own times, "CMCal Center-of-Mass calibrations maneuver", and the simulator's own table
    ``hh:mm:ss – hh:mm:ss / PITCH / NOM-AH``; kinds as "Pitch", "PITCH" or "pitch". Over
    midnight: "Until YYYY-MM-DD", the two-entry "from <date> to <date>" + "continued CoM calibration
    until", "CMCal start:" with dates, "ended at .. the following day" (an unmarked next-day list,
    and the next day's "which started at .. the previous day"), "ended on <date> at .." with "(next
    day)" marks, and the list written on two days ("executed on 15-May:" / "on 16-May:"). Trim
    moves are written one paragraph per satellite and UTC day in the 2018 form (framed by ACC LRM
    mode 5 min before the first move and NRM mode 5 min after the last, and MTE-A on/off lines: the
    simulated log's narrative, :attr:`Sce.acc_modes` reads them back) or the two 2020 forms (one
    sentence, or over three bullet lines). Look-alike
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
            if w in _NEEDS_MANOEUVRES and not _sorted_manoeuvres(c):
                w = "started_ended" if w != "two_day_lists" else "following_day"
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
