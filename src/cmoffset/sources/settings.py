"""The sources' configuration: the ``fetch:`` section, the source, its roots and its identity.

The sources themselves are described in :mod:`cmoffset.sources`.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from cmoffset.config import schema_defaults, with_defaults
from cmoffset.errors import ConfigError

SOURCES = ("isdc", "podaac", "local", "synthetic")


def fetch_settings(cfg: dict) -> dict:
    """The ``fetch:`` section of the config with defaults filled in and values typed.

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``).

    Returns
    -------
    dict
        retries, backoff_s, timeout_s, workers, progress, verify_cached, URLs.

    Raises
    ------
    cmoffset.errors.ConfigError
        A value of the wrong type or range.
    """
    f = with_defaults(cfg, "fetch")           # the defaults live in the config schema only
    out = {
        "isdc_url": str(f["isdc_url"]).rstrip("/"),
        "podaac_short_names": dict(f["podaac_short_names"] or schema_defaults("fetch")["podaac_short_names"]),
        "soe_isdc_relpath": str(f["soe_isdc_relpath"]).strip("/"),
        "soe_podaac_url": str(f["soe_podaac_url"]),
        "sce_isdc_relpath": str(f["sce_isdc_relpath"]).strip("/"),
        "sce_podaac_url": str(f["sce_podaac_url"]),
        "retries": int(f["retries"]),
        "backoff_s": float(f["backoff_s"]),
        "timeout_s": float(f["timeout_s"]),
        "workers": int(f["workers"]),
        "verify_cached": bool(f["verify_cached"]),
        "progress": bool(f["progress"]),
    }
    if out["retries"] < 1:
        raise ConfigError(f"fetch.retries: {out['retries']} (expected an integer >= 1)")
    if out["workers"] < 1:
        raise ConfigError(f"fetch.workers: {out['workers']} (expected an integer >= 1)")
    if out["backoff_s"] < 0 or out["timeout_s"] <= 0:
        raise ConfigError("fetch.backoff_s must be >= 0 and fetch.timeout_s > 0")
    return out


def source_of(cfg: dict) -> str:
    """The configured source, checked against the known ones.

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``).

    Returns
    -------
    str
        One of :data:`SOURCES`.

    Raises
    ------
    cmoffset.errors.ConfigError
        An unknown source.
    """
    src = str(cfg.get("source", "isdc")).strip().lower()
    if src not in SOURCES:
        raise ConfigError(f"source: '{cfg.get('source')}' (expected one of {', '.join(SOURCES)})")
    return src


def data_root(cfg: dict) -> Path:
    """``<data_root>`` (raw cache, synthetic mission, extracted Level-1 files).

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``).

    Returns
    -------
    Path
        ``cfg["data_root"]``, default ``data`` (relative to the working directory).
    """
    return Path(cfg.get("data_root", "data"))


def source_root(cfg: dict) -> Path:
    """Root of the archive tree for the tree-based sources (``local``, ``synthetic``).

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``).

    Returns
    -------
    Path
        ``<data_root>/synthetic`` for ``synthetic``, ``local_root`` for ``local``.

    Raises
    ------
    cmoffset.errors.ConfigError
        A network source (it has no tree), ``local_root`` not set, or an unknown source.
    """
    src = source_of(cfg)
    if src == "synthetic":
        return data_root(cfg) / "synthetic"
    if src == "local":
        if not cfg.get("local_root"):
            raise ConfigError("local_root: not set (expected the path of a mirror of the archive tree)")
        return Path(cfg["local_root"])
    raise ConfigError(f"source: {src} has no local archive tree (only local and synthetic do)")


def source_identity(cfg: dict) -> dict:
    """Where the bytes come from: ``{"source", "location", "tag"}``.

    ``location`` is the absolute root of a local/synthetic tree, the ISDC base URL, or the
    PO.DAAC collections; ``tag`` (``<source>-<12 hex of sha256(location)>``) keys every cache
    (raw archives, extracted Level-1 files), so that bytes of one source are never served
    for another: switching ``source`` or ``local_root`` in one checkout uses fresh caches.

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``local_root``, ``data_root``, ``fetch``).

    Returns
    -------
    dict
        ``{"source", "location", "tag"}``.

    Raises
    ------
    cmoffset.errors.ConfigError
        An unknown source.
    """
    src = source_of(cfg)
    if src in ("local", "synthetic"):
        location = str(source_root(cfg).resolve())
    elif src == "isdc":
        location = fetch_settings(cfg)["isdc_url"]
    else:
        names = fetch_settings(cfg)["podaac_short_names"]
        location = "podaac:" + ",".join(f"{k}={names[k]}" for k in sorted(names))
    tag = f"{src}-{hashlib.sha256(location.encode()).hexdigest()[:12]}"
    return {"source": src, "location": location, "tag": tag}


def level1_dir(cfg: dict, satellite: str) -> Path:
    """Default destination of extracted members: ``<data_root>/level1/<source tag>/<sat>``.

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``).
    satellite : str
        ``C`` or ``D``.

    Returns
    -------
    Path
        The directory (not created here); the source tag is that of :func:`source_identity`.
    """
    return data_root(cfg) / "level1" / source_identity(cfg)["tag"] / satellite
