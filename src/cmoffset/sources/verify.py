"""Verification of downloaded and cached files: a complete .tgz archive, a text document.

:class:`CorruptFileError` is what every check raises.
"""

from __future__ import annotations

import gzip
import tarfile
import zlib
from pathlib import Path

from cmoffset.errors import FetchError
from cmoffset.sources.locations import SCE_NAME, SOE_NAME

_CHUNK = 1 << 16


class CorruptFileError(FetchError):
    """A downloaded or cached file is not what it should be (bad gzip/tar, HTML page, empty)."""


def verify_archive(path) -> list[str]:
    """Check that ``path`` is a complete gzip-compressed tar archive; return its member names.

    Reads every byte: the gzip CRC-32 and length trailer are checked at the end of the
    stream and every member's data is read, so a truncated or corrupt file cannot pass.
    Raises ``CorruptFileError`` naming the file and what is wrong.

    Parameters
    ----------
    path : str or Path
        The archive.

    Returns
    -------
    list of str
        The member names (directories included), in archive order.

    Raises
    ------
    CorruptFileError
        Not a complete gzip-compressed tar archive (or an HTML page, or empty).
    """
    path = Path(path)
    try:
        with gzip.open(path, "rb") as gz:
            with tarfile.open(fileobj=gz, mode="r:") as tf:
                names = []
                for member in tf:
                    if member.isfile():
                        fh = tf.extractfile(member)
                        while fh.read(_CHUNK):
                            pass
                    names.append(member.name)
            while gz.read(_CHUNK):  # the rest of the gzip stream: CRC and length trailer
                pass
    except (OSError, EOFError, tarfile.TarError, zlib.error) as exc:
        raise CorruptFileError(f"{path}: not a readable .tgz archive ({type(exc).__name__}: {exc}) "
                               f"(expected a gzip-compressed tar of daily Level-1 files)") from exc
    if not names:
        raise CorruptFileError(f"{path}: empty archive (expected daily Level-1 files)")
    return names


def verify_text(path) -> None:
    """Check that a downloaded text file (the SOE, the SCE) is non-empty text, not an HTML error page.

    Only the first 4096 bytes are inspected.

    Parameters
    ----------
    path : str or Path
        The downloaded file.

    Raises
    ------
    CorruptFileError
        Empty, not text (a NUL byte), or an HTML page.
    """
    path = Path(path)
    head = path.read_bytes()[:4096]
    if not head.strip():
        raise CorruptFileError(f"{path}: empty file (expected the text of {SOE_NAME} or {SCE_NAME})")
    low = head.lstrip().lower()
    if low.startswith(b"<!doctype html") or low.startswith(b"<html") or b"\x00" in head:
        raise CorruptFileError(f"{path}: an HTML page or binary data (expected the text of {SOE_NAME} "
                               f"or {SCE_NAME})")
