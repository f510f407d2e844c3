"""Names of a package that load their modules on first use (PEP 562).

A package lists its public names and the module each comes from; ``from package
import name`` and ``package.name`` import that module then, not when the package
is imported. So ``import parashock`` starts at once, a module of a package (such
as ``parashock.ingest.choices``, whose option words the command line's parser
takes) loads without its siblings' libraries, and an interrupt during the start is
the command line's to take.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping

__all__ = ["attach"]


def attach(
    package: str, names: Mapping[str, str], namespace: dict
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of ``package``, loading ``names`` lazily.

    Parameters
    ----------
    package : str
        The package's name (its ``__name__``).
    names : mapping of str to str
        Each public name and the module that defines it.
    namespace : dict
        The package's ``globals()``: a name, once loaded, is kept there (later
        look-ups do not reach ``__getattr__``).

    Returns
    -------
    getattr : callable
        The package's ``__getattr__(name)``: a name of ``names`` from its module
        (kept in ``namespace``); another name as a submodule (``parashock.io``),
        else :class:`AttributeError`, as for a package without it.
    dir : callable
        The package's ``__dir__()``: the names loaded so far and those of
        ``names``, sorted.
    """

    def __getattr__(name: str):
        module = names.get(name)
        if module is None:
            try:  # a subpackage or module: ``ps.io``, ``ps.extraction``...
                return importlib.import_module(f"{package}.{name}")
            except ModuleNotFoundError as exc:
                if exc.name != f"{package}.{name}":  # a dependency missing inside it
                    raise
                raise AttributeError(
                    f"module {package!r} has no attribute {name!r}"
                ) from None
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted({*namespace, *names})

    return __getattr__, __dir__
