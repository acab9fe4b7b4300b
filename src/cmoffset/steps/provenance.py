"""Where every result comes from: the config a step reads, the code it runs, the bytes it used.

Three things make a result reproducible and trustworthy (docs/outputs.md):

* **The config a step reads** — :data:`STEP_CONFIG` lists, per workflow step, the config keys
  it reads. The Snakemake rules put exactly that subset into ``params:`` (so a change of one
  value reruns exactly the steps that read it) and hand it to the step as JSON; the step sees
  it as a :class:`ScopedConfig`, which raises on any key that is not declared. A step can
  therefore not depend on config that its rule does not track.
* **The code it runs** — :func:`code_digest` hashes the source files of every ``cmoffset``
  module a step can execute, found by walking the imports statically from the step's entry
  points (function by function: a lazy import inside a function counts only if that function
  is reached). A library edit reruns exactly the steps that run the edited module.
* **The bytes it used** — :func:`file_identity` (size and sha256) of every Level-1 file read,
  recorded in ``inputs.json`` and carried into ``estimate.json`` and the run's
  ``provenance.json``, together with the source (and its root or URL), the config digest and the
  code version (:func:`code_version`).
"""

from __future__ import annotations

import ast
import copy
import functools
import hashlib
import json
import os
import subprocess
from pathlib import Path

from cmoffset.errors import ConfigError
from cmoffset.identity import file_identity, sha256_file, verified_inputs  # noqa: F401 (re-exported)

PACKAGE = "cmoffset"
PACKAGE_DIR = Path(__file__).resolve().parents[1]  # src/cmoffset

# ---- the config each step reads -------------------------------------------------------------

#: step -> config keys it reads ("section" = the whole section, "section.key" = one key of it).
#: Keys that only say *how* to work (download retries, progress bars, parallel workers) and
#: cannot change a result are passed separately (:data:`OPERATIONAL`) and not tracked.
STEP_CONFIG = {
    "simulate_mission": ["simulation", "af_to_srf", "trims_files", "satellites"],
    "fetch_soe": ["source", "soe", "local_root", "data_root",
                  "fetch.isdc_url", "fetch.soe_isdc_relpath", "fetch.soe_podaac_url"],
    "fetch_sce": ["source", "sce", "local_root", "data_root",
                  "fetch.isdc_url", "fetch.sce_isdc_relpath", "fetch.sce_podaac_url"],
    "events": ["satellites", "start", "end", "max_events", "events.merge_gap_h", "events.include_tests"],
    "fetch_event": ["source", "local_root", "data_root", "events.pad_s",
                    "fetch.isdc_url", "fetch.podaac_short_names"],
    # 01_filter finds the windows (band-passing the angular accelerations with the same cascade)
    # and filters the event, from one reading of its ACC1A
    "nb_filter": ["filters", "estimate", "windows", "events.pad_s", "events.match_tolerance_s", "af_to_srf"],
    "nb_spectra": ["estimate", "events.pad_s"],
    "nb_estimate": ["filters", "estimate", "windows", "sca1b", "events.pad_s", "af_to_srf"],
    # mission: the calibration (acc_cal) re-solves eq. 7 from filtered.nc with the filters,
    # the frames and the weights of the events, and builds the CoM time series
    "aggregate": ["paper", "windows", "figure_event", "events.jpl_max_age_d", "events.trims_from", "mission", "filters.cascade", "filters.detrend",
                  "filters.zero_phase", "estimate.weights_af", "estimate.scale_factor_sigma", "estimate.hac_lag_s", "estimate.hac_taper",
                  "af_to_srf"],
}

#: Operational keys (how, not what): handed to the steps that need them, never tracked.
OPERATIONAL = {
    "fetch_soe": ["fetch.retries", "fetch.backoff_s", "fetch.timeout_s", "fetch.progress"],
    "fetch_sce": ["fetch.retries", "fetch.backoff_s", "fetch.timeout_s", "fetch.progress"],
    "fetch_event": ["fetch.retries", "fetch.backoff_s", "fetch.timeout_s", "fetch.workers",
                    "fetch.verify_cached", "fetch.progress"],
    "simulate_mission": ["simulation.workers"],
}

