"""Every public function and class of ``cmoffset`` has a numpydoc docstring.

The sections are checked by ``numpydoc.validate`` (the validator numpydoc's own
``numpydoc lint`` runs), restricted to the checks that make a docstring usable
like ``scipy.signal``'s:

- GL08  the object has a docstring;
- PR01  every parameter of the signature is documented;
- PR02  no documented parameter is missing from the signature;
- RT01  a function that returns something has a Returns (or Yields) section;

and one check numpydoc does not make:

- RS01  a function whose own body raises has a Raises section.

Every subpackage exports a curated API (``__all__``, :data:`API_PACKAGES`): each name resolves,
each function and class in it has a docstring, the packages that export lazily stay cheap to
import, and docs/library.md lists every name (so the guide cannot drift from the code).

Style checks (summary punctuation, line length, see-also) are left out: they say
nothing about whether a reader can call the function from its docstring.
"""
from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import re
import subprocess
import sys
import textwrap

import pytest

numpydoc_validate = pytest.importorskip("numpydoc.validate")

import cmoffset  # noqa: E402
from testpaths import REPO_ROOT  # noqa: E402

CHECKS = ("GL08", "PR01", "PR02", "RT01")

#: The packages with a curated ``__all__``: the package itself and every subpackage but the
#: workflow glue (``cmoffset.steps``, whose API is not the library's).
API_PACKAGES = ["cmoffset", "cmoffset.io", "cmoffset.sources", "cmoffset.estimator", "cmoffset.attitude",
                "cmoffset.event", "cmoffset.mission", "cmoffset.simulate"]
#: Those that export lazily: importing them loads none of numpy, scipy, xarray, pandas.
LAZY_PACKAGES = ["cmoffset", "cmoffset.estimator", "cmoffset.attitude", "cmoffset.event", "cmoffset.mission"]


def _modules() -> list[str]:
    names = []
    for info in pkgutil.walk_packages(cmoffset.__path__, "cmoffset."):
        if info.name.rsplit(".", 1)[-1].startswith("_"):
            continue  # __main__ runs the CLI on import; private modules are not API
        names.append(info.name)
    return sorted(names)


def _public_objects(module_name: str) -> list[tuple[str, object]]:
    module = importlib.import_module(module_name)
    exported = getattr(module, "__all__", None)
    out = []
    for name, obj in vars(module).items():
        if name.startswith("_") or (exported is not None and name not in exported):
            continue
        if not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        if getattr(obj, "__module__", None) != module_name:
            continue  # imported from elsewhere: checked in its own module
        out.append((f"{module_name}.{name}", obj))
        if inspect.isclass(obj):
            for meth_name, meth in vars(obj).items():
                if meth_name.startswith("_") or not inspect.isfunction(meth):
                    continue
                out.append((f"{module_name}.{name}.{meth_name}", meth))
    return out


