"""Checks between the mission's documents, each only where the documents reach.

The SOE, the operators' log (SCE) and paper Table 2 cover different stretches of time: an SOE
extract may end in 2018-06, a log extract in 2019-06, Table 2 with the paper's data (2023-10).
A trim or campaign is "missing" from a document only inside that document's own time span
(:class:`Coverage`); outside it the check says "not checked", never "disagrees".
"""

from __future__ import annotations

import datetime as _dt
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from cmoffset.timeutil import gps_to_utc, utc_to_gps

#: largest difference (mm) between an SCE move (written to 0.1 mm) and its SOE MTEA record
MM_TOLERANCE = 0.05 + 1e-9
_COVERAGE_LINE = re.compile(r"^#\s*coverage\s*:\s*(\d{4}-\d{2}-\d{2})\s*(?:\.\.|to|-|–)\s*(\d{4}-\d{2}-\d{2})",
                            re.I)


@dataclass(frozen=True)
class Coverage:
    """The stretch of time a document speaks for: [start, stop) in GPS s past J2000.

    Parameters
    ----------
    name : str
        The document, as messages name it ("the SCE", "the SOE", "Table 2").
    start_gps, stop_gps : float
        Its first and last instant (±inf: open).
    """

    name: str
    start_gps: float = -np.inf
    stop_gps: float = np.inf

    def contains(self, t_gps: float) -> bool:
        """Whether the document speaks for ``t_gps``.

        Parameters
        ----------
        t_gps : float
            GPS s past J2000.

        Returns
        -------
        bool
            ``start_gps <= t_gps < stop_gps``.
        """
        return bool(self.start_gps <= float(t_gps) < self.stop_gps)

    def contains_day(self, date) -> bool:
        """Whether the document speaks for (part of) a UTC day.

        Parameters
        ----------
        date : str or datetime.date
            The day (ISO).

        Returns
        -------
        bool
            True when the day overlaps the coverage.
        """
        d = _dt.date.fromisoformat(str(date)[:10])
        t0 = utc_to_gps(d)
        return bool(t0 < self.stop_gps and t0 + 86400.0 > self.start_gps)

    def hull(self, other: "Coverage", name: str = "") -> "Coverage":
        """The stretch from the earlier start to the later stop of two coverages.

        Parameters
        ----------
        other : Coverage
            The other document's.
        name : str, optional
            The name of the result (default: both names joined).

        Returns
        -------
        Coverage
            The hull (a gap between the two counts as covered: the documents of one mission
            overlap).
        """
        return Coverage(name or f"{self.name} and {other.name}", min(self.start_gps, other.start_gps),
                        max(self.stop_gps, other.stop_gps))

    def describe(self) -> str:
        """``<name> (YYYY-MM-DD .. YYYY-MM-DD)``.

        Returns
        -------
        str
            The name and the span in UTC dates.
        """
        a = f"{gps_to_utc(self.start_gps):%Y-%m-%d}" if np.isfinite(self.start_gps) else "…"
        b = f"{gps_to_utc(self.stop_gps - 1.0):%Y-%m-%d}" if np.isfinite(self.stop_gps) else "…"
        return f"{self.name} ({a} .. {b})"


def sce_coverage(sce) -> Coverage:
    """The days of an SCE's entries: its first entry's day to the end of its last's.

    Parameters
    ----------
    sce : cmoffset.io.sce.Sce
        The parsed SCE.

    Returns
    -------
    Coverage
        Named "the SCE"; open when the file has no entry.
    """
    if sce.first_date is None:
        return Coverage("the SCE")
    return Coverage("the SCE", utc_to_gps(sce.first_date),
                    utc_to_gps(sce.last_date + _dt.timedelta(days=1)))


def soe_coverage(soe) -> Coverage:
    """The stretch an SOE's dated records span (the defaults at time 0 do not date it).

    Parameters
    ----------
    soe : cmoffset.io.soe.Soe
        The parsed SOE.

    Returns
    -------
    Coverage
        From the first dated record to the end of the last's UTC day, named "the SOE".
    """
    t = soe.records["time"].astype(float)
    t = t[t > 0.0]
    if not len(t):
        return Coverage("the SOE", 0.0, 0.0)
    last = gps_to_utc(float(t.max())).date() + _dt.timedelta(days=1)
    return Coverage("the SOE", float(t.min()), utc_to_gps(last))


