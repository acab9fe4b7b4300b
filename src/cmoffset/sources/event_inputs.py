"""The Level-1 inputs of one event: every day's archives fetched, their members extracted.

Missing data is not an error here: the days that cannot be served are reported (see
:mod:`cmoffset.sources`).
"""

from __future__ import annotations

import logging
from pathlib import Path

from cmoffset.errors import MissingDataError
from cmoffset.io import product_filename
from cmoffset.sources.archives import ensure_archive, fetch_archives
from cmoffset.sources.cache import _drop_cached
from cmoffset.sources.extract import extract_members_needed, member_reusable
from cmoffset.sources.locations import LEVELS, PRODUCTS, _as_date, local_path_for, member_names
from cmoffset.sources.settings import level1_dir, source_of
from cmoffset.sources.verify import CorruptFileError

log = logging.getLogger(__name__)


def _extract_or_refetch(cfg: dict, archive: Path, level: str, day, required, optional, dest_dir) -> dict:
    """Extract from a daily archive; a cached download found corrupt is fetched once more.

    A corrupt archive of a local or synthetic tree is raised: that tree is the user's to fix.
    """
    try:
        return extract_members_needed(archive, required, dest_dir, optional)
    except CorruptFileError as exc:
        if source_of(cfg) in ("local", "synthetic"):
            raise
        log.warning("cached archive unreadable, fetching it again: %s", exc)
        _drop_cached(archive)
        archive = ensure_archive(cfg, level, day)
        return extract_members_needed(archive, required, dest_dir, optional)


def extract_event_inputs(cfg: dict, satellite: str, days, dest_dir=None) -> dict:
    """Fetch and extract ACC1A and SCA1B (and MAG1B when present) of ``satellite`` for ``days``.

    Files go to ``<dest_dir>/<YYYY-MM-DD>/<member>`` (default ``dest_dir``:
    ``<data_root>/level1/<source tag>/<sat>``, :func:`level1_dir`); a day whose files are all
    extracted needs no archive. A day is in ``missing_days`` when a required product (ACC1A
    or SCA1B) cannot be had (404, not in the tree, member absent); the other days go on.
    Hard failures (unreachable host, repeated corrupt downloads) are raised.
    ``extract_event_inputs_detailed`` also says which product is missing on which day.

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``).
    satellite : str
        ``C`` or ``D`` (case-insensitive).
    days : iterable of datetime.date or str
        The UTC days the event touches.
    dest_dir : str or Path, optional
        Where the members go; default None: :func:`level1_dir`.

    Returns
    -------
    dict
        ``{"ACC1A": [Path], "SCA1B": [Path], "MAG1B": [Path], "missing_days": [date]}``,
        the paths in day order.

    Raises
    ------
    cmoffset.errors.OfflineError, cmoffset.errors.FetchError
        Hard failures (unreachable host, repeated corrupt downloads).
    """
    result, _missing = extract_event_inputs_detailed(cfg, satellite, days, dest_dir)
    return result


def extract_event_inputs_detailed(cfg: dict, satellite: str, days, dest_dir=None) -> tuple[dict, dict]:
    """:func:`extract_event_inputs` and which product is missing on which day.

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``).
    satellite : str
        ``C`` or ``D`` (case-insensitive).
    days : iterable of datetime.date or str
        The UTC days the event touches.
    dest_dir : str or Path, optional
        Where the members go; default None: :func:`level1_dir`.

    Returns
    -------
    dict
        As :func:`extract_event_inputs`.
    dict
        ``{product: [days without it]}`` (MAG1B included).

    Raises
    ------
    cmoffset.errors.OfflineError, cmoffset.errors.FetchError
        Hard failures (unreachable host, repeated corrupt downloads).
    """
    satellite = str(satellite).upper()
    days = sorted({_as_date(d) for d in days})
    dest_dir = Path(dest_dir) if dest_dir is not None else level1_dir(cfg, satellite)
    result: dict = {p: [] for p in PRODUCTS}
    missing: dict = {p: [] for p in PRODUCTS}

    def dest_of(day):
        return dest_dir / day.isoformat()

    tree = source_of(cfg) in ("local", "synthetic")
    needed = []
    for day in days:
        for level in LEVELS:
            req, opt = member_names(level, day, satellite)
            # Reuse needs the recorded identity to hold; a tree's archive is checked as well
            # (a regenerated simulated mission or an edited mirror invalidates its extracts).
            archive = local_path_for(cfg, level, day) if tree else None
            if tree and not archive.is_file():
                needed.append((level, day))
                continue
            if not all(member_reusable(dest_of(day) / n, archive) for n in req + opt):
                needed.append((level, day))
    archives = fetch_archives(cfg, needed)

    for day in days:
        for level in LEVELS:
            req, opt = member_names(level, day, satellite)
            got = archives.get((level, day))
            if got is None:  # everything already extracted
                files = {n: dest_of(day) / n for n in req + opt}
            elif isinstance(got, Exception):
                # no archive for the day: a previous extract is used only for a network
                # source whose cache lost the archive, and only when its identity holds
                files = ({} if tree else
                         {n: dest_of(day) / n for n in req + opt if member_reusable(dest_of(day) / n)})
            else:
                try:
                    files = _extract_or_refetch(cfg, got, level, day, req, opt, dest_of(day))
                except MissingDataError as exc:
                    log.warning("missing: %s", exc)
                    files = {n: dest_of(day) / n for n in req + opt if member_reusable(dest_of(day) / n, got)}
            for product, (lv, _need) in PRODUCTS.items():
                if lv != level:
                    continue
                name = product_filename(product, day, satellite)
                if name in files:
                    result[product].append(files[name])
                else:
                    missing[product].append(day)
    result["missing_days"] = sorted({d for p, (_lv, need) in PRODUCTS.items() if need for d in missing[p]})
    if result["missing_days"]:
        log.warning("satellite %s: no complete Level-1 data for %s",
                    satellite, ", ".join(d.isoformat() for d in result["missing_days"]))
    return result, missing
