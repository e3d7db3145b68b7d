"""Lazy package roots: every exported name resolves to its module's object (also after all
the package's submodules were imported, which binds their names on the package), and
unknown names fail."""
from __future__ import annotations

import importlib
import pkgutil
from types import ModuleType

import pytest

from meteor_anim import _lazy


@pytest.mark.parametrize("root", ["meteor_anim.model", "meteor_anim.play", "meteor_anim.outputs"])
def test_every_exported_name_resolves_to_the_object_of_its_module(root):
    pkg = importlib.import_module(root)
    for sub in pkgutil.iter_modules(pkg.__path__):   # as other code would, binding each on the package
        importlib.import_module(f"{root}.{sub.name}")
    for name in pkg.__all__:
        obj = getattr(pkg, name)
        assert not isinstance(obj, ModuleType), f"{root}.{name} is shadowed by its submodule"
        where = pkg._LAZY.get(name)
        if where is not None:
            home = importlib.import_module(where if "." in where else f"{root}.{where}")
            assert obj is getattr(home, name)
    with pytest.raises(AttributeError, match=f"{root}.*no_such_name"):
        getattr(pkg, "no_such_name")
    assert not hasattr(pkg, "no_such_name")


def test_attribute_takes_submodules_and_dotted_paths():
    table = {"SPACES": "meteor_anim.spaces", "GameFolder": "folder"}
    assert _lazy.attribute("meteor_anim.model", table, "GameFolder").__name__ == "GameFolder"
    assert "native" in _lazy.attribute("meteor_anim.model", table, "SPACES")
    with pytest.raises(AttributeError, match="'meteor_anim.model' has no attribute 'x'"):
        _lazy.attribute("meteor_anim.model", table, "x")
