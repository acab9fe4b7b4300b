"""What a run would fetch, without fetching it: per daily archive, whether it is at hand and its size.

For the tree sources (``local``, ``synthetic``) an archive is in the tree or missing from it
(its day then lacks data). For the network sources it is ``extracted`` (the members an event
reads are already extracted, their identities hold: no archive is needed), ``cached`` (in the
download cache, its identity holds) or ``to fetch``; the size of one to fetch comes from the
source's answer to a HEAD request (its ``Content-Length``: ``listing``), and where the source does
not answer (offline, PO.DAAC, a server without the header) from :data:`ARCHIVE_BYTES_ESTIMATE`
(``estimate``), always labelled as such. No archive is downloaded.
"""

from __future__ import annotations

import gzip
import logging
import re
import tarfile
from pathlib import PurePosixPath

from cmoffset.io import archive_relpath
from cmoffset.sources.cache import check_identity
from cmoffset.sources.extract import member_reusable
from cmoffset.sources.locations import LEVELS, _as_date, cache_path_for, local_path_for, member_names, url_for
from cmoffset.sources.settings import fetch_settings, level1_dir, source_of

log = logging.getLogger(__name__)

#: bytes of one daily archive (both satellites), estimated from the real archives of 2023-06-01
#: (../shared/real: every member keeps its real header, whose num_records is the full day's, and its
#: first rows): each member's bytes per row times its num_records, times the gzip ratio of its rows
#: (:func:`archive_size_estimate`): Level-1A 429 MB (1805 MB of text), Level-1B 158 MB (706 MB)
ARCHIVE_BYTES_ESTIMATE = {"1A": 429e6, "1B": 158e6}
#: the states of an archive in a plan
STATES = ("in the tree", "missing from the tree", "extracted", "cached", "to fetch", "not at the source")


def archive_size_estimate(tgz) -> dict:
    """The full size of a daily archive from a re-pack that kept each member's header and first rows.

    Each member ``.txt``: its rows' mean length times the header's ``num_records`` (the full day's),
    compressed at the gzip ratio (level 6, gzip's and tar's default) of those rows; headers and
    members without rows at their own compressed size.

    Parameters
    ----------
    tgz : str or Path
        The archive (e.g. ``gracefo_1A_2023-06-01_RL04.ascii.noLRI.tgz`` of ../shared/real).

    Returns
    -------
    dict
        ``text_bytes`` (the members' full text), ``gzip_bytes`` (the estimate of the archive),
        ``n_members``.
    """
    text = comp = 0.0
    n = 0
    with tarfile.open(tgz, "r:*") as tar:
        for m in tar.getmembers():
            base = PurePosixPath(m.name).name
            if not m.isfile() or base.startswith("._") or not base.endswith(".txt"):
                continue
            raw = tar.extractfile(m).read().decode("utf-8", errors="replace")
            n += 1
            head, sep, body = raw.partition("# End of YAML header")
            rows = [ln for ln in body.splitlines() if ln.strip()] if sep else []
            match = re.search(r"num_records:\s*(\d+)", head)
            if not rows or not match:
                text += len(raw)
                comp += len(gzip.compress(raw.encode(), compresslevel=6))
                continue
            block = ("\n".join(rows) + "\n").encode()
            full = len(block) / len(rows) * int(match.group(1))
            text += len(head) + full
            ratio = len(gzip.compress(block, compresslevel=6)) / len(block)
            comp += len(gzip.compress(head.encode(), compresslevel=6)) + full * ratio
    return {"text_bytes": text, "gzip_bytes": comp, "n_members": n}


