"""Recorded identities of cached files: the ``<file>.id.json`` sidecar (size, sha256) and its check."""

from __future__ import annotations

import json
from pathlib import Path


def identity_path(path) -> Path:
    """The sidecar ``<file>.id.json`` that records a cached file's identity.

    Parameters
    ----------
    path : str or Path
        The cached file.

    Returns
    -------
    Path
        ``<path>.id.json``, beside it.
    """
    path = Path(path)
    return path.with_name(path.name + ".id.json")


def record_identity(path, **extra) -> dict:
    """Hash a cached file and write its identity sidecar (size, sha256, ``extra``) atomically.

    Parameters
    ----------
    path : str or Path
        The cached file.
    **extra
        Further fields (e.g. ``url``).

    Returns
    -------
    dict
        ``{name, size, sha256, **extra}`` (:func:`cmoffset.steps.provenance.file_identity`), as
        written to :func:`identity_path`.
    """
    from cmoffset.atomic import write_json_atomic as _write
    from cmoffset.identity import file_identity

    ident = {**file_identity(path), **extra}
    _write(identity_path(path), ident)
    return ident


def recorded_identity(path) -> dict | None:
    """The identity recorded beside a cached file, or None when there is none (or unreadable).

    Parameters
    ----------
    path : str or Path
        The cached file.

    Returns
    -------
    dict or None
        The parsed sidecar (:func:`identity_path`), or None.
    """
    try:
        return json.loads(identity_path(path).read_text())
    except (OSError, ValueError):
        return None


def check_identity(path, expected: dict | None = None) -> dict | None:
    """The file's identity if its bytes match ``expected`` (default: its sidecar), else None.

    Size is compared first (cheap), then the sha256 of the bytes: one changed byte is caught.

    Parameters
    ----------
    path : str or Path
        The file.
    expected : dict, optional
        ``{"size", "sha256", ...}``; default: the identity recorded beside the file.

    Returns
    -------
    dict or None
        The identity (``expected``), or None when the file is absent, has no recorded
        identity or differs.
    """
    from cmoffset.identity import sha256_file

    path = Path(path)
    expected = expected if expected is not None else recorded_identity(path)
    if expected is None or not path.is_file():
        return None
    if path.stat().st_size != expected.get("size") or sha256_file(path) != expected.get("sha256"):
        return None
    return expected


def _drop_cached(path: Path) -> None:
    """Remove a cached file and its identity sidecar (either may be absent)."""
    _remove(path)
    _remove(identity_path(path))

def _remove(path: Path) -> None:
    """Remove a file if it is there."""
    try:
        path.unlink()
    except FileNotFoundError:
        pass
