"""Data sources, the raw-archive cache and the extraction of the Level-1 members an event needs.

Sources (``config.yaml: source``, docs/formats.md):

``isdc``
    GFZ ISDC over anonymous HTTPS, ``fetch.isdc_url`` (https://isdc-data.gfz.de/grace-fo) plus
    ``Level-1A/JPL/INSTRUMENT/RL04/YYYY/gracefo_1A_YYYY-MM-DD_RL04.ascii.noLRI.tgz`` (and the
    same for ``1B``). Archives are cached under ``<data_root>/raw/`` in the same tree.
``podaac``
    PO.DAAC granules of ``fetch.podaac_short_names`` (Earthdata login) through the optional
    package ``earthaccess`` (``pip install earthaccess`` or ``pip install -e .[podaac]``),
    imported only when this source is used. Cached in the same ``<data_root>/raw/`` tree.
``local``
    An existing mirror of the archive tree at ``local_root``; archives are read in place.
``synthetic``
    Exactly the ``local`` code path with the root ``<data_root>/synthetic`` (written by
    ``cmoffset.simulate.generate_mission``).

The download path (``download_to_cache``) streams to a unique ``*.part`` file beside the
target, checks the byte count against Content-Length, verifies the content (a gzip stream
whose CRC holds and a tar archive that reads to its end), and only then moves the file into
place with ``os.replace``. 5xx answers, connection errors, timeouts, truncated transfers and
corrupt archives are retried with exponential backoff (``fetch.retries``, ``fetch.backoff_s``);
a 404 is final and means "no data for that day". Nothing half-written stays in the cache,
not even after the last attempt. When the host cannot be reached at all (DNS failure,
connection refused or connect timeout on every attempt) one ``OfflineError`` says so and
offers the offline alternatives.

Missing data is not an error of the workflow: ``extract_event_inputs`` reports the days it
could not serve in ``missing_days`` and the caller (``python -m cmoffset.workflow.cli fetch-event``,
which writes the event's ``inputs.json``) marks the event as lacking data.

Where the SOE file (TN-01_SOE.txt) lives (``soe: auto``):

* ``local`` / ``synthetic``: ``<root>/TN-01_SOE.txt``.
* ``isdc``: ``<isdc_url>/DOCUMENTS/TECHNICAL_NOTES/TN-01_SOE.txt`` (``fetch.soe_isdc_relpath``).
  ISDC publishes the GRACE-FO technical notes in ``grace-fo/DOCUMENTS/TECHNICAL_NOTES/`` on
  ``https://isdc-data.gfz.de/`` (the directory that public sync tools list for TN-13/TN-14);
  TN-01_SOE.txt is the file name the SOE carries in the Level-1 documentation and in GROOPS.
* ``podaac``: the PO.DAAC documentation bucket,
  ``https://archive.podaac.earthdata.nasa.gov/podaac-ops-cumulus-docs/gracefo/open/docs/TN-01_SOE.txt``
  (``fetch.soe_podaac_url``; the bucket that serves the GRACE-FO technical notes), falling
  back on the ISDC copy when that fails.

The spacecraft-events log TN-01a_SCE.txt (``sce: auto``), published beside the SOE and the only
place where GRACE-FO's CoM calibration campaigns and the CoM change of each trim are written,
lives in the same places under its own name (``fetch.sce_isdc_relpath``, ``fetch.sce_podaac_url``).

A cached document is reused; pass ``refresh=True`` to fetch the newest one.

The command line of these steps is :mod:`cmoffset.workflow.cli` (``fetch-soe``, ``fetch-sce``, ``fetch-event``).
"""

from __future__ import annotations

import datetime as _dt
import gzip
import hashlib
import json
import logging
import os
import tarfile
import tempfile
import threading
import time
import zlib
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from pathlib import Path, PurePosixPath
from urllib.parse import urlsplit

import requests
import urllib3
from tqdm import tqdm

from cmoffset.version import __version__
from cmoffset.config import schema_defaults, with_defaults
from cmoffset.errors import ConfigError, FetchError, MissingDataError, OfflineError
from cmoffset.io import archive_relpath, product_filename

log = logging.getLogger(__name__)

SOURCES = ("isdc", "podaac", "local", "synthetic")

