"""Lazy re-exports for package roots: a name is imported from its module on first use.

A root whose eager imports would cost every CLI start measurable time (numpy, the model,
pygltflib) lists its names in a ``_LAZY`` table and defines
``def __getattr__(name): return _lazy.attribute(__name__, _LAZY, name)`` (PEP 562).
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
