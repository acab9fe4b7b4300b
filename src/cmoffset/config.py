"""Loading and validating config.yaml (config/README.md).

A bad key or value gives a one-line :class:`~cmoffset.errors.ConfigError` naming it, e.g.
``config: filters.cascade[0].order: 0 is less than the minimum of 1``.
"""

from __future__ import annotations

import copy
import datetime as dt
import functools
from pathlib import Path

import yaml

from cmoffset.errors import ConfigError

#: libyaml's loader where PyYAML was built with it (7x faster on the schema), else the pure one
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def yaml_load(text: str):
    """``yaml.safe_load`` of ``text``, through libyaml when PyYAML has it (the same result).

    Parameters
    ----------
    text : str
        YAML text.

    Returns
    -------
    object
        The loaded document.
    """
    return yaml.load(text, Loader=_YAML_LOADER)

#: The config schema: every key, its type and its default (the defaults' only home). It ships with
#: the package, so an installed library knows its defaults without a checkout.
SCHEMA_PATH = Path(__file__).resolve().parent / "data" / "config.schema.yaml"
#: The workflow's config file, relative to the working directory (the checkout, for Snakemake).
DEFAULT_CONFIG = Path("config.yaml")


@functools.lru_cache(maxsize=None)
def _schema_defaults(schema_path: str) -> dict:
    schema = yaml_load(Path(schema_path).read_text())
    out = {}
    for name, sec in (schema.get("properties") or {}).items():
        props = (sec or {}).get("properties") or {}
        found = {k: v["default"] for k, v in props.items() if isinstance(v, dict) and "default" in v}
        if found:
            out[name] = found
    return out


def schema_defaults(section: str, schema_path: Path = SCHEMA_PATH) -> dict:
    """The defaults of one config section, as the schema states them (their only home).

    Parameters
    ----------
    section : str
        A top-level config key (``filters``, ``estimate``, ``sca1b``, ``mission``).
    schema_path : Path
        The config schema (``cmoffset/data/config.schema.yaml``, package data).

    Returns
    -------
    dict
        ``{key: default}`` for every key of the section the schema gives a ``default``
        (a fresh copy: callers may change it).
    """
    return copy.deepcopy(_schema_defaults(str(schema_path)).get(section, {}))


def with_defaults(cfg, section: str) -> dict:
    """``cfg[section]`` with the schema's defaults for the keys it does not set.

    Parameters
    ----------
    cfg : mapping
        A configuration (the parsed config.yaml, a step's scoped config, or a small dict).
    section : str
        The top-level key.

    Returns
    -------
    dict
        A new dict: the schema defaults updated with the section's own values.
    """
    out = schema_defaults(section)
    out.update(dict(cfg.get(section, {}) or {}))
    return out


