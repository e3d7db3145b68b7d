"""meteor-anim: the characters of Meteor Blade (流星蝴蝶剑) outside the game.

Layers, each importing only those before it (docs/architecture.md):
``errors``, ``_atomic`` -> ``runtime`` (batched array jobs) -> ``spaces`` (native Z up <->
glTF/Unity) -> ``formats`` (files <-> typed objects) -> ``model`` (skeleton, clips,
characters) -> ``play`` (the action player) -> ``motion`` (controller, world) ->
``outputs`` (glTF, BVH, previews, viewer) | ``inputs`` (importers) | ``synthetic`` -> ``cli``.
"""
from __future__ import annotations

from .formats import FormatError, MeteorError, MissingDataError, OutputError, read, write

__version__ = "0.1.0"

__all__ = ["read", "write", "FormatError", "MeteorError", "MissingDataError", "OutputError",
           "GameFolder", "load_character", "__version__"]


def __getattr__(name: str):
    # Lazy so that `import meteor_anim` stays cheap for format-only users (measured: 33 ms,
    # against 620 ms once model pulls in the runtime's compiled kernels).
    if name == "GameFolder":
        from .model.folder import GameFolder
        return GameFolder
    if name == "load_character":
        from .model.character import load_character
        return load_character
    raise AttributeError(name)
