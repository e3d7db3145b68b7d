"""meteor-anim: the characters of Meteor Blade (流星蝴蝶剑) outside the game.

Packages, in the one direction data flows:
``formats`` (files <-> typed objects) -> ``model`` (skeleton, clips, characters)
-> ``runtime`` (batched animation jobs) -> ``outputs`` (glTF, BVH, viewer);
``spaces`` converts between the native Z-up space and glTF/Unity at the edges.
"""
from __future__ import annotations

from .formats import FormatError, MeteorError, MissingDataError, OutputError, read, write

__version__ = "0.1.0"

__all__ = ["read", "write", "FormatError", "MeteorError", "MissingDataError", "OutputError",
           "GameFolder", "load_character", "__version__"]


def __getattr__(name: str):
    # Lazy so that `import meteor_anim` stays cheap for format-only users.
    if name == "GameFolder":
        from .model.folder import GameFolder
        return GameFolder
    if name == "load_character":
        from .model.character import load_character
        return load_character
    raise AttributeError(name)