#: Entry points (``module`` or ``module:function``) of the code each non-notebook step runs
#: (``cmoffset.steps.cli`` itself is hashed whole, being the module of every entry).
STEP_CODE = {
    "simulate_mission": ["cmoffset.steps.cli:cmd_simulate"],
    "fetch_soe": ["cmoffset.steps.cli:cmd_fetch_document"],
    "fetch_sce": ["cmoffset.steps.cli:cmd_fetch_document"],
    "events": ["cmoffset.steps.cli:cmd_events"],
    "fetch_event": ["cmoffset.steps.cli:cmd_fetch_event"],
}


class ScopedConfig(dict):
    """A config (section) that refuses keys its step did not declare.

    ``cfg[key]`` and ``cfg.get(key, default)`` raise :class:`ConfigError` for a key that is not
    in the declared subset, so that no step can read config that its rule does not track.
    A declared key that is absent from the config (an optional key) reads as absent
    (``KeyError`` from ``cfg[key]``, the default from ``get``). Nested dicts are wrapped as
    ScopedConfigs of the same step. Built without a step (``ScopedConfig(pairs)``, as
    ``type(obj)(...)`` copies in dataclasses/copy do) it is an unscoped copy that refuses
    nothing.

    Parameters
    ----------
    data : mapping or iterable of pairs, optional
        The config (section); default empty.
    step : str, optional
        The workflow step (a key of :data:`STEP_CONFIG`); default "": unscoped.
    where : str, optional
        Dotted prefix of this section for messages (e.g. ``"filters."``); default "".
    absent : iterable of str, optional
        Declared keys (dotted below this level) that the config does not hold; default
        none.
    """

    def __init__(self, data=(), step: str = "", where: str = "", absent=()):
        # ``ScopedConfig(pairs)`` (as ``type(obj)(...)`` copies in dataclasses/copy do) gives
        # an unscoped copy: only a config built for a step refuses undeclared keys.
        super().__init__()
        self._step, self._where, self._absent = step, where, set(absent)
        for k, v in dict(data).items():
            dict.__setitem__(self, k, self._wrap(k, v))

    def _wrap(self, key, value):
        if isinstance(value, dict) and not isinstance(value, ScopedConfig):
            sub_absent = {a.split(".", 1)[1] for a in self._absent if a.startswith(f"{key}.")}
            return ScopedConfig(value, self._step, f"{self._where}{key}.", sub_absent)
        return value

    def _undeclared(self, key):
        return ConfigError(
            f"step '{self._step}' read config key '{self._where}{key}', which its rule does not "
            f"declare (add it to cmoffset.steps.provenance.STEP_CONFIG['{self._step}'])")

    def __getitem__(self, key):
        if dict.__contains__(self, key):
            return dict.__getitem__(self, key)
        if key in self._absent or not self._step:
            raise KeyError(key)
        raise self._undeclared(key)

    def get(self, key, default=None):
        """``cfg[key]`` if the key is present, else ``default`` if it may be absent.

        Parameters
        ----------
        key : str
            The key.
        default : object, optional
            Returned for a declared key that is absent, or any absent key of an unscoped
            config; default None.

        Returns
        -------
        value : object
            The value, or ``default``.

        Raises
        ------
        ConfigError
            If the key is absent and not declared for the step (:data:`STEP_CONFIG`).
        """
        if dict.__contains__(self, key):
            return dict.__getitem__(self, key)
        if key in self._absent or not self._step:
            return default
        raise self._undeclared(key)

    def __setitem__(self, key, value):
        dict.__setitem__(self, key, self._wrap(key, value))

    def __reduce__(self):  # picklable (process pools), as a ScopedConfig
        return (ScopedConfig, (plain(self), self._step, self._where, self._absent))

    def __deepcopy__(self, memo):
        return ScopedConfig(copy.deepcopy(plain(self), memo), self._step, self._where, self._absent)


def plain(cfg):
    """A plain dict/list copy of a (scoped) config, for JSON and for hashing.

    Parameters
    ----------
    cfg : object
        A config: dicts (ScopedConfig included) and lists/tuples are copied recursively,
        anything else is returned as is. Reads bypass the scope check.

    Returns
    -------
    data : object
        The same data with plain ``dict`` and ``list`` containers (tuples become lists).
    """
    if isinstance(cfg, dict):
        return {k: plain(dict.__getitem__(cfg, k)) for k in cfg}
    if isinstance(cfg, (list, tuple)):
        return [plain(v) for v in cfg]
    return cfg