def archive_states(cfg: dict, satellite: str, days) -> list[dict]:
    """Per UTC day and level (1A, 1B): the archive an event of ``satellite`` needs and what is at hand.

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``).
    satellite : str
        ``C`` or ``D``.
    days : iterable of datetime.date or str
        The event's UTC days.

    Returns
    -------
    list of dict
        ``day`` (ISO), ``level``, ``archive`` (its path in the archive tree), ``state`` (one of
        :data:`STATES`), ``bytes`` (the file's size where at hand; None for one to fetch: see
        :func:`sizes_to_fetch`), ``size_from`` (``file``, or "" while unknown).
    """
    src = source_of(cfg)
    tree = src in ("local", "synthetic")
    out = []
    for day in sorted({_as_date(d) for d in days}):
        for level in LEVELS:
            row = {"day": day.isoformat(), "level": level, "archive": archive_relpath(level, day),
                   "state": "", "bytes": None, "size_from": ""}
            if tree:
                path = local_path_for(cfg, level, day)
                if path.is_file():
                    row.update(state="in the tree", bytes=path.stat().st_size, size_from="file")
                else:
                    row.update(state="missing from the tree", bytes=0)
                out.append(row)
                continue
            req, opt = member_names(level, day, satellite)
            dest = level1_dir(cfg, satellite) / day.isoformat()
            cached = cache_path_for(cfg, level, day)
            if all(member_reusable(dest / n) for n in req + opt):
                row.update(state="extracted", bytes=0)
            elif cached.is_file() and check_identity(cached) is not None:
                row.update(state="cached", bytes=cached.stat().st_size, size_from="file")
            else:
                row.update(state="to fetch")
            out.append(row)
    return out


def sizes_to_fetch(cfg: dict, rows: list[dict], session=None) -> str:
    """Fill in the size of every archive ``to fetch``: the source's answer, else the estimate.

    ``isdc``: a HEAD request per archive (its ``Content-Length``; 404 or 410: ``not at the
    source``, the day will lack data). After the first connection failure no other request is
    made. ``podaac``: the estimate (PO.DAAC's granule sizes need a login). Nothing is downloaded.

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``fetch``).
    rows : list of dict
        :func:`archive_states` rows (changed in place: ``bytes``, ``size_from``, ``state``).
    session : requests.Session, optional
        An HTTP session (default: one of its own, closed afterwards).

    Returns
    -------
    str
        How the sizes were found, for the plan's last lines ("" when nothing is to fetch).
    """
    todo = [r for r in rows if r["state"] == "to fetch"]
    if not todo:
        return ""
    src = source_of(cfg)
    note = ""
    if src == "isdc":
        from cmoffset.sources.http import make_session, remote_size

        own = session is None
        session = session or make_session()
        timeout = min(float(fetch_settings(cfg)["timeout_s"]), 10.0)
        try:
            for r in todo:
                answer = remote_size(session, url_for(cfg, r["level"], r["day"]), timeout)
                if answer["status"] == "unreachable":
                    note = f"the source did not answer ({answer['reason']}): sizes estimated"
                    break
                if answer["status"] == "missing":
                    r.update(state="not at the source", bytes=0, size_from=f"HTTP {answer['code']}")
                elif answer["bytes"] is not None:
                    r.update(bytes=answer["bytes"], size_from="listing")
        finally:
            if own:
                session.close()
    else:
        note = "PO.DAAC's granule sizes need an Earthdata login: sizes estimated"
    for r in todo:
        if r["state"] == "to fetch" and r["bytes"] is None:
            r.update(bytes=int(ARCHIVE_BYTES_ESTIMATE[r["level"]]), size_from="estimate")
    n_est = sum(r["size_from"] == "estimate" for r in todo)
    if n_est and not note:
        note = "the source gave no size for some archives: those estimated"
    if n_est:
        note += (f" ({n_est} archive{'s' if n_est != 1 else ''} at {ARCHIVE_BYTES_ESTIMATE['1A'] / 1e6:.0f} MB a "
                 f"Level-1A and {ARCHIVE_BYTES_ESTIMATE['1B'] / 1e6:.0f} MB a Level-1B day, from the real "
                 "2023-06-01 archives)")
    return note


def human_bytes(n) -> str:
    """A byte count for people: ``0 B``, ``512 kB``, ``431.2 MB``, ``12.4 GB`` (powers of 1000).

    Parameters
    ----------
    n : int or float

    Returns
    -------
    str
    """
    n = float(n or 0)
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n:.0f} B"
