"""The trim-mass move that brings the CoM offset to zero (``results/trim_advice.csv``).

GRACE-FO moves the CoM with its mass-trim mechanism (MTE-A): a trim mass travels along an SRF
axis in steps of :data:`MM_PER_MTE_STEP` (the SOE's ``MTEA`` records give the move in mm,
``3 dX dY dZ``; the operators' log TN-01a_SCE the steps and the resulting CoM change in µm:
"trim mass moved in +Y direction 2487 steps (6.2 mm) for a change in CoM of +51.5 microns").
The CoM change is proportional to the move, at a ratio κ (µm of d per mm of travel, the trim
mass over the satellite's mass):

    Δd = κ · move_mm

so the move that nulls an offset d is ``move_mm = −d / κ`` per axis, with
``σ_mm² = (σ_d / κ)² + (d σ_κ / κ²)²``.

κ is measured from the data, in this order (:func:`trim_ratio`):

1. the trims table's own rows that carry both the CoM change (``amount_um``) and the move
   (``mm``);
2. else the SOE's ``MTEA`` moves paired with the trims by satellite, UTC day and axis (the
   day's moves summed, as the trims table sums the day's CoM changes);
3. else the constant :data:`UM_PER_MM_GRACEFO_C`, Σ|µm| / Σ|mm| of the real log's four trim days
   (their µm in TN-01a_SCE, their mm in the SOE's MTEA records), with their spread.

κ's value, spread (the standard deviation of the pairs, not of their mean: the ratio drifts as
the satellite's mass drops, 8.28 µm/mm in 2018, 8.29 in 2020 and 8.36 for the 2024-01-18 move
of +14.36 mm for +120 µm) and source are written beside every row.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from cmoffset.timeutil import iso_to_gps, utc_day

from cmoffset.io.soe import MTE_UM_PER_MM, MTE_UM_PER_MM_SPREAD, Soe, ratio_of_pairs
from cmoffset.io.soe import mtea_moves as _soe_mtea_moves

#: trim-mass travel per MTE step (mm): 2487 steps = 6.2175 mm, 725 steps = 1.8125 mm, 5453 steps
#: = 13.6325 mm, 1544 steps = 3.86 mm (TN-01a_SCE's steps, the SOE MTEA records' mm, GRACE-FO C)
MM_PER_MTE_STEP = 0.0025
#: µm of CoM change per mm of trim-mass travel, GRACE-FO C's four real trim days (TN-01a_SCE's µm over
#: the SOE MTEA mm, 2018-07-18 .. 2020-05-14: 8.2814 8.2816 8.2890 8.2902), and their spread
#: (:data:`cmoffset.io.soe.MTE_UM_PER_MM`, the one definition)
UM_PER_MM_GRACEFO_C = MTE_UM_PER_MM
UM_PER_MM_GRACEFO_C_SPREAD = MTE_UM_PER_MM_SPREAD

TRIM_ADVICE_COLUMNS = [
    "satellite", "kind", "date", "axis", "events", "method", "d_um", "sigma_d_um", "commanded_um",
    "estimated_um", "sigma_um", "move_mm", "sigma_mm", "move_steps", "sigma_steps", "residual_um",
    "um_per_mm", "sigma_um_per_mm", "n_ratio_pairs", "ratio_from", "note"]
_AXES = ("x", "y", "z")


def daily_mtea_moves(soe_records: pd.DataFrame, satellite: str) -> pd.DataFrame:
    """The SOE's MTEA trim-mass moves of one satellite, one row per UTC day and axis (mm summed).

    Parameters
    ----------
    soe_records : pandas.DataFrame
        :attr:`cmoffset.io.soe.Soe.records` (``time`` GPS s, ``spacecraft``, ``event``,
        ``values``).
    satellite : str
        ``C`` or ``D`` (records of ``GRACEC`` / ``GRACED``).

    Returns
    -------
    pandas.DataFrame
        Columns ``date`` (UTC, ISO), ``axis`` (x, y, z), ``mm`` (signed, the day's moves summed),
        ``n_moves``; only the axes that moved.
    """
    cols = ["date", "axis", "mm", "n_moves"]
    if soe_records is None or not len(soe_records):
        return pd.DataFrame(columns=cols)
    moves = _soe_mtea_moves(Soe(records=soe_records))
    moves = moves[moves["satellite"] == str(satellite)]
    if not len(moves):
        return pd.DataFrame(columns=cols)
    moves = moves.assign(axis=moves["axis"].str.lower(), n_moves=1)
    return moves.groupby(["date", "axis"], as_index=False).agg(mm=("mm", "sum"), n_moves=("n_moves", "sum"))


def trim_ratio(trims: pd.DataFrame | None, mtea: pd.DataFrame | None = None) -> dict:
    """κ, the CoM change per mm of trim-mass travel (µm/mm), measured from the trims.

    The sources in order (module docstring): the trims table's rows carrying ``amount_um`` and
    ``mm``; the MTEA moves (:func:`daily_mtea_moves`) paired with the trims by UTC day and axis; the
    constant :data:`UM_PER_MM_GRACEFO_C`. Also the travel per MTE step, from rows carrying
    ``steps`` and ``mm`` where the table has them, else :data:`MM_PER_MTE_STEP`.

    Parameters
    ----------
    trims : pandas.DataFrame or None
        One satellite's trims (``date``, ``axis``, ``amount_um``; optionally ``mm``, ``steps``).
    mtea : pandas.DataFrame, optional
        That satellite's MTEA moves (:func:`daily_mtea_moves`).

    Returns
    -------
    dict
        ``um_per_mm``, ``sigma_um_per_mm`` (the pairs' standard deviation; the constant's spread
        for one pair or none), ``n_pairs``, ``pairs`` (list of ``(date, axis, amount_um, mm)``),
        ``from`` (which source, in words), ``mm_per_step``, ``mm_per_step_from``.
    """
    pairs, source = [], ""
    tr = trims if trims is not None else pd.DataFrame(columns=["date", "axis", "amount_um"])
    if "mm" in tr.columns:
        for _, r in tr.iterrows():
            a, m = float(r["amount_um"]), pd.to_numeric(r["mm"], errors="coerce")
            if np.isfinite(a) and np.isfinite(m) and m != 0:
                pairs.append((str(r["date"]), str(r["axis"]).lower(), a, float(m)))
        source = "the trims table's rows with amount_um and mm"
    if not pairs and mtea is not None and len(mtea) and len(tr):
        moves = {(str(d), str(a).lower()): float(m) for d, a, m in zip(mtea["date"], mtea["axis"], mtea["mm"])}
        for _, r in tr.iterrows():
            m = moves.get((str(r["date"]), str(r["axis"]).lower()))
            a = float(r["amount_um"])
            if m and np.isfinite(a):
                pairs.append((str(r["date"]), str(r["axis"]).lower(), a, m))
        source = "the SOE's MTEA moves paired with the trims by UTC day and axis"
    ratios = np.array([a / m for _, _, a, m in pairs])
    if ratios.size:
        kappa, spread = ratio_of_pairs((a, m) for _, _, a, m in pairs)
        spread = spread if np.isfinite(spread) else UM_PER_MM_GRACEFO_C_SPREAD
        source = f"{source} ({ratios.size} pairs, {ratios.min():.4f} .. {ratios.max():.4f})"
    else:
        kappa, spread = UM_PER_MM_GRACEFO_C, UM_PER_MM_GRACEFO_C_SPREAD
        source = ("constant: GRACE-FO C's four real trim days (TN-01a_SCE µm over the SOE MTEA mm, "
                  "2018-07-18 .. 2020-05-14); no trim of this run states its move")
    per_step, per_step_from = MM_PER_MTE_STEP, "constant (2487 steps = 6.2175 mm, real log and SOE)"
    if {"steps", "mm"} <= set(tr.columns):
        s = pd.to_numeric(tr["steps"], errors="coerce").to_numpy(float)
        m = pd.to_numeric(tr["mm"], errors="coerce").to_numpy(float)
        ok = np.isfinite(s) & np.isfinite(m) & (s > 0)
        if ok.any():
            per_step = float(np.mean(np.abs(m[ok]) / s[ok]))
            per_step_from = f"the trims table's rows with steps and mm ({int(ok.sum())})"
    return {"um_per_mm": kappa, "sigma_um_per_mm": spread, "n_pairs": int(ratios.size), "pairs": pairs,
            "from": source, "mm_per_step": per_step, "mm_per_step_from": per_step_from}


def nulling_move(d_um: float, sigma_d_um: float, ratio: dict) -> dict:
    """The trim-mass move along one axis that brings the offset ``d_um`` to zero.

    ``move_mm = −d / κ``; the steps are its nearest whole number of MTE steps; the CoM change
    they command and the offset they leave (the step rounding, a hundredth of a µm).

    Parameters
    ----------
    d_um : float
        The CoM offset on the axis (µm, SRF).
    sigma_d_um : float
        Its 1σ (µm).
    ratio : dict
        :func:`trim_ratio`.

    Returns
    -------
    dict
        ``move_mm``, ``sigma_mm`` (d's σ and κ's spread), ``move_steps`` (signed int, or None
        without a finite d), ``sigma_steps``, ``commanded_um`` (κ · steps · mm per step),
        ``residual_um`` (d + commanded_um).
    """
    k, sk, per_step = ratio["um_per_mm"], ratio["sigma_um_per_mm"], ratio["mm_per_step"]
    if not np.isfinite(d_um):
        return {"move_mm": np.nan, "sigma_mm": np.nan, "move_steps": None, "sigma_steps": np.nan,
                "commanded_um": np.nan, "residual_um": np.nan}
    move = -float(d_um) / k
    sig = float(np.hypot(sigma_d_um / k, d_um * sk / k ** 2))
    steps = int(np.rint(move / per_step))
    commanded = k * steps * per_step
    return {"move_mm": move, "sigma_mm": sig, "move_steps": steps, "sigma_steps": sig / per_step,
            "commanded_um": commanded, "residual_um": float(d_um) + commanded}


def _last_solved(cm_sat: pd.DataFrame, methods) -> tuple[pd.Series | None, str]:
    for method in methods:
        rows = cm_sat[cm_sat["method"] == method]
        rows = rows[np.isfinite(rows[[f"{a}_um" for a in _AXES]].to_numpy(float)).all(axis=1)]
        if len(rows):
            t = np.array([iso_to_gps(str(e)) for e in rows["epoch"]])
            return rows.iloc[int(np.argmax(t))], method
    return None, ""


def trim_advice_table(cm: pd.DataFrame, trims: dict, trims_tab: pd.DataFrame | None = None,
                      soe_records: pd.DataFrame | None = None, methods=("acc_cal", "acc")) -> pd.DataFrame:
    """trim_advice.csv: per satellite, the move per axis that nulls d at its last event, and the past trims.

    Per satellite: three ``advice`` rows (SRF x, y, z) from the offset of its last event solved
    by the first of ``methods`` that has one, with the commanded CoM change of the trims after
    that event added (their amounts, exact), the move (:func:`nulling_move`) in mm and MTE
    steps with σ; then one ``past trim`` row per trim of trims.csv: its commanded and
    estimated jump (µm, with σ), its move (the MTEA mm or the table's mm where given, else the
    commanded µm over κ, said in ``note``) and steps. κ (:func:`trim_ratio`) on every row.

    Parameters
    ----------
    cm : pandas.DataFrame
        cm_offsets.csv rows (µm, SRF).
    trims : dict of str to pandas.DataFrame
        {satellite: trims table} (:func:`cmoffset.mission.aggregate.run_trims`).
    trims_tab : pandas.DataFrame, optional
        trims.csv (:func:`cmoffset.mission.aggregate.trims_table`); None: no past-trim rows.
    soe_records : pandas.DataFrame, optional
        The SOE's records (:attr:`cmoffset.io.soe.Soe.records`), for the MTEA moves.
    methods : sequence of str, optional
        The methods whose offset is advised on, in order of preference (default acc_cal, acc).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`TRIM_ADVICE_COLUMNS` (µm, mm, steps; dates UTC).
    """
    from cmoffset.mission.aggregate import satellites_of, trims_of

    rows = []
    for sat in satellites_of(cm):
        cm_sat = cm[cm["satellite"].astype(str) == sat]
        tr = trims_of(trims, sat) if trims else None
        moves = daily_mtea_moves(soe_records, sat)
        ratio = trim_ratio(tr, moves)
        kappa = {"um_per_mm": ratio["um_per_mm"], "sigma_um_per_mm": ratio["sigma_um_per_mm"],
                 "n_ratio_pairs": ratio["n_pairs"], "ratio_from": ratio["from"]}
        last, method = _last_solved(cm_sat, methods)
        if last is None:
            for a in _AXES:
                rows.append({"satellite": sat, "kind": "advice", "axis": a.upper(), **kappa,
                             "note": f"no event of GRACE-FO {sat} has a solution ({', '.join(methods)})"})
        else:
            t_last = iso_to_gps(str(last["epoch"]))
            later = (tr[tr["gps"] > t_last] if tr is not None and len(tr) and "gps" in tr.columns
                     else pd.DataFrame(columns=["date", "axis", "amount_um"]))
            all_ids = cm_sat.drop_duplicates("event_id")
            t_all = np.array([iso_to_gps(str(e)) for e in all_ids["epoch"]])
            newest = str(all_ids["event_id"].iloc[int(np.argmax(t_all))]) if len(all_ids) else ""
            for a in _AXES:
                d, s = float(last[f"{a}_um"]), float(last[f"sigma_{a}_um"])
                after = later[later["axis"].astype(str).str.lower() == a]
                d_now = d + float(after["amount_um"].sum())
                notes = []
                if len(after):
                    notes.append("d after the later trim(s) " + ", ".join(
                        f"{dt} ({am:+.1f} um)" for dt, am in zip(after["date"], after["amount_um"])))
                if newest and newest != str(last["event_id"]):
                    notes.append(f"the last event {newest} has no {method} solution")
                rows.append({"satellite": sat, "kind": "advice", "date": utc_day(t_last).isoformat(),
                             "axis": a.upper(), "events": str(last["event_id"]), "method": method,
                             "d_um": d_now, "sigma_d_um": s, **nulling_move(d_now, s, ratio), **kappa,
                             "note": "; ".join(notes)})
        for _, t in (trims_tab[trims_tab["satellite"].astype(str) == sat].iterrows()
                     if trims_tab is not None and len(trims_tab) else ()):
            ax = str(t["axis"]).lower()
            mm, note = _commanded_move(tr, moves, str(t["date"]), ax)
            if mm is None:
                mm, note = float(t["commanded_um"]) / ratio["um_per_mm"], "move: commanded um / um_per_mm"
            ev = " -> ".join(str(e) for e in (t.get("event_before"), t.get("event_after")) if isinstance(e, str))
            rows.append({"satellite": sat, "kind": "past trim", "date": str(t["date"]), "axis": ax.upper(),
                         "events": ev, "method": "acc", "commanded_um": float(t["commanded_um"]),
                         "estimated_um": t["estimated_um"], "sigma_um": t["sigma_um"], "move_mm": mm,
                         "move_steps": int(np.rint(mm / ratio["mm_per_step"])), **kappa,
                         "note": "; ".join(x for x in (note, str(t.get("note") or "")) if x and x != "nan")})
    return pd.DataFrame(rows, columns=TRIM_ADVICE_COLUMNS)


def _commanded_move(tr, moves, date, axis):
    """(mm, where from) of a past trim: the trims table's mm, else the day's MTEA moves; (None, '')."""
    if tr is not None and "mm" in tr.columns:
        sel = tr[(tr["date"].astype(str) == date) & (tr["axis"].astype(str).str.lower() == axis)]
        mm = pd.to_numeric(sel["mm"], errors="coerce").dropna()
        if len(mm):
            return float(mm.sum()), "move: the trims table's mm"
    if moves is not None and len(moves):
        sel = moves[(moves["date"] == date) & (moves["axis"] == axis)]
        if len(sel):
            return float(sel["mm"].sum()), f"move: the SOE's MTEA records ({int(sel['n_moves'].sum())})"
    return None, ""
