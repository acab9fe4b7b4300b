"""The mission documents: the SOE (TN-01_SOE.txt) and the spacecraft-events log (TN-01a_SCE.txt).

Where each lives for each source is described in :mod:`cmoffset.sources`.
"""

from __future__ import annotations

import hashlib
import logging
from pathlib import Path, PurePosixPath
from urllib.parse import urlsplit

from cmoffset.errors import ConfigError, FetchError, MissingDataError
from cmoffset.sources.cache import _drop_cached, check_identity
from cmoffset.sources.http import download_to_cache, make_session
from cmoffset.sources.locations import DOCUMENTS, SOE_NAME
from cmoffset.sources.settings import data_root, fetch_settings, source_of, source_root
from cmoffset.sources.verify import verify_text

log = logging.getLogger(__name__)


def _is_url(text: str) -> bool:
    return text.startswith(("http://", "https://"))


def document_urls(cfg: dict, doc: str = "soe") -> list[str]:
    """Candidate URLs of a mission document for ``<doc>: auto`` and a network source, in order.

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``).
    doc : str, optional
        ``soe`` (TN-01_SOE.txt) or ``sce`` (TN-01a_SCE.txt, published beside it); default soe.

    Returns
    -------
    list of str
        ``podaac``: the PO.DAAC copy (``fetch.<doc>_podaac_url``), then the ISDC one; else the
        ISDC copy (``<fetch.isdc_url>/<fetch.<doc>_isdc_relpath>``) alone.
    """
    _document(doc)
    s = fetch_settings(cfg)
    isdc = f"{s['isdc_url']}/{s[f'{doc}_isdc_relpath']}"
    return [s[f"{doc}_podaac_url"], isdc] if source_of(cfg) == "podaac" else [isdc]


def soe_urls(cfg: dict) -> list[str]:
    """Candidate URLs of TN-01_SOE.txt for ``soe: auto`` and a network source, in order.

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``).

    Returns
    -------
    list of str
        As :func:`document_urls` for ``soe``.
    """
    return document_urls(cfg, "soe")


def _document(doc: str):
    if doc not in DOCUMENTS:
        raise ValueError(f"document {doc!r}: expected one of {', '.join(DOCUMENTS)}")
    return DOCUMENTS[doc]


def soe_cache_path(cfg: dict, url: str) -> Path:
    """Cache path of a downloaded mission document (SOE or SCE), keyed by its URL.

    ``<data_root>/raw/soe/<12 hex of sha256(url)>/<name>``, the name being the URL's last
    path component (default ``TN-01_SOE.txt``).

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``).
    url : str
        The document's URL.

    Returns
    -------
    Path
        The cache path (it need not exist).
    """
    key = hashlib.sha256(url.encode()).hexdigest()[:12]
    return data_root(cfg) / "raw" / "soe" / key / (PurePosixPath(urlsplit(url).path).name or SOE_NAME)


def fetch_soe(cfg: dict, refresh: bool = False, session=None) -> Path:
    """Path of the SOE file (TN-01_SOE.txt) that ``cfg["soe"]`` names, downloading it if needed.

    As :func:`fetch_document` for ``soe``.

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``) and ``soe``.
    refresh : bool, optional
        Download again even if cached; default False.
    session : requests.Session, optional
        A shared HTTP session; default None: one of its own, closed afterwards.

    Returns
    -------
    Path
        The SOE file.
    """
    return fetch_document(cfg, "soe", refresh, session)


def fetch_sce(cfg: dict, refresh: bool = False, session=None) -> Path:
    """Path of the spacecraft-events log (TN-01a_SCE.txt) that ``cfg["sce"]`` names, downloading it if needed.

    GRACE-FO's CoM calibration campaigns and the CoM change of each mass trim are written only
    in this file (free text), not in the SOE. As :func:`fetch_document` for ``sce``.

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``) and ``sce``.
    refresh : bool, optional
        Download again even if cached; default False.
    session : requests.Session, optional
        A shared HTTP session; default None: one of its own, closed afterwards.

    Returns
    -------
    Path
        The SCE file.
    """
    return fetch_document(cfg, "sce", refresh, session)


def fetch_document(cfg: dict, doc: str = "soe", refresh: bool = False, session=None) -> Path:
    """Path of a mission document (``soe`` or ``sce``) that ``cfg[doc]`` names, downloading it if needed.

    ``cfg[doc]`` may be a path, a URL or ``auto`` (the source's own copy, see the module doc).
    Downloads are cached in ``<data_root>/raw/`` and reused unless ``refresh``.

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``) and ``doc``.
    doc : str, optional
        ``soe`` or ``sce``; default soe.
    refresh : bool, optional
        Download again even if cached; default False.
    session : requests.Session, optional
        A shared HTTP session; default None: one of its own, closed afterwards.

    Returns
    -------
    Path
        The document (in the tree, at the configured path, or in the download cache).

    Raises
    ------
    cmoffset.errors.MissingDataError
        No such document in a local or synthetic tree.
    cmoffset.errors.ConfigError
        ``cfg[doc]`` is neither a file, a URL nor ``auto``.
    cmoffset.errors.FetchError
        Every copy failed.
    """
    name, what = _document(doc)
    spec = str(cfg.get(doc, "auto")).strip()
    src = source_of(cfg)
    if spec.lower() == "auto" and src in ("local", "synthetic"):
        path = source_root(cfg) / name
        if not path.is_file():
            raise MissingDataError(f"{path}: no {name} ({what}) in the {src} tree"
                                   + (" (run `make demo` or generate the simulated mission first)"
                                      if src == "synthetic" else ""))
        return path
    if spec.lower() != "auto" and not _is_url(spec):
        path = Path(spec)
        if not path.is_file():
            raise ConfigError(f"{doc}: {spec} is neither an existing file, a URL nor 'auto'")
        return path
    urls = [spec] if _is_url(spec) else document_urls(cfg, doc)
    settings = fetch_settings(cfg)
    own = session is None
    session = session or make_session()
    errors: list[FetchError] = []
    try:
        for url in urls:
            dest = soe_cache_path(cfg, url)
            if dest.is_file() and not refresh:
                if check_identity(dest) is not None:
                    return dest
                log.warning("%s: cached %s does not match its recorded sha256: fetching it again", dest, name)
                _drop_cached(dest)
            try:
                return download_to_cache(session, url, dest, settings, verify=verify_text)
            except FetchError as exc:
                errors.append(exc)
                if len(urls) > 1:
                    log.warning("%s from %s failed (%s)%s", name, url, exc,
                                ", trying the next copy" if url != urls[-1] else "")
    finally:
        if own:
            session.close()
    if len(errors) == 1:
        raise errors[0]
    last = errors[-1]
    raise type(last)("; ".join(str(e) for e in errors)) from last