def _raises_in_own_body(func) -> bool:
    """True when ``func``'s own body (not a nested function's) has a ``raise X``."""
    try:
        source = textwrap.dedent(inspect.getsource(func))
    except (OSError, TypeError):
        return False
    tree = ast.parse(source)
    if not tree.body or not isinstance(tree.body[0], (ast.FunctionDef, ast.AsyncFunctionDef)):
        return False
    stack = list(tree.body[0].body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
            continue
        if isinstance(node, ast.Raise) and node.exc is not None:
            return True
        stack.extend(ast.iter_child_nodes(node))
    return False


def docstring_problems(module_name: str) -> list[str]:
    problems = []
    for qualname, obj in _public_objects(module_name):
        result = numpydoc_validate.validate(qualname)
        for code, message in result["errors"]:
            if code in CHECKS:
                problems.append(f"{qualname}: {code} {message}")
        if inspect.isfunction(obj) and _raises_in_own_body(obj):
            doc = numpydoc_validate.Validator(numpydoc_validate.get_doc_object(obj))
            if not doc.doc["Raises"]:
                problems.append(f"{qualname}: RS01 raises but has no Raises section")
    return problems


@pytest.mark.parametrize("module_name", _modules())
def test_public_api_has_numpydoc_sections(module_name):
    problems = docstring_problems(module_name)
    assert not problems, f"{len(problems)} docstring problems:\n" + "\n".join(problems)


def test_raise_detection_sees_own_body_only():
    def raises(x):
        if x:
            raise ValueError("x")
        return x

    def nested_only(x):
        def inner():
            raise ValueError("inner")
        return inner

    def bare_reraise(x):
        try:
            return 1 / x
        except ZeroDivisionError:
            raise

    assert _raises_in_own_body(raises)
    assert not _raises_in_own_body(nested_only)
    assert not _raises_in_own_body(bare_reraise)


def test_every_subpackage_but_the_workflow_has_an_api():
    subpackages = {info.name for info in pkgutil.iter_modules(cmoffset.__path__, "cmoffset.") if info.ispkg}
    assert subpackages - {"cmoffset.steps"} == set(API_PACKAGES) - {"cmoffset"}


@pytest.mark.parametrize("package", API_PACKAGES)
def test_every_exported_name_resolves_and_has_a_docstring(package):
    module = importlib.import_module(package)
    names = module.__all__
    assert len(names) == len(set(names)), f"{package}.__all__ lists a name twice"
    undocumented = []
    for name in names:
        obj = getattr(module, name)   # AttributeError: exported but not there
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and not (obj.__doc__ or "").strip():
            undocumented.append(name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert obj.__module__.startswith(package), f"{package}.{name} comes from {obj.__module__}"
    assert undocumented == [], f"{package}: exported without a docstring: {undocumented}"
    assert set(names) <= set(dir(module))


def test_the_lazy_packages_import_cheaply():
    code = ("import sys, " + ", ".join(LAZY_PACKAGES) + "; "
            "print(sorted({'numpy', 'scipy', 'xarray', 'pandas'} & set(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def summary(obj) -> str:
    """The first paragraph of ``obj``'s docstring on one line."""
    return " ".join((obj.__doc__ or "").strip().split("\n\n")[0].split())


def api_line(package: str, name: str) -> str:
    """The line of docs/library.md for the name ``name`` that ``package`` exports."""
    obj = getattr(importlib.import_module(package), name)
    if not (inspect.isfunction(obj) or inspect.isclass(obj)):
        return f"- `{name}`"
    where = obj.__module__.removeprefix(package + ".")
    where = f" ({where})" if package != "cmoffset" and where != obj.__module__ else ""
    return f"- {'class ' if inspect.isclass(obj) else ''}`{name}`{where}: {summary(obj)}"


def library_sections() -> dict[str, str]:
    """docs/library.md's sections under "The public functions by layer", by the package in their heading."""
    text = (REPO_ROOT / "docs" / "library.md").read_text()
    part = text.split("\n## The public functions by layer\n", 1)
    assert len(part) == 2, "docs/library.md: no section 'The public functions by layer'"
    body = part[1].split("\n## ", 1)[0]
    out = {}
    for chunk in body.split("\n### ")[1:]:
        m = re.search(r"`(cmoffset[\w.]*)`", chunk.splitlines()[0])
        if m:
            out[m.group(1)] = chunk
    return out


@pytest.mark.parametrize("package", API_PACKAGES)
def test_the_library_guide_lists_every_exported_name(package):
    sections = library_sections()
    assert package in sections, f"docs/library.md: no '### ...: `{package}`' section"
    listed = set(re.findall(r"`([A-Za-z_][A-Za-z0-9_]*)`", sections[package]))
    missing = [n for n in importlib.import_module(package).__all__ if n not in listed]
    assert missing == [], (f"docs/library.md, section `{package}`: add\n"
                           + "\n".join(api_line(package, n) for n in missing))
