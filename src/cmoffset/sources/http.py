"""HTTP downloads into the cache: one session, atomic streamed writes, verification and retries.

The download path is described in :mod:`cmoffset.sources` (``download_to_cache``).
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path, PurePosixPath
from urllib.parse import urlsplit

import requests
import urllib3
from tqdm import tqdm

from cmoffset.atomic import replacing
from cmoffset.version import __version__
from cmoffset.errors import ConfigError, FetchError, MissingDataError, OfflineError
from cmoffset.sources.offline import found_offline
from cmoffset.sources.cache import record_identity
from cmoffset.sources.verify import _CHUNK, CorruptFileError, verify_archive

log = logging.getLogger(__name__)

OFFLINE_HINT = (
    "Without a network: `make demo` runs the simulated mission offline, or set "
    "`source: local` with `local_root:` pointing to a mirror of the archive tree "
    "(Level-1A/JPL/INSTRUMENT/RL04/YYYY/...)."
)


_RETRY_STATUS = {408, 425, 429, 500, 502, 503, 504}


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


def remote_size(session, url: str, timeout_s: float = 10.0) -> dict:
    """The size of a remote file as its server states it, without downloading it.

    A HEAD request (its ``Content-Length``); a server that refuses HEAD (405, 501) is asked by a
    GET whose body is not read. Nothing is written.

    Parameters
    ----------
    session : requests.Session
        The HTTP session (`make_session`).
    url : str
        The file's URL.
    timeout_s : float, optional
        Connect and read timeout (s); default 10.

    Returns
    -------
    dict
        ``status``: ``ok`` (``bytes``: the stated size, or None without a ``Content-Length``),
        ``missing`` (404 or 410: no such file; ``code``), ``unreachable`` (no answer; ``reason``)
        or ``error`` (another HTTP status; ``code``).
    """
    def answer(resp):
        code = resp.status_code
        if code in (404, 410):
            return {"status": "missing", "code": code, "bytes": None}
        if code >= 400:
            return {"status": "error", "code": code, "bytes": None}
        length = resp.headers.get("Content-Length")
        return {"status": "ok", "code": code, "bytes": int(length) if length and length.isdigit() else None}

    try:
        resp = session.head(url, timeout=timeout_s, allow_redirects=True)
        resp.close()
        if resp.status_code in (405, 501):
            with session.get(url, timeout=timeout_s, stream=True) as resp:
                return answer(resp)
        return answer(resp)
    except requests.exceptions.RequestException as exc:
        return {"status": "unreachable", "reason": _root_cause(exc), "bytes": None}


def download_to_cache(session, url: str, dest, settings: dict, verify=verify_archive,
                      cancel: threading.Event | None = None) -> Path:
    """Download ``url`` to ``dest`` atomically, with verification and retries.

    Each attempt streams into a fresh ``<dest>.<random>.part``; ``verify(part)`` must pass
    before it is moved over ``dest`` (:func:`cmoffset.atomic.replacing`). Retried with a sleep of ``backoff_s * 2**(k-1)`` after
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
    host = urlsplit(url).netloc
    if found_offline(host):
        # another step of this run found the host unreachable: not tried again
        raise OfflineError(f"cannot reach {host}: {url} not tried (another step of this run found the "
                           f"host unreachable). {OFFLINE_HINT}", host=host, url=url,
                           reason="found unreachable by another step of this run")
    for attempt in range(1, retries + 1):
        if cancel is not None and cancel.is_set():
            raise FetchError(f"{url}: cancelled (another download found the host unreachable)")
        try:
            with replacing(dest) as part:   # moved over dest once verified, removed in any case
                _stream_to_part(session, url, part, settings["timeout_s"], settings["progress"])
                verify(part)
            record_identity(dest, url=url)
            if attempt > 1:
                log.info("%s: fetched on attempt %d after: %s", url, attempt, "; ".join(reasons))
            return dest
        except _Transient as exc:
            reached = reached or exc.reached
            reasons.append(exc.reason)
            if exc.final and not reached:
                raise OfflineError(f"cannot reach {urlsplit(url).netloc}: {url}: {exc.reason}; "
                                   f"not retried (the host is unknown or refuses connections). "
                                   f"{OFFLINE_HINT}", host=urlsplit(url).netloc, url=url,
                                   reason=exc.reason) from exc
        except CorruptFileError as exc:
            reached = True
            reasons.append(f"corrupt content ({exc.__cause__ or exc})")
        log.warning("%s: attempt %d of %d: %s", url, attempt, retries, reasons[-1])
        if attempt < retries:
            delay = backoff * 2 ** (attempt - 1)
            if cancel is not None:
                cancel.wait(delay)
            else:
                time.sleep(delay)
    if not reached:
        raise OfflineError(f"cannot reach {host}: {url} failed {retries} times "
                           f"({_summary(reasons)}). {OFFLINE_HINT}", host=host, url=url,
                           reason=reasons[-1] if reasons else None)
    raise FetchError(f"{url}: gave up after {retries} attempts: {_summary(reasons)}")

