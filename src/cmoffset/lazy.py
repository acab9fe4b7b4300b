"""Names a package exports from its submodules, imported on first access (PEP 562).

``import cmoffset.estimator`` (or ``cmoffset.attitude``, ``cmoffset.mission``, ``cmoffset``) stays
as cheap as importing an empty package: numpy, scipy and xarray load only when an exported name
is first used, and a package's ``__init__`` never imports a module that imports the package back.
"""


def lazy_exports(package: str, exports: dict[str, str]):
    """The module-level ``__getattr__`` and ``__dir__`` of a package that exports names lazily.

    Parameters
    ----------
    package : str
        The package's dotted name (its ``__name__``).
    exports : dict of str to str
        Exported name → the dotted name of the module that holds it (absolute, or relative to
        ``package`` when it starts with a dot).

    Returns
    -------
    getattr : callable
        ``__getattr__(name)``: imports the name's module, caches the value in the package and
        returns it; raises AttributeError for a name not exported.
    dir : callable
        ``__dir__()``: the package's globals and the exported names, sorted.
    """
    import sys

    def __getattr__(name: str):
        if name not in exports:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        import importlib   # not at the top: ``import cmoffset`` does not load it

        value = getattr(importlib.import_module(exports[name], package), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__():
        return sorted(set(vars(sys.modules[package])) | set(exports))

    return __getattr__, __dir__
