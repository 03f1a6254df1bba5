"""Lazy package exports (PEP 562): a package lists its public names in ``__all__`` and imports each from its
defining module on first use, so ``import gnc.guidance`` (or ``flight_sw``, ``ground_sim``) costs nothing and
compiles no kernel until a name is used.  ``tests/unit/gnc/test_public_api.py`` resolves every name."""
from __future__ import annotations

import importlib

__all__ = ["lazy_exports"]


def lazy_exports(package: str, exports: dict[str, str], namespace: dict):
    """``(__getattr__, __dir__)`` for ``package`` whose public ``name -> module`` map is ``exports`` (``module``
    relative to the package, e.g. ``"scvx"``, or absolute when it contains a dot from the top).

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    exports : dict of str to str
        Public name -> the module defining it (``name -> name``: the submodule itself).
    namespace : dict
        The package's ``globals()`` (a resolved name is cached there).

    Returns
    -------
    tuple of callable
        The module-level ``__getattr__`` and ``__dir__``.
    """
    def __getattr__(name: str):
        mod = exports.get(name)
        if mod is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        full = mod if mod.split(".")[0] in ("gnc", "flight_sw", "ground_sim") else f"{package}.{mod}"
        module = importlib.import_module(full)
        value = module if mod == name else getattr(module, name)     # a submodule exports itself
        namespace[name] = value
        return value

    def __dir__():
        return sorted(set(namespace) | set(exports))

    return __getattr__, __dir__
