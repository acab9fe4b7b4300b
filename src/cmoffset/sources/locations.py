"""Where things are: the products of a daily archive, its URL, its cache path, its path in a tree.

Also the names of the two mission documents (the SOE and the SCE) that
:mod:`cmoffset.sources.documents` fetches.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

from cmoffset.io import archive_relpath, product_filename
from cmoffset.sources.settings import data_root, fetch_settings, source_identity, source_root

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
