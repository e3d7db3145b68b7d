"""Lazy re-exports for package roots: a name is imported from its module on first use.

A root whose eager imports would cost every CLI start measurable time (numpy, the model,
pygltflib) lists its names in a ``_LAZY`` table and defines
``def __getattr__(name): return _lazy.attribute(__name__, _LAZY, name)`` (PEP 562).

A name that is also the name of one of the package's submodules (``play.simulate``,
``outputs.pose_table``) cannot be lazy: importing the submodule binds the package's
attribute to the module, and ``__getattr__`` is only asked for missing attributes.  Such
a name is imported eagerly by the root, from a module kept light (its heavy imports
inside its functions); ``tests/test_lazy.py`` checks every exported name.
"""
from __future__ import annotations

import importlib
from typing import Any, Mapping

__all__ = ["attribute"]


def attribute(package: str, table: Mapping[str, str], name: str) -> Any:
    """``name`` from the module ``table[name]`` names: a submodule of ``package``, or a
    full dotted path when it holds a dot; AttributeError for a name not in the table."""
    where = table.get(name)
    if where is None:
        raise AttributeError(f"module {package!r} has no attribute {name!r}")
    return getattr(importlib.import_module(where if "." in where else f"{package}.{where}"), name)