def _pick(cfg: dict, keys) -> tuple[dict, set]:
    out: dict = {}
    absent = set()
    for key in keys:
        section, _, sub = key.partition(".")
        if not sub:
            if section in cfg:
                out[section] = copy.deepcopy(cfg[section])
            else:
                absent.add(section)
            continue
        if section not in cfg or not isinstance(cfg[section], dict):
            absent.add(key)
            continue
        if sub in cfg[section]:
            out.setdefault(section, {})[sub] = copy.deepcopy(cfg[section][sub])
        else:
            out.setdefault(section, {})
            absent.add(key)
    return out, absent


def step_config(cfg: dict, step: str) -> dict:
    """The config subset that ``step`` reads (:data:`STEP_CONFIG`), as plain data.

    Parameters
    ----------
    cfg : dict
        The full configuration.
    step : str
        A workflow step, a key of :data:`STEP_CONFIG`.

    Returns
    -------
    subset : dict
        The declared sections and keys that ``cfg`` holds (deep copies); a declared
        ``section.key`` keeps an (empty) section even when the key is absent.

    Raises
    ------
    ConfigError
        If ``step`` is not a known workflow step.
    """
    if step not in STEP_CONFIG:
        raise ConfigError(f"unknown workflow step '{step}' (expected one of {', '.join(STEP_CONFIG)})")
    return _pick(plain(cfg), STEP_CONFIG[step])[0]


def run_config(cfg: dict) -> dict:
    """Every key some step reads (the union of :data:`STEP_CONFIG`).

    The configuration that determines a run's results. Operational keys are not in it, so
    its digest (recorded in provenance.json and config.used.yaml) changes exactly when a
    result may change.

    Parameters
    ----------
    cfg : dict
        The full configuration.

    Returns
    -------
    subset : dict
        Those keys of ``cfg`` (deep copies, plain data).
    """
    keys = sorted({k for ks in STEP_CONFIG.values() for k in ks})
    return _pick(plain(cfg), keys)[0]


def operational_config(cfg: dict, step: str) -> dict:
    """The untracked operational keys of ``step`` (:data:`OPERATIONAL`), as plain data.

    Parameters
    ----------
    cfg : dict
        The full configuration.
    step : str
        A workflow step; a step without operational keys gives an empty dict.

    Returns
    -------
    subset : dict
        Those keys of ``cfg`` (deep copies, plain data).
    """
    return _pick(plain(cfg), OPERATIONAL.get(step, []))[0]


def canonical_json(obj) -> str:
    """JSON with sorted keys and no whitespace: equal configs give equal text and digests.

    Parameters
    ----------
    obj : object
        JSON-able data (a ScopedConfig is read through `plain`); other objects are
        written as their ``str``.

    Returns
    -------
    text : str
        The canonical JSON text.
    """
    return json.dumps(plain(obj), sort_keys=True, separators=(",", ":"), default=str)


def digest(obj) -> str:
    """sha256 of the canonical JSON of ``obj`` (`canonical_json`).

    Parameters
    ----------
    obj : object
        JSON-able data, e.g. a config.

    Returns
    -------
    hexdigest : str
        64 hexadecimal characters.
    """
    return hashlib.sha256(canonical_json(obj).encode()).hexdigest()


def scoped_config(step: str, config_json: str, operational_json: str = "") -> ScopedConfig:
    """The config a step received from its rule (JSON), merged with its operational keys.

    Parameters
    ----------
    step : str
        The workflow step (a key of :data:`STEP_CONFIG`).
    config_json : str
        The step's tracked config subset, as JSON (the rule's ``params``).
    operational_json : str, optional
        Its operational keys (:data:`OPERATIONAL`), as JSON, merged section by section into
        the config; default "": none.

    Returns
    -------
    cfg : ScopedConfig
        The merged config, refusing keys the step did not declare; declared keys the JSON
        lacks read as absent.

    Raises
    ------
    ConfigError
        If either JSON text does not parse.
    """
    try:
        data = json.loads(config_json)
        ops = json.loads(operational_json) if operational_json else {}
    except json.JSONDecodeError as exc:
        raise ConfigError(f"step '{step}': config JSON does not parse ({exc})") from None
    for section, values in ops.items():
        if isinstance(values, dict):
            data.setdefault(section, {}).update(values)
        else:
            data[section] = values
    keys = list(STEP_CONFIG.get(step, [])) + list(OPERATIONAL.get(step, []))
    _, absent = _pick(data, keys)
    return ScopedConfig(data, step, absent=absent)