def table_coverage(path, table: pd.DataFrame | None = None, name: str = "") -> Coverage:
    """The stretch a trims table (paper Table 2) speaks for: its ``# coverage:`` line, else its rows.

    A table that states ``# coverage: 2018-05-22 .. 2023-10-31`` covers those days (the data
    of the paper it is taken from); without the line its first to its last row's day.

    Parameters
    ----------
    path : str or Path
        The CSV.
    table : pandas.DataFrame, optional
        Its rows (column date), when already read.
    name : str, optional
        The name messages give it (default the file's name).

    Returns
    -------
    Coverage
        The table's span.
    """
    path = Path(path)
    name = name or path.name
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if not line.startswith("#"):
                break
            m = _COVERAGE_LINE.match(line.strip())
            if m:
                a, b = (_dt.date.fromisoformat(x) for x in m.groups())
                return Coverage(name, utc_to_gps(a), utc_to_gps(b + _dt.timedelta(days=1)))
    if table is None or not len(table):
        return Coverage(name, 0.0, 0.0)
    days = sorted(str(d)[:10] for d in table["date"])
    last = _dt.date.fromisoformat(days[-1]) + _dt.timedelta(days=1)
    return Coverage(name, utc_to_gps(days[0]), utc_to_gps(last))


def _trim_key_amounts(table):
    out = {}
    for _, r in table.iterrows():
        if not np.isfinite(float(r["amount_um"])):
            continue
        key = (str(r["date"])[:10], str(r["axis"]).strip().upper())
        out[key] = out.get(key, 0.0) + float(r["amount_um"])
    return out


def compare_trims(a: pd.DataFrame, b: pd.DataFrame, cov_a: Coverage | None = None,
                  cov_b: Coverage | None = None, tol_um: float = 0.05) -> list[str]:
    """Disagreements between two trims tables, each checked only where the other reaches.

    Rows are matched by UTC date and axis (rows of one table on the same date and axis are
    summed first). A trim of ``a`` is missing from ``b`` only on a day ``cov_b`` covers, and
    the other way round.

    Parameters
    ----------
    a, b : pandas.DataFrame
        Trims tables with columns date, axis, amount_um.
    cov_a, cov_b : Coverage, optional
        What each table speaks for; default open (named "the SCE" and "the other table").
    tol_um : float, optional
        Largest amount difference taken as agreement (µm; default 0.05, half the SCE's
        0.1 µm resolution).

    Returns
    -------
    list of str
        One message per trim missing, extra or with a different amount; empty when they agree.
    """
    cov_a = cov_a or Coverage("the SCE")
    cov_b = cov_b or Coverage("the other table")
    ka, kb = _trim_key_amounts(a), _trim_key_amounts(b)
    problems = []
    for key in sorted(set(ka) | set(kb)):
        date, axis = key
        if key not in kb:
            if cov_b.contains_day(date):
                problems.append(f"{date} {axis}: {ka[key]:+.1f} µm in {cov_a.name}, missing from {cov_b.name}")
        elif key not in ka:
            if cov_a.contains_day(date):
                problems.append(f"{date} {axis}: {kb[key]:+.1f} µm in {cov_b.name}, not in {cov_a.name}")
        elif abs(ka[key] - kb[key]) > float(tol_um):
            problems.append(f"{date} {axis}: amount {ka[key]:+.1f} µm in {cov_a.name}, {kb[key]:+.1f} µm "
                            f"in {cov_b.name} (tolerance {float(tol_um):g} µm)")
    return problems


def check_trims_against_soe(sce_moves: pd.DataFrame, soe, sce_cov: Coverage | None = None,
                            soe_cov: Coverage | None = None) -> list[str]:
    """Match the SCE's prose trim moves with the SOE's ``MTEA`` records, where both reach.

    A move matches a record component of the same satellite, UTC day and axis whose mm
    value agrees within :data:`MM_TOLERANCE` (the SCE writes mm to 0.1 mm); each record
    component matches one move at most. A move without a record is a problem only on a day the
    SOE covers, a record without a move only on a day the SCE covers; a move whose mm the log
    does not state matches by day and axis.

    Parameters
    ----------
    sce_moves : pandas.DataFrame
        :attr:`cmoffset.io.sce.Sce.trims` (satellite, date, axis, mm, line).
    soe : cmoffset.io.soe.Soe
        The parsed SOE.
    sce_cov, soe_cov : Coverage, optional
        What each speaks for; default :func:`soe_coverage` for the SOE and open for the SCE.

    Returns
    -------
    list of str
        One message per unmatched move or record component; empty when they agree.
    """
    from cmoffset.io.soe import mtea_moves

    soe_moves = mtea_moves(soe)
    sce_cov = sce_cov or Coverage("the SCE")
    soe_cov = soe_cov or soe_coverage(soe)
    used = set()
    problems = []
    for _, mv in sce_moves.iterrows():
        match = None
        mm = float(mv["mm"]) if mv["mm"] is not None else np.nan
        for j, r in soe_moves.iterrows():
            if (j not in used and r["satellite"] == mv["satellite"] and r["date"] == mv["date"]
                    and r["axis"] == str(mv["axis"]).upper()
                    and (not np.isfinite(mm) or abs(r["mm"] - mm) <= MM_TOLERANCE)):
                match = j
                break
        if match is not None:
            used.add(match)
        elif soe_cov.contains_day(mv["date"]):
            what = f"{mm:+.1f} mm" if np.isfinite(mm) else "(mm not stated)"
            problems.append(f"SCE line {int(mv['line'])}: GRACE-{mv['satellite']} {mv['date']} "
                            f"{mv['axis']} {what} has no SOE MTEA record")
    for j, r in soe_moves.iterrows():
        if j not in used and sce_cov.contains_day(r["date"]):
            problems.append(f"SOE line {r['line']}: MTEA GRACE{r['satellite']} {r['date']} "
                            f"{r['axis']} {r['mm']:+.3f} mm has no SCE trim move")
    return problems