#: product -> (archive level, required?). ACC1A is in the 1A archive, SCA1B and MAG1B in 1B;
#: MAG1B is used when present, never required (docs/formats.md). CLK1B (receiver clock
#: offset: ACC1A receiver time -> GPS), TIM1B (OBC -> receiver time) and THR1B (thruster
#: activations) are 1B members used when present.
PRODUCTS = {"ACC1A": ("1A", True), "SCA1B": ("1B", True), "MAG1B": ("1B", False),
            "CLK1B": ("1B", False), "TIM1B": ("1B", False), "THR1B": ("1B", False)}
LEVELS = ("1A", "1B")

SOE_NAME = "TN-01_SOE.txt"
SCE_NAME = "TN-01a_SCE.txt"
#: the two mission documents the workflow reads: config key -> (file name, what it is)
DOCUMENTS = {"soe": (SOE_NAME, "the SOE"), "sce": (SCE_NAME, "the spacecraft-events log (SCE)")}

OFFLINE_HINT = (
    "Without a network: `make demo` runs the simulated mission offline, or set "
    "`source: local` with `local_root:` pointing to a mirror of the archive tree "
    "(Level-1A/JPL/INSTRUMENT/RL04/YYYY/...)."
)

_CHUNK = 1 << 16
_RETRY_STATUS = {408, 425, 429, 500, 502, 503, 504}


class CorruptFileError(FetchError):
    """A downloaded or cached file is not what it should be (bad gzip/tar, HTML page, empty)."""


# ---- configuration ------------------------------------------------------------------------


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


# ---- where things are ---------------------------------------------------------------------


def _as_date(day) -> _dt.date:
    if isinstance(day, _dt.datetime):
        return day.date()
    if isinstance(day, _dt.date):
        return day
    return _dt.date.fromisoformat(str(day))


def url_for(cfg: dict, level: str, day) -> str:
    """ISDC URL of the daily archive of ``level`` ("1A"/"1B") for a UTC day.

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``).
    level : str
        ``1A`` or ``1B``.
    day : datetime.date or str
        The UTC day (a ``YYYY-MM-DD`` string is accepted).

    Returns
    -------
    str
        ``<fetch.isdc_url>/Level-1A/JPL/INSTRUMENT/RL04/YYYY/gracefo_1A_YYYY-MM-DD_RL04.ascii.noLRI.tgz``
        (or the 1B counterpart).
    """
    return f"{fetch_settings(cfg)['isdc_url']}/{archive_relpath(level, _as_date(day))}"


def cache_path_for(cfg: dict, level: str, day) -> Path:
    """Where the daily archive lives in the download cache.

    ``<data_root>/raw/<source tag>/<archive tree>`` (one cache per source and URL).

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``).
    level : str
        ``1A`` or ``1B``.
    day : datetime.date or str
        The UTC day (a ``YYYY-MM-DD`` string is accepted).

    Returns
    -------
    Path
        The cache path (it need not exist).
    """
    return data_root(cfg) / "raw" / source_identity(cfg)["tag"] / archive_relpath(level, _as_date(day))


def local_path_for(cfg: dict, level: str, day) -> Path:
    """Path of the daily archive in the local/synthetic tree (used in place, never copied).

    Parameters
    ----------
    cfg : dict
        The config (``source``, ``data_root``, ``local_root``, ``fetch``).
    level : str
        ``1A`` or ``1B``.
    day : datetime.date or str
        The UTC day (a ``YYYY-MM-DD`` string is accepted).

    Returns
    -------
    Path
        ``<source root>/<archive tree>`` (it need not exist).

    Raises
    ------
    cmoffset.errors.ConfigError
        As :func:`source_root` (a network source, or ``local_root`` not set).
    """
    return source_root(cfg) / archive_relpath(level, _as_date(day))


def member_names(level: str, day, satellite: str) -> tuple[list[str], list[str]]:
    """(required, optional) member names of one satellite in one daily archive of ``level``.

    Parameters
    ----------
    level : str
        ``1A`` or ``1B``.
    day : datetime.date or str
        The UTC day (a ``YYYY-MM-DD`` string is accepted).
    satellite : str
        ``C`` or ``D``.

    Returns
    -------
    list of str
        Required members (ACC1A in 1A, SCA1B in 1B).
    list of str
        Optional members (MAG1B, CLK1B, TIM1B, THR1B in 1B; none in 1A).
    """
    day = _as_date(day)
    req = [product_filename(p, day, satellite) for p, (lv, need) in PRODUCTS.items() if lv == level and need]
    opt = [product_filename(p, day, satellite) for p, (lv, need) in PRODUCTS.items() if lv == level and not need]
    return req, opt


# ---- verification -------------------------------------------------------------------------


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