# ---- the code each step runs ------------------------------------------------------------------


def _module_file(module: str) -> Path | None:
    """Source file of a ``cmoffset`` module (package ``__init__.py`` for a package)."""
    if module != PACKAGE and not module.startswith(PACKAGE + "."):
        return None
    rel = module.split(".")[1:]
    base = PACKAGE_DIR.joinpath(*rel) if rel else PACKAGE_DIR
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    f = base.with_suffix(".py")
    return f if f.is_file() else None


def _parse(module: str) -> ast.Module:
    """The syntax tree of a module's file, cached by the file's text (a copy of the package, or a
    file edited in place, is parsed once per distinct text; the tree must not be modified)."""
    f = _module_file(module)
    source = f.read_text()
    try:
        return _parsed_source(source)
    except SyntaxError:
        ast.parse(source, filename=str(f))          # the error again, naming the file
        raise


@functools.lru_cache(maxsize=None)
def _parsed_source(source: str) -> ast.Module:
    return ast.parse(source)


def _is_package(module: str) -> bool:
    f = _module_file(module)
    return f is not None and f.name == "__init__.py"


def _resolve(module: str, node: ast.ImportFrom) -> str:
    """Absolute module name of a (relative) ``from ... import``."""
    if not node.level:
        return node.module or ""
    parts = module.split(".")
    base = parts if _is_package(module) else parts[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports_in(module: str, nodes) -> list[tuple[str, str | None]]:
    """(module, name or None) entries for every cmoffset import inside ``nodes``."""
    out = []
    for node in nodes:
        for sub in ast.walk(node):
            if isinstance(sub, ast.Import):
                for alias in sub.names:
                    if _module_file(alias.name) is not None:
                        out.append((alias.name, None))
            elif isinstance(sub, ast.ImportFrom):
                target = _resolve(module, sub)
                if _module_file(target) is None:
                    continue
                for alias in sub.names:
                    child = f"{target}.{alias.name}"
                    if _module_file(child) is not None:       # from . import io
                        out.append((child, None))
                    else:                                     # from .io import read_acc1a
                        out.append((target, alias.name))
    return out


def _top_level(module: str):
    """Module-level statements other than function and class bodies (they run on import)."""
    return [n for n in _parse(module).body if not isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                                 ast.ClassDef))]


def _definitions(module: str) -> dict:
    return {n.name: n for n in _parse(module).body
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))}


def module_closure(entries) -> set[str]:
    """Every ``cmoffset`` module that running ``entries`` can execute.

    An entry is ``"pkg.module"`` (all of it) or ``"pkg.module:name"`` (one function or class:
    the module's import-time code, that definition, and the same module's definitions it names).
    Imports are followed the same way, function by function, statically (from the source,
    without importing); parent packages are included (importing ``a.b`` runs
    ``a/__init__.py``).

    Parameters
    ----------
    entries : iterable of str
        Entry points, ``"cmoffset.x"`` or ``"cmoffset.x:function"``.

    Returns
    -------
    modules : set of str
        Dotted module names.

    Raises
    ------
    ValueError
        If an entry does not name a module of the ``cmoffset`` package.
    """
    seen_entries: set = set()
    modules: set[str] = set()
    todo = []
    for e in entries:
        mod, _, name = e.partition(":")
        if _module_file(mod) is None:
            raise ValueError(f"{e}: not a module of {PACKAGE} (expected 'cmoffset.x' or 'cmoffset.x:function')")
        todo.append((mod, name or None))
    while todo:
        mod, name = todo.pop()
        if (mod, name) in seen_entries:
            continue
        seen_entries.add((mod, name))
        if mod not in modules:
            modules.add(mod)
            parts = mod.split(".")
            for i in range(1, len(parts)):
                todo.append((".".join(parts[:i]), "" ))     # parent packages: import-time code
            todo.extend(_imports_in(mod, _top_level(mod)))
        defs = _definitions(mod)
        if name is None:                                    # the whole module
            todo.extend(_imports_in(mod, _parse(mod).body))
        elif name in defs:
            stack, done = [name], set()
            while stack:
                n = stack.pop()
                if n in done:
                    continue
                done.add(n)
                todo.extend(_imports_in(mod, [defs[n]]))
                stack.extend(sub.id for sub in ast.walk(defs[n])
                             if isinstance(sub, ast.Name) and sub.id in defs)
    return modules


