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

Style checks (summary punctuation, line length, see-also) are left out: they say
nothing about whether a reader can call the function from its docstring.
"""
from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import textwrap

import pytest

numpydoc_validate = pytest.importorskip("numpydoc.validate")

import cmoffset  # noqa: E402

CHECKS = ("GL08", "PR01", "PR02", "RT01")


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
