"""Extraction of the named members of one daily archive, atomic and idempotent, each with its identity."""

from __future__ import annotations

import hashlib
import logging
import tarfile
import zlib
from pathlib import Path, PurePosixPath

from cmoffset.errors import FetchError, MissingDataError
from cmoffset.sources.cache import check_identity, identity_path
from cmoffset.sources.verify import _CHUNK, CorruptFileError

log = logging.getLogger(__name__)


def _write_atomic_from(fileobj, dest: Path) -> str:
    """Copy a file object to ``dest`` atomically; returns the sha256 of the bytes written."""
    from cmoffset.atomic import write_bytes_atomic

    h = hashlib.sha256()

    def chunks():
        while chunk := fileobj.read(_CHUNK):
            h.update(chunk)
            yield chunk

    write_bytes_atomic(dest, chunks())
    return h.hexdigest()


def _archive_stamp(tgz: Path) -> dict:
    st = Path(tgz).stat()
    return {"archive": str(Path(tgz).resolve()), "archive_size": st.st_size, "archive_mtime_ns": st.st_mtime_ns}


def member_reusable(dest, archive=None) -> bool:
    """Whether an extracted member may be used again.

    Its bytes match its recorded size and sha256 and, when ``archive`` is given, it was
    extracted from that very archive file (path, size, mtime).

    Parameters
    ----------
    dest : str or Path
        The extracted member.
    archive : str or Path, optional
        The archive it should come from; default None: not checked.

    Returns
    -------
    bool
        True if the member can be used as it is.
    """
    ident = check_identity(dest)
    if ident is None:
        return False
    if archive is None:
        return True
    stamp = _archive_stamp(archive)
    return all(ident.get(k) == v for k, v in stamp.items())


def extract_members_needed(tgz, required, dest_dir, optional=()) -> dict[str, Path]:
    """Extract only the named members of a daily archive into ``dest_dir`` (atomic, idempotent).

    A member already extracted is used again only when its bytes still match the identity
    recorded at extraction (size, sha256) and it came from this archive file
    (`member_reusable`); otherwise it is extracted anew. Each extracted member gets an
    identity sidecar (:func:`identity_path`). Members are matched by file name (archives hold
    them at top level; a leading ``./`` is tolerated). macOS AppleDouble entries (``._*``) are
    never matched and ``.rpt`` reports (one beside every ``.txt`` in the real archives) never
    extracted into the data directory (:func:`cmoffset.io.header.is_data_member`).

    Parameters
    ----------
    tgz : str or Path
        The daily archive (``gracefo_1A_YYYY-MM-DD_RL04.ascii.noLRI.tgz`` or its 1B
        counterpart).
    required : iterable of str
        File names of the members that must be there (e.g. ``ACC1A_2018-06-06_C_04.txt``).
    dest_dir : str or Path
        Directory of the extracted files (created if missing).
    optional : iterable of str, optional
        File names of members used when present (e.g. MAG1B); default none.

    Returns
    -------
    paths : dict
        Member name -> path of the extracted file; optional members that are absent are
        left out.

    Raises
    ------
    MissingDataError
        If a required member is not in the archive.
    CorruptFileError
        If the archive's bytes cannot be read as a .tgz (bad gzip, truncated, bad tar).
    cmoffset.errors.FetchError
        On an operating-system error while extracting (disk full, permissions): the archive
        is not blamed, so the caller does not drop a good cached download.
    """
    tgz, dest_dir = Path(tgz), Path(dest_dir)
    from cmoffset.io.header import is_data_member

    wanted = list(required) + [n for n in optional if n not in required]
    refused = [n for n in wanted if not is_data_member(n)]
    if refused:
        raise MissingDataError(f"{tgz}: {', '.join(refused)} are not Level-1 data members (a .rpt "
                               "is a processing report, a ._* entry macOS AppleDouble metadata)")
    out = {n: dest_dir / n for n in wanted if member_reusable(dest_dir / n, tgz)}
    todo = [n for n in wanted if n not in out]
    if not todo:
        return out
    for n in todo:
        if (dest_dir / n).exists():
            log.warning("%s: does not match the identity recorded at extraction (or comes from "
                        "another archive): extracting it again from %s", dest_dir / n, tgz)
    stamp = _archive_stamp(tgz)
    try:
        with tarfile.open(tgz, "r:gz") as tf:
            members = {}
            for m in tf.getmembers():
                if m.isfile() and is_data_member(m.name):
                    members.setdefault(PurePosixPath(m.name).name, m)
            absent = [n for n in todo if n in required and n not in members]
            if absent:
                raise MissingDataError(f"{tgz}: no member {', '.join(absent)} "
                                       f"(the archive holds {', '.join(sorted(members)) or 'no files'})")
            dest_dir.mkdir(parents=True, exist_ok=True)
            for n in todo:
                if n in members:
                    sha = _write_atomic_from(tf.extractfile(members[n]), dest_dir / n)
                    from cmoffset.atomic import write_json_atomic as _write

                    _write(identity_path(dest_dir / n), {"name": n, "size": (dest_dir / n).stat().st_size,
                                                         "sha256": sha, "member_of": PurePosixPath(tgz.name).name,
                                                         **stamp})
                    out[n] = dest_dir / n
    except OSError as exc:
        if exc.errno is not None:
            # an operating-system error (disk full, permissions, a vanished file) says nothing
            # about the archive's bytes: never treated as corrupt, so a good cache is not dropped
            raise FetchError(f"{tgz}: cannot extract {', '.join(todo)} into {dest_dir} "
                             f"({type(exc).__name__}: {exc})") from exc
        raise CorruptFileError(f"{tgz}: cannot extract {', '.join(todo)} ({type(exc).__name__}: {exc}) "
                               f"(expected a readable .tgz)") from exc
    except (EOFError, tarfile.TarError, zlib.error) as exc:
        raise CorruptFileError(f"{tgz}: cannot extract {', '.join(todo)} ({type(exc).__name__}: {exc}) "
                               f"(expected a readable .tgz)") from exc
    return out