def code_text(path) -> str:
    """The code of a Python source file as it runs: its syntax tree without docstrings.

    ``ast.dump`` of the parsed module with every module, class and function docstring removed
    and no line or column numbers, so comments, docstrings, blank lines and layout do not
    count, while any change to a statement, expression, name or literal does. (Nothing in the
    package reads ``__doc__`` to compute a result; the CLI uses it for ``--help`` text only.)

    Parameters
    ----------
    path : str or path-like
        A ``.py`` file.

    Returns
    -------
    str
        The dump, stable for one Python version (a new Python may dump differently: the
        digest then changes and the steps rerun, which is the safe direction).

    Raises
    ------
    SyntaxError
        When the file does not parse.
    """
    source = Path(path).read_text()
    try:
        return _code_text(source)
    except SyntaxError:
        ast.parse(source, filename=str(path))      # the error again, naming the file
        raise


@functools.lru_cache(maxsize=None)
def _code_text(source: str) -> str:
    """:func:`code_text` of a source text, cached by the text itself: the same code anywhere (a
    copy of the package, a file rewritten unchanged) is dumped once, and any edit is a new key."""
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                node.body = body[1:]
    return ast.dump(tree, annotate_fields=True, include_attributes=False)


def code_digest(entries) -> str:
    """sha256 over the code of :func:`module_closure` (``entries``), module by module.

    Modules are taken in sorted order; each contributes its dotted name and the sha256 of
    :func:`code_text` (its syntax tree without docstrings), so renaming any reached module or
    changing any of its code changes the digest, and a docstring, comment or layout edit does
    not (such an edit cannot change a result, and rerunning every notebook for it was noise).

    Parameters
    ----------
    entries : iterable of str
        Entry points, as for `module_closure`.

    Returns
    -------
    hexdigest : str
        64 hexadecimal characters.

    Raises
    ------
    ValueError
        If an entry does not name a module of the ``cmoffset`` package.
    """
    return _digest_of_modules(module_closure(entries))


def _code_sha256(path) -> bytes:
    """sha256 (bytes) of :func:`code_text`, cached by the file's text like it."""
    source = Path(path).read_text()
    try:
        return _code_sha256_of(source)
    except SyntaxError:
        ast.parse(source, filename=str(path))       # the error again, naming the file
        raise


@functools.lru_cache(maxsize=None)
def _code_sha256_of(source: str) -> bytes:
    return hashlib.sha256(_code_text(source).encode()).digest()


def _digest_of_modules(modules) -> str:
    """sha256 over the dotted names and :func:`code_text` digests of ``modules``, sorted."""
    h = hashlib.sha256()
    for mod in sorted(modules):
        f = _module_file(mod)
        h.update(f"{mod}\0".encode())
        h.update(_code_sha256(f))
    return h.hexdigest()


def notebook_entries(notebook) -> list[str]:
    """The ``cmoffset`` entry points a notebook calls.

    From the imports and attribute uses of its code cells (IPython ``%`` and ``!`` lines
    left out): ``from cmoffset import pipeline`` then ``pipeline.filter_step(...)`` gives
    ``cmoffset.steps.pipeline:filter_step``; ``from cmoffset.x import f`` gives ``cmoffset.x:f``; a
    module used other than through attributes, or imported with ``import``, counts whole.

    Parameters
    ----------
    notebook : str or path-like
        The ``.ipynb`` file (JSON).

    Returns
    -------
    entries : list of str
        Sorted entry points, as `module_closure` takes them.
    """
    nb = json.loads(Path(notebook).read_text())
    lines = []
    for cell in nb.get("cells", []):
        if cell.get("cell_type") == "code":
            src = "".join(cell.get("source", []))
            lines += [ln for ln in src.splitlines() if not ln.lstrip().startswith(("%", "!"))]
    tree = ast.parse("\n".join(lines), filename=str(notebook))
    aliases: dict[str, str] = {}      # local name -> module
    entries: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if _module_file(a.name) is not None:
                    entries.add(a.name)
        elif isinstance(node, ast.ImportFrom) and node.module and _module_file(node.module) is not None:
            for a in node.names:
                child = f"{node.module}.{a.name}"
                if _module_file(child) is not None:
                    aliases[a.asname or a.name] = child
                else:
                    entries.add(f"{node.module}:{a.name}")
    attr_users = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases:
            attr_users.setdefault(node.value.id, set()).add(node.attr)
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and node.id in aliases:
            used_as_attr = any(isinstance(p, ast.Attribute) and p.value is node for p in ast.walk(tree))
            if not used_as_attr:
                entries.add(aliases[node.id])
    for local, names in attr_users.items():
        entries.update(f"{aliases[local]}:{n}" for n in names)
    return sorted(entries)


