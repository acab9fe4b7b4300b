"""File identities: what a file's bytes are (name, size, sha256), wherever it lies, and the check
that the Level-1 files an event's ``inputs.json`` lists are still those its fetch step recorded."""

from __future__ import annotations

import hashlib
from pathlib import Path

_CHUNK = 1 << 20


def sha256_file(path) -> str:
    """sha256 (hex) of a file's bytes, read in 1 MiB chunks.

    Parameters
    ----------
    path : str or path-like
        The file.

    Returns
    -------
    hexdigest : str
        64 hexadecimal characters.
    """
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def file_identity(path) -> dict:
    """``{"name", "size", "sha256"}`` of a file: what its bytes are, wherever it lies.

    Parameters
    ----------
    path : str or path-like
        The file.

    Returns
    -------
    identity : dict
        ``name`` (the file name, no directory), ``size`` (bytes) and ``sha256`` (hex).
    """
    p = Path(path)
    return {"name": p.name, "size": p.stat().st_size, "sha256": sha256_file(p)}


def verified_inputs(inputs: dict, product: str) -> list[str]:
    """The files of ``product`` an event's ``inputs.json`` lists, each checked.

    Each file's size and sha256 are compared with the identity the fetch step recorded. A
    file that changed since is an error naming it: the fetch step extracts it again when
    rerun (``--forcerun fetch_event``).

    Parameters
    ----------
    inputs : dict
        The event's ``inputs.json``: ``files`` (product -> list of paths) and
        ``identities`` (product -> list of `file_identity` dicts, in the same order).
    product : str
        The Level-1 product, e.g. "ACC1A" or "SCA1B".

    Returns
    -------
    files : list of str
        The product's paths, in the order of ``inputs.json`` (empty if none are listed).

    Raises
    ------
    Level1ChangedError
        If the identities are missing or do not match the files in number, a file is
        missing, or its size or sha256 differs from the recorded one.
    """
    from cmoffset.errors import Level1ChangedError

    files = inputs.get("files", {}).get(product, [])
    idents = inputs.get("identities", {}).get(product)
    if idents is None or len(idents) != len(files):
        raise Level1ChangedError(f"{product}: no recorded identity for {len(files)} file(s) in the "
                                 "event's inputs.json (written by an older fetch step: rerun it)")
    for path, ident in zip(files, idents):
        p = Path(path)
        if not p.is_file():
            raise Level1ChangedError(f"{path}: missing (recorded at fetch: sha256 {ident and ident.get('sha256')}); "
                                     "rerun the fetch step (snakemake --forcerun fetch_event)")
        if ident is None or p.stat().st_size != ident.get("size") or sha256_file(p) != ident.get("sha256"):
            raise Level1ChangedError(f"{path}: bytes differ from those recorded at fetch "
                                     f"(size {ident and ident.get('size')}, sha256 {ident and ident.get('sha256')}); "
                                     "rerun the fetch step (snakemake --forcerun fetch_event), which extracts it again")
    return list(files)
