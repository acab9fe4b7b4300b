"""Loading and validating config.yaml (DESIGN.md section 5).

A bad key or value gives a one-line :class:`~cmoffset.errors.ConfigError` naming it, e.g.
``config: filters.cascade[0].order: 0 is less than the minimum of 1``.
"""

from __future__ import annotations

import copy
import datetime as dt
import functools
from pathlib import Path

import yaml

from .errors import ConfigError

REPO_ROOT = Path(__file__).resolve().parents[2]
SCHEMA_PATH = REPO_ROOT / "workflow" / "schemas" / "config.schema.yaml"
DEFAULT_CONFIG = REPO_ROOT / "config.yaml"


@functools.lru_cache(maxsize=None)
def _schema_defaults(schema_path: str) -> dict:
    schema = yaml.safe_load(Path(schema_path).read_text())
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
        The config schema (``workflow/schemas/config.schema.yaml``).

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

    Raises ConfigError with one line naming the first offending key.
    """
    import jsonschema  # imported here: it takes ~1 s to import, and only validation needs it

    cfg = _plain(copy.deepcopy(cfg))
    if "trims_file" in cfg:      # the one-table key of earlier versions: say what replaced it
        raise ConfigError(f"config: trims_file: replaced by trims_files, one table per satellite "
                          f"(trims_files: {{C: {cfg['trims_file']}, D: config/trims_gracefo_d.csv}})")
    schema = yaml.safe_load(Path(schema_path).read_text())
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
    """Recursive dict merge (override wins), as snakemake --config does."""
    out = copy.deepcopy(base)
    for k, v in override.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_update(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def load_config(path=DEFAULT_CONFIG, overrides: dict | None = None) -> dict:
    """Read config.yaml, merge overrides, validate."""
    path = Path(path)
    try:
        cfg = yaml.safe_load(path.read_text())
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
    """A path from the config: absolute as given, else relative to the working directory
    when it exists there, else relative to the repository."""
    p = Path(cfg_path)
    if p.is_absolute() or p.exists():
        return p
    return (base or REPO_ROOT) / p


def load_validated_config(path) -> dict:
    """The configuration a workflow run has already validated and written
    (``results/config.used.yaml``): read, not validated again (the rules' steps and the
    notebooks start faster). Any other file goes through :func:`load_config`."""
    path = Path(path)
    if path.name.endswith(".used.yaml"):
        try:
            return yaml.safe_load(path.read_text())
        except FileNotFoundError:
            raise ConfigError(f"{path}: no such config (run `make demo` first, or point config_path at config.yaml)") from None
    return load_config(path)