def step_code_digest(step: str, notebook=None) -> str:
    """Digest of the code a workflow step runs (its notebook's calls, or :data:`STEP_CODE`).

    Parameters
    ----------
    step : str
        The workflow step; used only when ``notebook`` is None, then a key of
        :data:`STEP_CODE`.
    notebook : str or path-like, optional
        The step's notebook; default None.

    Returns
    -------
    hexdigest : str
        The `code_digest` of the entry points.

    Raises
    ------
    KeyError
        If ``notebook`` is None and ``step`` is not in :data:`STEP_CODE`.
    """
    entries = notebook_entries(notebook) if notebook is not None else STEP_CODE[step]
    return code_digest(entries)


#: Environment variable through which a workflow run hands its steps the code version it
#: computed once at start (:func:`export_code_version`), so that each of a run's ~100 steps does
#: not parse and digest every module again (2-3 CPU s each).
CODE_VERSION_ENV = "CMOFFSET_CODE_VERSION"


def export_code_version(environ=None) -> dict:
    """Compute :func:`code_version` once and hand it to the child processes of this one.

    The Snakefile calls it at start: the workflow's steps (its child processes) then read the
    record from :data:`CODE_VERSION_ENV` instead of computing it again. The record is tied to
    this package's folder, so a step that runs another copy of the package computes its own.

    Parameters
    ----------
    environ : mutable mapping, optional
        Where to put it; default ``os.environ``.

    Returns
    -------
    version : dict
        The code version (:func:`code_version`).
    """
    environ = os.environ if environ is None else environ
    environ.pop(CODE_VERSION_ENV, None)
    version = _computed_code_version()
    environ[CODE_VERSION_ENV] = json.dumps({"package_dir": str(PACKAGE_DIR), "code_version": version})
    return version


def code_version() -> dict:
    """The code that made a result.

    Inside a workflow run this is the record the run computed at its start
    (:func:`export_code_version`, passed in :data:`CODE_VERSION_ENV`) when it was computed for
    this package's folder; otherwise it is computed here.

    Returns
    -------
    version : dict
        ``package``, ``version`` (``cmoffset.__version__``), ``code_digest`` (of every
        ``cmoffset`` source file but ``__main__`` modules) and, where the package is a git
        checkout, ``git_describe`` (``git describe --always --dirty --abbrev=12``). Cached for
        the life of the process.
    """
    handed = os.environ.get(CODE_VERSION_ENV)
    if handed:
        try:
            record = json.loads(handed)
        except ValueError:
            record = None
        if isinstance(record, dict) and record.get("package_dir") == str(PACKAGE_DIR):
            return dict(record["code_version"])
    return dict(_computed_code_version())


@functools.lru_cache(maxsize=1)
def _computed_code_version() -> dict:
    from cmoffset.version import __version__

    # The closure of every module is every module (they import only each other, and no module
    # imports a __main__), so the digest is taken over them directly: the same value as
    # code_digest(_all_modules()) without following each module's imports through its syntax tree.
    out = {"package": PACKAGE, "version": __version__, "code_digest": _digest_of_modules(_all_modules())}
    try:
        described = subprocess.run(["git", "describe", "--always", "--dirty", "--abbrev=12"],
                                   cwd=PACKAGE_DIR, capture_output=True, text=True, timeout=10)
        if described.returncode == 0:
            out["git_describe"] = described.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def _all_modules() -> list[str]:
    mods = []
    for f in sorted(PACKAGE_DIR.rglob("*.py")):
        rel = f.relative_to(PACKAGE_DIR.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if parts[-1] == "__main__":
            continue
        mods.append(".".join(parts))
    return mods


# ---- the bytes a step used --------------------------------------------------------------------