def _plain(value):
    """YAML dates -> ISO strings, recursively (so the schema sees one type)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, (dt.date, dt.datetime)):
        return value.isoformat()
    return value


def _where(error) -> str:
    parts = []
    for p in error.absolute_path:
        parts.append(f"[{p}]" if isinstance(p, int) else (("." if parts else "") + str(p)))
    return "".join(parts) or "(top level)"


def validate_config(cfg: dict, schema_path: Path = SCHEMA_PATH) -> dict:
    """Validate a config dict against the schema; return it with dates as ISO strings.

    Besides the JSON schema (Draft 2020-12): the retired key ``trims_file`` is refused with
    what replaced it, ``start`` and ``end`` must be dates with end >= start, and every
    satellite of ``satellites`` needs a ``trims_files`` table. A key the config leaves out
    takes the schema's default, so that the rules track the value a step uses (a changed
    default reruns what reads it, like a changed config value).

    Parameters
    ----------
    cfg : dict
        The parsed configuration (not changed: a deep copy is validated and returned).
    schema_path : Path, optional
        The config schema; default ``cmoffset/data/config.schema.yaml``, package data.

    Returns
    -------
    cfg : dict
        The validated config: YAML dates as ISO strings, every section the schema gives
        defaults for filled with them.

    Raises
    ------
    ConfigError
        With one line naming the first offending key (schema errors sorted by their path).
    """
    import jsonschema  # imported here: it takes ~1 s to import, and only validation needs it

    cfg = _plain(copy.deepcopy(cfg))
    if "trims_file" in cfg:      # the one-table key of earlier versions: say what replaced it
        raise ConfigError(f"config: trims_file: replaced by trims_files, one table per satellite "
                          f"(trims_files: {{C: {cfg['trims_file']}, D: config/trims_gracefo_d.csv}})")
    schema = yaml_load(Path(schema_path).read_text())
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(cfg), key=lambda e: list(e.absolute_path))
    if errors:
        e = errors[0]
        if e.validator == "additionalProperties":
            raise ConfigError(f"config: {_where(e)}: {e.message}")
        raise ConfigError(f"config: {_where(e)}: {e.message}")
    for key in ("start", "end"):
        try:
            dt.date.fromisoformat(str(cfg[key])[:10])
        except ValueError:
            raise ConfigError(f"config: {key}: '{cfg[key]}' is not a date (expected YYYY-MM-DD)") from None
    if str(cfg["end"]) < str(cfg["start"]):
        raise ConfigError(f"config: end: {cfg['end']} is before start {cfg['start']}")
    missing = [s for s in cfg["satellites"] if s not in cfg["trims_files"]]
    if missing:
        raise ConfigError(f"config: trims_files: no trims table for satellite(s) {missing} of satellites")
    # a key the config leaves out takes the schema's default here, so that the rules track the
    # value a step uses (a changed default reruns what reads it, like a changed config value)
    for section in _schema_defaults(str(schema_path)):
        cfg[section] = with_defaults(cfg, section)
    return cfg


def deep_update(base: dict, override: dict) -> dict:
    """Recursive dict merge (override wins), as snakemake --config does.

    Parameters
    ----------
    base : dict
        The config to update (not changed).
    override : dict
        Values merged over it: nested dicts are merged key by key, anything else replaces
        the base value.

    Returns
    -------
    merged : dict
        A new dict (deep copies of both).
    """
    out = copy.deepcopy(base)
    for k, v in override.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_update(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def load_config(path=DEFAULT_CONFIG, overrides: dict | None = None) -> dict:
    """Read config.yaml, merge overrides, validate.

    Parameters
    ----------
    path : str or Path, optional
        The YAML file; default ``config.yaml`` in the working directory (the checkout, for the workflow).
    overrides : dict, optional
        Values merged over the file (`deep_update`) before validation; default None.

    Returns
    -------
    cfg : dict
        The validated config (`validate_config`).

    Raises
    ------
    ConfigError
        If the file is not valid YAML (the message names the line), is not a mapping, or
        the config does not validate.
    FileNotFoundError
        If the file does not exist.
    """
    path = Path(path)
    try:
        cfg = yaml_load(path.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f":{mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{path}{line}: not valid YAML ({getattr(exc, 'problem', exc)})") from None
    if not isinstance(cfg, dict):
        raise ConfigError(f"{path}: expected a mapping of config keys")
    if overrides:
        cfg = deep_update(cfg, overrides)
    return validate_config(cfg)


def resolve_path(cfg_path: str, base: Path | None = None) -> Path:
    """A path from the config, resolved.

    Absolute as given; else relative to the working directory when it exists there; else
    relative to ``base`` (default the working directory).

    Parameters
    ----------
    cfg_path : str or path-like
        The path as written in the config.
    base : Path, optional
        Directory for relative paths that do not exist in the working directory; default
        None: the working directory.

    Returns
    -------
    path : Path
        The resolved path (it need not exist).
    """
    p = Path(cfg_path)
    if p.is_absolute() or p.exists():
        return p
    return (base or Path.cwd()) / p


def load_validated_config(path) -> dict:
    """The configuration a workflow run has already validated and written.

    A file named ``*.used.yaml`` (``results/config.used.yaml``) is read, not validated again
    (the rules' steps and the notebooks start faster). Any other file goes through
    :func:`load_config`.

    Parameters
    ----------
    path : str or Path
        ``config.used.yaml`` of a run, or a config file.

    Returns
    -------
    cfg : dict
        The configuration.

    Raises
    ------
    ConfigError
        If a ``*.used.yaml`` file does not exist, or another file does not load or
        validate (`load_config`).
    """
    path = Path(path)
    if path.name.endswith(".used.yaml"):
        try:
            return yaml_load(path.read_text())
        except FileNotFoundError:
            raise ConfigError(f"{path}: no such config (run `make demo` first, or point config_path at config.yaml)") from None
    return load_config(path)