RUN_TRIMS_COLUMNS = ["date", "axis", "amount_um", "frame", "n_moves", "lines", "source", "mm",
                     "um_per_mm"]


def commanded_trims(sce, soe, satellite: str, prefer: str = "mtea") -> pd.DataFrame:
    """One satellite's trims, per UTC day and axis, from the SOE's MTEA records and the log's prose.

    With ``prefer = "mtea"`` (the default) the machine-readable MTEA moves are the trims, their
    µm from the ratio the log's stated trims give (:func:`cmoffset.io.soe.mtea_trims`); with
    ``prefer = "sce"`` the log's stated µm are. A trim (UTC day and axis) that only one of the
    two documents states is taken from it, so that none is lost (``source`` says which; the
    disagreement, where both documents cover the day, is :func:`check_trims_against_soe`'s).

    Parameters
    ----------
    sce : cmoffset.io.sce.Sce or None
        The parsed SCE.
    soe : cmoffset.io.soe.Soe or None
        The parsed SOE.
    satellite : str
        "C" or "D".
    prefer : {"mtea", "sce"}, optional
        Which document's numbers are the trims where both state one.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`RUN_TRIMS_COLUMNS`: date, axis, amount_um (0.1 µm), frame (SRF), n_moves,
        lines (SOE or SCE line numbers), source ("mtea" | "sce"), mm (the day's travel, NaN
        where only the log states it), um_per_mm (the ratio used, NaN for the log's own µm);
        ``attrs["mte_ratio"]`` where the SOE was read.
    """
    from cmoffset.io.sce_text import sat_code
    from cmoffset.io.sce_trims import stated_trims
    from cmoffset.io.soe import mtea_trims

    s = sat_code(satellite)
    rows = {}
    ratio = None
    log_rows = {}
    if sce is not None:
        for _, r in stated_trims(sce, s).iterrows():
            moves = sce.trims[(sce.trims["satellite"] == s) & (sce.trims["date"] == r["date"])
                              & (sce.trims["axis"] == r["axis"])]
            mm = moves["mm"].astype(float)
            log_rows[(r["date"], r["axis"])] = (r["date"], r["axis"], float(r["amount_um"]), "SRF",
                                                int(r["n_moves"]), list(r["lines"]), "sce",
                                                float(mm.sum()) if np.isfinite(mm).all() else np.nan, np.nan)
    soe_rows = {}
    if soe is not None:
        mt = mtea_trims(soe, sce.trims if sce is not None else None)
        ratio = mt.attrs["mte_ratio"]
        mt = mt[mt["satellite"] == s]
        for (date, axis), g in mt.groupby(["date", "axis"], sort=True):
            soe_rows[(date, axis)] = (str(date), str(axis), round(float(g["amount_um"].sum()), 1), "SRF",
                                      int(len(g)), [int(n) for n in g["line"]], "mtea",
                                      float(g["mm"].sum()), float(ratio["um_per_mm"]))
    first, second = (soe_rows, log_rows) if prefer == "mtea" else (log_rows, soe_rows)
    rows.update(first)
    for key, row in second.items():  # a trim only the other document states: kept, never dropped
        rows.setdefault(key, row)
    out = pd.DataFrame([rows[k] for k in sorted(rows)], columns=RUN_TRIMS_COLUMNS)
    if ratio is not None:
        out.attrs["mte_ratio"] = ratio
    return out
