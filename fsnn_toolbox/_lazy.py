"""Lazy package faces (PEP 562): a stage's ``__init__`` names its public API with ordinary
imports under ``if TYPE_CHECKING:`` (what mypy, readers and editors see) and ends with

    __getattr__, __dir__ = lazy_face(__name__, __file__)

so importing the stage (or any one of its modules, e.g. ``fsnn_toolbox.sim.laws``) loads
none of its other modules: a name is imported from its module on first access and then kept
in the package's namespace.  The table is read from the ``TYPE_CHECKING`` block itself (the
imports are not written twice), the way ``lazy_loader.attach_stub`` reads a stub file; the
package keeps its own ``__all__``.  A submodule not named in the block is still reachable as an attribute
(``fsnn_toolbox.sim.paper``), as after an eager import.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import sys
from collections.abc import Callable
from typing import Any

__all__ = ["lazy_face", "read_face"]


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def read_face(path: str) -> dict[str, str]:
    """The public names a package's ``__init__`` imports under ``if TYPE_CHECKING:``.

    Parameters
    ----------
    path : str
        The ``__init__.py`` file.

    Returns
    -------
    dict of str to str
        Public name -> the relative module that defines it (``".simulator"``), in the
        order written.

    Raises
    ------
    ValueError
        When the block holds anything but ``from .module import name`` statements (a star
        import, an alias to another name, an absolute import).
    """
    with open(path, encoding="utf-8") as fh:
        tree = ast.parse(fh.read(), filename=path)
    table: dict[str, str] = {}
    for node in tree.body:
        if not (isinstance(node, ast.If) and _is_type_checking(node.test)):
            continue
        for stmt in node.body:
            if not (isinstance(stmt, ast.ImportFrom) and stmt.level >= 1):
                raise ValueError(f"{path}: line {stmt.lineno}: the TYPE_CHECKING block may "
                                 "hold only 'from .module import name' statements")
            module = "." * stmt.level + (stmt.module or "")
            for alias in stmt.names:
                if alias.name == "*" or (alias.asname and alias.asname != alias.name):
                    raise ValueError(f"{path}: line {stmt.lineno}: no star imports or renames "
                                     "in the TYPE_CHECKING block")
                table[alias.name] = module
    return table


def lazy_face(package: str, path: str) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of a lazy package.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    path : str
        The package's ``__file__`` (its ``TYPE_CHECKING`` block is the table).

    Returns
    -------
    tuple
        ``(__getattr__, __dir__)``.
    """
    table = read_face(path)

    def __getattr__(name: str) -> Any:
        module = table.get(name)
        namespace = vars(sys.modules[package])
        if module is not None:
            value = getattr(importlib.import_module(module, package), name)
        elif (
            name.isidentifier()
            and not name.startswith("__")
            and importlib.util.find_spec(f"{package}.{name}") is not None
        ):
            value = importlib.import_module(f"{package}.{name}")
        else:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        module = sys.modules[package]
        return sorted(set(table) | set(getattr(module, "__all__", ())) | set(vars(module)))

    return __getattr__, __dir__
