"""Errors that name the file, the line and what was expected (docs/formats.md)."""

from __future__ import annotations

from pathlib import Path


class CmoffsetError(Exception):
    """Base class of every error the library raises on purpose."""


class Level1FormatError(CmoffsetError, ValueError):
    """A Level-1 (or SOE) file does not match its format.

    The message always reads ``<file>:<line>: <what is wrong> (expected <what>)``, so that
    a user can open the file at the offending line. Also a `ValueError`.

    Parameters
    ----------
    path : str or path-like
        The file (kept as ``self.path``, a str).
    line : int or None
        1-based line number of the problem, or None for the file as a whole (then the
        message starts with ``<file>:``).
    problem : str
        What is wrong.
    expected : str, optional
        What was expected; default None (no "(expected ...)" part).
    """

    def __init__(self, path, line: int | None, problem: str, expected: str | None = None):
        self.path = str(path)
        self.line = line
        self.problem = problem
        self.expected = expected
        where = self.path if line is None else f"{self.path}:{line}"
        msg = f"{where}: {problem}"
        if expected:
            msg += f" (expected {expected})"
        super().__init__(msg)


class FetchError(CmoffsetError, RuntimeError):
    """A download failed for good (after the retries)."""


class MissingDataError(FetchError):
    """The archive has no file for a day that an event needs (HTTP 404 or absent member)."""


class OfflineError(FetchError):
    """The data host cannot be reached at all.

    Parameters
    ----------
    message : str
        What failed and the offline alternatives.
    host : str, optional
        The host that could not be reached (``self.host``).
    url : str, optional
        The URL asked for (``self.url``).
    reason : str, optional
        The last connection failure, e.g. ``cannot connect ([Errno 111] Connection refused)``
        (``self.reason``).
    """

    def __init__(self, message: str = "", host: str | None = None, url: str | None = None,
                 reason: str | None = None):
        super().__init__(message)
        self.host, self.url, self.reason = host, url, reason


class Level1ChangedError(CmoffsetError, RuntimeError):
    """A cached Level-1 file no longer matches the identity recorded when it was fetched."""


class ConfigError(CmoffsetError, ValueError):
    """config.yaml holds a bad key or value; the message names it in one line."""


class EstimationError(CmoffsetError, RuntimeError):
    """An event cannot be estimated (e.g. no usable window); the message says why."""


def short_path(path) -> str:
    """A path as the user gave it, for messages.

    Parameters
    ----------
    path : str or path-like
        The path.

    Returns
    -------
    text : str
        ``str(Path(path))`` (normalised separators, no resolution).
    """
    return str(Path(path))