# ---- recorded identities of cached files -----------------------------------------------------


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
        ``{name, size, sha256, **extra}`` (:func:`cmoffset.workflow.provenance.file_identity`), as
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
    _remove(path)
    _remove(identity_path(path))


# ---- HTTP ---------------------------------------------------------------------------------


def make_session() -> requests.Session:
    """A requests Session with the project's User-Agent; content is stored as sent.

    Returns
    -------
    requests.Session
        With ``User-Agent: cmoffset/<version>`` and ``Accept-Encoding: identity`` (no
        transfer compression, so the bytes on disk are the archive's).
    """
    s = requests.Session()
    s.headers.update({"User-Agent": f"cmoffset/{__version__}", "Accept-Encoding": "identity"})
    return s


class _Transient(Exception):
    """One attempt failed in a way worth retrying; ``reached`` says if the host answered."""

    def __init__(self, reason: str, reached: bool, final: bool = False):
        super().__init__(reason)
        self.reason = reason
        self.reached = reached
        self.final = final


#: Causes that no retry mends within minutes: the name does not resolve, nothing listens.
_UNREACHABLE = ("name or service not known", "temporary failure in name resolution",
                "nodename nor servname", "failed to resolve", "name resolution",
                "no address associated", "connection refused", "network is unreachable",
                "no route to host")


def _is_unreachable(cause: str) -> bool:
    """A connection failure that means "offline" (DNS failure, refused, no route): not retried."""
    low = cause.lower()
    return any(m in low for m in _UNREACHABLE)


def _new_part(dest: Path) -> Path:
    from cmoffset.atomic import part_file

    return part_file(dest)


def _remove(path: Path) -> None:
    try:
        path.unlink()
    except FileNotFoundError:
        pass


def _stream_to_part(session, url: str, part: Path, timeout_s: float, progress: bool) -> None:
    """One GET of ``url`` streamed into ``part``; raises _Transient, MissingDataError or FetchError."""
    try:
        resp = session.get(url, stream=True, timeout=(timeout_s, timeout_s))
    except (requests.exceptions.InvalidURL, requests.exceptions.InvalidSchema,
            requests.exceptions.MissingSchema) as exc:
        raise ConfigError(f"{url}: not a usable URL ({exc}) (check fetch.isdc_url / soe)") from exc
    except requests.exceptions.TooManyRedirects as exc:
        raise FetchError(f"{url}: too many redirects ({exc})") from exc
    except requests.exceptions.ReadTimeout as exc:
        raise _Transient(f"no answer within {timeout_s:g} s", reached=True) from exc
    except requests.exceptions.ConnectionError as exc:  # DNS, refused, connect timeout, TLS
        cause = _root_cause(exc)
        raise _Transient(f"cannot connect ({cause})", reached=False,
                         final=_is_unreachable(cause)) from exc
    except requests.exceptions.RequestException as exc:
        raise _Transient(f"request failed ({exc})", reached=False) from exc
    with resp:
        if resp.status_code in (404, 410):
            raise MissingDataError(f"{url}: HTTP {resp.status_code} (no such file on the server)")
        if resp.status_code in _RETRY_STATUS or resp.status_code >= 500:
            raise _Transient(f"HTTP {resp.status_code} {resp.reason}", reached=True)
        if resp.status_code != 200:
            raise FetchError(f"{url}: HTTP {resp.status_code} {resp.reason} (expected 200)")
        expected = resp.headers.get("Content-Length")
        expected = int(expected) if expected and expected.isdigit() else None
        written = 0
        bar = tqdm(total=expected, unit="B", unit_scale=True, unit_divisor=1024, leave=False,
                   desc=PurePosixPath(urlsplit(url).path).name, disable=not progress)
        try:
            with open(part, "wb") as out:
                for chunk in resp.raw.stream(_CHUNK, decode_content=False):
                    out.write(chunk)
                    written += len(chunk)
                    bar.update(len(chunk))
        except (requests.exceptions.RequestException, urllib3.exceptions.HTTPError, OSError) as exc:
            if expected is not None and written < expected:
                reason = f"truncated transfer: {written} of {expected} bytes ({type(exc).__name__})"
            else:
                reason = f"transfer broken after {written} bytes ({type(exc).__name__})"
            raise _Transient(reason, reached=True) from exc
        finally:
            bar.close()
        if expected is not None and written != expected:
            raise _Transient(f"truncated transfer: {written} of {expected} bytes", reached=True)


