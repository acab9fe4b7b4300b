"""Daily archives: one made available (tree, cache or download), many at once on a thread pool."""

from __future__ import annotations

import logging
import threading
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from pathlib import Path

from tqdm import tqdm

from cmoffset.errors import FetchError, MissingDataError, OfflineError
from cmoffset.sources.cache import _drop_cached, check_identity
from cmoffset.sources.http import download_to_cache, make_session
from cmoffset.sources.locations import _as_date, cache_path_for, local_path_for, url_for
from cmoffset.sources.podaac import download_podaac, import_earthaccess, podaac_login
from cmoffset.sources.settings import fetch_settings, source_of
from cmoffset.sources.verify import CorruptFileError, verify_archive

log = logging.getLogger(__name__)


def ensure_archive(cfg: dict, level: str, day, session=None, cancel=None, earthaccess=None) -> Path:
    """Path of the daily archive of ``level`` for ``day``, downloading it if needed.

    ``local``/``synthetic``: the file in the tree (``MissingDataError`` if absent). ``isdc``
    and ``podaac``: the cached copy when it matches its recorded identity (verified as an
    archive too if ``fetch.verify_cached``), else a fresh download into the cache.

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``).
    level : str
        ``1A`` or ``1B``.
    day : datetime.date or str
        The UTC day (a ``YYYY-MM-DD`` string is accepted).
    session, cancel, earthaccess : optional
        A shared HTTP session (default: a session of its own, closed afterwards), a cancel
        event and the earthaccess module (PO.DAAC; default: imported here).

    Returns
    -------
    Path
        The archive (in the tree, or in the download cache).

    Raises
    ------
    cmoffset.errors.MissingDataError
        No archive for that day.
    cmoffset.errors.OfflineError, cmoffset.errors.FetchError
        As :func:`download_to_cache`.
    """
    src = source_of(cfg)
    day = _as_date(day)
    if src in ("local", "synthetic"):
        path = local_path_for(cfg, level, day)
        if not path.is_file():
            raise MissingDataError(f"{path}: no {level} archive for {day} in the {src} tree")
        return path
    settings = fetch_settings(cfg)
    dest = cache_path_for(cfg, level, day)
    if dest.is_file():
        if check_identity(dest) is None:
            log.warning("%s: cached archive does not match its recorded size and sha256 "
                        "(changed or never completed): fetching it again", dest)
            _drop_cached(dest)
        elif not settings["verify_cached"]:
            return dest
        else:
            try:
                verify_archive(dest)
                return dest
            except CorruptFileError as exc:
                log.warning("cached archive is corrupt, fetching it again: %s", exc)
                _drop_cached(dest)
    if src == "podaac":
        return download_podaac(earthaccess or import_earthaccess(), settings, level, day, dest)
    own = session is None
    session = session or make_session()
    try:
        return download_to_cache(session, url_for(cfg, level, day), dest, settings, cancel=cancel)
    finally:
        if own:
            session.close()


def fetch_archives(cfg: dict, items) -> dict:
    """Make many daily archives available, with at most ``fetch.workers`` downloads at once.

    A missing day does not stop the others. Any other failure is raised after the pool is
    stopped; if the host is unreachable, the first ``OfflineError`` stops every download and
    is the one error raised. For PO.DAAC the Earthdata login is done once, first.

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``).
    items : iterable of (str, datetime.date)
        (level, day) pairs (duplicates are fetched once; days may be ISO strings).

    Returns
    -------
    dict
        ``{(level, day): Path or MissingDataError}``.

    Raises
    ------
    cmoffset.errors.OfflineError, cmoffset.errors.FetchError
        The host is unreachable, or a download failed for good.
    """
    items = list(dict.fromkeys((lv, _as_date(d)) for lv, d in items))
    src = source_of(cfg)
    results: dict = {}
    if not items:
        return results
    if src in ("local", "synthetic"):
        for lv, d in items:
            try:
                results[(lv, d)] = ensure_archive(cfg, lv, d)
            except MissingDataError as exc:
                results[(lv, d)] = exc
        return results
    settings = fetch_settings(cfg)
    ea = None
    if src == "podaac":
        ea = import_earthaccess()
        podaac_login(ea)
    cancel = threading.Event()
    local = threading.local()
    sessions: list = []
    lock = threading.Lock()

    def session():
        if not hasattr(local, "s"):
            local.s = make_session()
            with lock:
                sessions.append(local.s)
        return local.s

    def one(item):
        if cancel.is_set():
            raise FetchError(f"{item}: cancelled")
        return ensure_archive(cfg, *item, session=session(), cancel=cancel, earthaccess=ea)

    failure = None
    bar = tqdm(total=len(items), unit="file", desc=f"{src} archives", disable=not settings["progress"])
    try:
        with ThreadPoolExecutor(max_workers=min(settings["workers"], len(items))) as pool:
            futures = {pool.submit(one, it): it for it in items}
            pending = set(futures)
            while pending:
                done, pending = wait(pending, return_when=FIRST_EXCEPTION)
                for fut in done:
                    bar.update(1)
                    if fut.cancelled():
                        continue
                    exc = fut.exception()
                    if exc is None:
                        results[futures[fut]] = fut.result()
                    elif isinstance(exc, MissingDataError):
                        log.warning("missing: %s", exc)
                        results[futures[fut]] = exc
                    elif isinstance(exc, OfflineError):
                        failure = exc if not isinstance(failure, OfflineError) else failure
                        cancel.set()
                    elif failure is None:
                        failure = exc
                        cancel.set()
                if cancel.is_set():
                    for fut in pending:
                        fut.cancel()
    finally:
        bar.close()
        for s in sessions:
            s.close()
    if failure is not None:
        raise failure
    return results
