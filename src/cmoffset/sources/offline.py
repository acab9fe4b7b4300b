"""One line on the terminal when the data host cannot be reached, once per run.

Without a network every step that downloads (the SOE, the SCE, each event's archives) fails with an
:class:`~cmoffset.errors.OfflineError`. Inside a Snakemake run (the Snakefile's ``onstart`` sets
:data:`OFFLINE_MARKER_ENV` to a file beside Snakemake's log) such a step does not print its error:
it appends what it could not fetch to that file (:func:`record_offline`) and fails; the steps
that follow in the same run do not try the host again (:func:`found_offline`); Snakemake's own
report of the failed jobs goes to its log only (the Snakefile's terminal filter); and ``onerror``
prints the one line (:func:`offline_line`): the host, the documents and archives it could not
fetch, the way out. Outside a run (the variable unset) a step prints its one-line error as every
step does.
"""

from __future__ import annotations

import json
import os
from pathlib import Path, PurePosixPath
from urllib.parse import urlsplit

#: the environment variable that names the run's offline record (set by the Snakefile's onstart)
OFFLINE_MARKER_ENV = "CMOFFSET_OFFLINE_MARKER"
#: what to do without a network
WAY_OUT = ("without a network, `make demo` runs the simulated mission, or set `source: local` with "
           "`local_root:` a mirror of the archive tree (docs/data.md)")


def offline_marker() -> Path | None:
    """The run's offline record (:data:`OFFLINE_MARKER_ENV`), or None outside a Snakemake run.

    Returns
    -------
    Path or None
    """
    value = os.environ.get(OFFLINE_MARKER_ENV, "")
    return Path(value) if value else None


def recorded_offline(path=None) -> list[dict]:
    """What the run's steps could not fetch because the host was unreachable.

    Parameters
    ----------
    path : str or Path, optional
        The offline record (default :func:`offline_marker`).

    Returns
    -------
    list of dict
        One per failed step: ``host``, ``url``, ``step``, ``reason``; [] when none.
    """
    path = Path(path) if path else offline_marker()
    if path is None or not path.is_file():
        return []
    out = []
    for line in path.read_text(errors="replace").splitlines():
        try:
            out.append(json.loads(line))
        except ValueError:
            continue
    return out


def record_offline(exc, step: str) -> bool:
    """Record an :class:`~cmoffset.errors.OfflineError` of a step in the run's offline record.

    Parameters
    ----------
    exc : cmoffset.errors.OfflineError
        The error (its ``host`` and ``url`` where it has them).
    step : str
        The step that met it (``fetch_soe``, ``fetch_event`` ...).

    Returns
    -------
    bool
        True when recorded (inside a Snakemake run: the step prints nothing, ``onerror`` prints the
        run's one line); False outside a run.
    """
    path = offline_marker()
    if path is None:
        return False
    url = getattr(exc, "url", None) or ""
    host = getattr(exc, "host", None) or (urlsplit(url).netloc if url else "")
    entry = {"host": host, "url": url, "step": step, "reason": str(getattr(exc, "reason", None) or "")[:200]}
    path.parent.mkdir(parents=True, exist_ok=True)
    # one short line per step, appended in one write (O_APPEND): the steps of a run may be concurrent
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    try:
        os.write(fd, (json.dumps(entry) + "\n").encode())
    finally:
        os.close(fd)
    return True


def found_offline(host: str) -> bool:
    """Whether another step of this run found ``host`` unreachable (then it is not tried again).

    Parameters
    ----------
    host : str
        The host (``netloc`` of the URL).

    Returns
    -------
    bool
    """
    return any(e.get("host") == host for e in recorded_offline())


def offline_line(entries: list[dict], log_file=None) -> str:
    """The run's one terminal line: the host, what could not be fetched from it, the way out.

    Parameters
    ----------
    entries : list of dict
        :func:`recorded_offline`.
    log_file : str or Path, optional
        Snakemake's log, named for the details.

    Returns
    -------
    str
        ``cmoffset: offline: cannot reach <host> for TN-01_SOE.txt and TN-01a_SCE.txt: <reason>;
        without a network, ... (details: <log>)`` (or ``for the Level-1 archives of 13 events``).
    """
    hosts = list(dict.fromkeys(e.get("host") or "?" for e in entries))
    names = list(dict.fromkeys(PurePosixPath(urlsplit(e.get("url") or "").path).name for e in entries
                               if e.get("url")))
    documents = [n for n in names if not n.endswith(".tgz")]
    n_archives = sum(n.endswith(".tgz") for n in names)
    events = sum(e.get("step") == "fetch_event" for e in entries)
    if events:
        what = documents + [f"the Level-1 archives of {events} event{'s' if events != 1 else ''}"]
    else:
        what = documents + ([f"{n_archives} Level-1 archive{'s' if n_archives != 1 else ''}"] if n_archives else [])
    what_text = ", ".join(what[:-1]) + (" and " if len(what) > 1 else "") + (what[-1] if what else "")
    firsthand = [e.get("reason") for e in entries if e.get("reason") and not
                 str(e.get("reason")).startswith("found unreachable")]
    why = f": {firsthand[0]}" if firsthand else ""
    line = (f"cmoffset: offline: cannot reach {', '.join(hosts)}"
            + (f" for {what_text}" if what_text else "") + f"{why}; {WAY_OUT}")
    return line + (f" (details: {log_file})" if log_file else "")