def _root_cause(exc: BaseException) -> str:
    """The innermost reason of a requests/urllib3 connection error (e.g. 'Connection refused')."""
    err = exc
    for _ in range(8):
        inner = getattr(err, "reason", None)
        if not isinstance(inner, BaseException):
            inner = err.args[0] if err.args and isinstance(err.args[0], BaseException) else None
        if inner is None or inner is err:
            break
        err = inner
    text = str(err)
    for marker in ("Failed to establish a new connection: ", ">: "):
        if marker in text:
            text = text.split(marker, 1)[1]
    return text


def _summary(reasons: list[str]) -> str:
    """Distinct reasons of failed attempts, in order, with counts ('HTTP 500 (x3)')."""
    counts: dict[str, int] = {}
    for r in reasons:
        counts[r] = counts.get(r, 0) + 1
    return "; ".join(r if n == 1 else f"{r} (x{n})" for r, n in counts.items())


def download_to_cache(session, url: str, dest, settings: dict, verify=verify_archive,
                      cancel: threading.Event | None = None) -> Path:
    """Download ``url`` to ``dest`` atomically, with verification and retries.

    Each attempt streams into a fresh ``<dest>.<random>.part``; ``verify(part)`` must pass
    before ``os.replace(part, dest)``. Retried with a sleep of ``backoff_s * 2**(k-1)`` after
    attempt k: 5xx/429, connection errors, timeouts, short transfers (fewer bytes than
    Content-Length) and files that fail ``verify``. Final: 404/410 (``MissingDataError``),
    other 4xx (``FetchError``). After the last attempt: ``OfflineError`` if the host never
    answered, else ``FetchError`` naming the URL and each attempt's reason. No part file is
    left behind in any case.

    Parameters
    ----------
    session : requests.Session
        The HTTP session (`make_session`).
    url : str
        The file's URL.
    dest : str or Path
        The cache path (its directory is created).
    settings : dict
        :func:`fetch_settings` (retries, backoff_s, timeout_s, progress).
    verify : callable, optional
        Raises :class:`CorruptFileError` on a bad file (default :func:`verify_archive`).
    cancel : threading.Event, optional
        Set by another download that found the host unreachable: stop.

    Returns
    -------
    Path
        ``dest``, its identity recorded beside it.

    Raises
    ------
    cmoffset.errors.MissingDataError
        404 or 410: no data for that day.
    cmoffset.errors.OfflineError
        The host never answered.
    cmoffset.errors.FetchError
        Any other final failure, or cancelled.
    """
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    retries, backoff = settings["retries"], settings["backoff_s"]
    reasons: list[str] = []
    reached = False
    for attempt in range(1, retries + 1):
        if cancel is not None and cancel.is_set():
            raise FetchError(f"{url}: cancelled (another download found the host unreachable)")
        part = _new_part(dest)
        try:
            _stream_to_part(session, url, part, settings["timeout_s"], settings["progress"])
            verify(part)
            os.replace(part, dest)
            record_identity(dest, url=url)
            if attempt > 1:
                log.info("%s: fetched on attempt %d after: %s", url, attempt, "; ".join(reasons))
            return dest
        except _Transient as exc:
            reached = reached or exc.reached
            reasons.append(exc.reason)
            if exc.final and not reached:
                _remove(part)
                raise OfflineError(f"cannot reach {urlsplit(url).netloc}: {url}: {exc.reason}; "
                                   f"not retried (the host is unknown or refuses connections). "
                                   f"{OFFLINE_HINT}") from exc
        except CorruptFileError as exc:
            reached = True
            reasons.append(f"corrupt content ({exc.__cause__ or exc})")
        finally:
            _remove(part)
        log.warning("%s: attempt %d of %d: %s", url, attempt, retries, reasons[-1])
        if attempt < retries:
            delay = backoff * 2 ** (attempt - 1)
            if cancel is not None:
                cancel.wait(delay)
            else:
                time.sleep(delay)
    host = urlsplit(url).netloc
    if not reached:
        raise OfflineError(f"cannot reach {host}: {url} failed {retries} times "
                           f"({_summary(reasons)}). {OFFLINE_HINT}")
    raise FetchError(f"{url}: gave up after {retries} attempts: {_summary(reasons)}")


# ---- PO.DAAC (optional, earthaccess) ----------------------------------------------------------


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


# ---- one archive, many archives -----------------------------------------------------------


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


# ---- extraction ---------------------------------------------------------------------------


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


# ---- the SOE file -------------------------------------------------------------------------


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
