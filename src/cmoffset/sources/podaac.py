"""PO.DAAC granules through the optional package ``earthaccess`` (imported only when used)."""

from __future__ import annotations

import logging
import os
import tempfile
from pathlib import Path, PurePosixPath

from cmoffset.errors import FetchError, MissingDataError
from cmoffset.io import archive_relpath
from cmoffset.sources.cache import record_identity
from cmoffset.sources.locations import _as_date
from cmoffset.sources.verify import verify_archive

log = logging.getLogger(__name__)


def import_earthaccess():
    """Import the optional ``earthaccess`` package or say clearly how to install it.

    Returns
    -------
    module
        ``earthaccess``.

    Raises
    ------
    cmoffset.errors.FetchError
        The package is not installed (the message says how to install it).
    """
    try:
        import earthaccess  # noqa: PLC0415 (optional dependency, imported on use)
    except ImportError as exc:
        raise FetchError(
            "source: podaac needs the optional package 'earthaccess', which is not installed: "
            "pip install earthaccess  (or from the repository: pip install -e .[podaac]); an "
            "Earthdata login (~/.netrc or EARTHDATA_USERNAME/EARTHDATA_PASSWORD) is also needed. "
            "source: isdc serves the same archives anonymously.") from exc
    return earthaccess


def podaac_login(earthaccess):
    """Log in to Earthdata without prompting (environment, then ~/.netrc).

    Parameters
    ----------
    earthaccess : module
        The ``earthaccess`` package (:func:`import_earthaccess`).

    Returns
    -------
    object
        The Earthdata authentication.

    Raises
    ------
    cmoffset.errors.FetchError
        No credentials in the environment or ~/.netrc, or the login failed.
    """
    for strategy in ("environment", "netrc"):
        try:
            auth = earthaccess.login(strategy=strategy)
        except Exception as exc:  # earthaccess raises various errors per strategy
            log.debug("earthaccess login strategy %s failed: %s", strategy, exc)
            continue
        if auth is not None and getattr(auth, "authenticated", False):
            return auth
    raise FetchError("source: podaac: Earthdata login failed: set EARTHDATA_USERNAME and "
                     "EARTHDATA_PASSWORD or add 'machine urs.earthdata.nasa.gov' to ~/.netrc")


def download_podaac(earthaccess, settings: dict, level: str, day, dest) -> Path:
    """Find the PO.DAAC granule of ``level`` for ``day`` and download it atomically to ``dest``.

    The granule is downloaded into a temporary directory beside ``dest``, verified
    (:func:`verify_archive`) and moved into place; its identity is recorded beside it.

    Parameters
    ----------
    earthaccess : module
        The ``earthaccess`` package, logged in (:func:`podaac_login`).
    settings : dict
        :func:`fetch_settings` (``podaac_short_names``).
    level : str
        ``1A`` or ``1B``.
    day : datetime.date or str
        The UTC day (a ``YYYY-MM-DD`` string is accepted).
    dest : str or Path
        The cache path.

    Returns
    -------
    Path
        ``dest``.

    Raises
    ------
    cmoffset.errors.MissingDataError
        No granule for that day.
    cmoffset.errors.FetchError
        The search or the download failed.
    CorruptFileError
        The delivered file is not a complete archive.
    """
    day, dest = _as_date(day), Path(dest)
    short_name = settings["podaac_short_names"][f"L{level}"]
    want = PurePosixPath(archive_relpath(level, day)).name
    try:
        granules = earthaccess.search_data(short_name=short_name,
                                           temporal=(f"{day}T00:00:00Z", f"{day}T23:59:59Z"))
    except Exception as exc:
        raise FetchError(f"PO.DAAC search of {short_name} for {day} failed: {exc}") from exc
    hits = [g for g in granules if any(str(link).endswith(want) for link in g.data_links())]
    if not hits:
        raise MissingDataError(f"PO.DAAC {short_name}: no granule {want} for {day}")
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=dest.parent, prefix=".podaac-") as tmp:
        try:
            earthaccess.download(hits[:1], local_path=tmp)
        except Exception as exc:
            raise FetchError(f"PO.DAAC download of {want} failed: {exc}") from exc
        got = Path(tmp) / want
        if not got.exists():
            raise FetchError(f"PO.DAAC download of {want}: file not delivered into {tmp}")
        verify_archive(got)
        os.replace(got, dest)
    record_identity(dest, granule=want, short_name=short_name)
    return dest
