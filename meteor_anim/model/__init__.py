"""What the runtime needs, built once from format objects: skeleton, mesh, clips, characters."""
from __future__ import annotations

from typing import Any

from .. import _lazy

__all__ = ["Character", "load_character", "Clip", "ClipError", "build_clip", "GameFolder", "Mesh",
           "Skeleton", "PoseTiming", "TimingTable", "NotPlayableError", "Weapon", "GameModel",
           "load_weapon", "load_model"]

# Lazy, so that importing one light module of the package (``model.folder`` for the CLI's
# option tables) does not import numpy and every model module: measured, that was most
# of a ``meteor-anim info FILE.pos`` start-up.
_LAZY = {"Character": "character", "load_character": "character", "TimingTable": "clock", "Clip": "clip",
         "ClipError": "clip", "build_clip": "clip", "GameFolder": "folder", "Mesh": "mesh", "Skeleton": "skeleton",
         "NotPlayableError": "timing", "PoseTiming": "timing", "Weapon": "weapon",
         "GameModel": "weapon", "load_weapon": "weapon", "load_model": "weapon"}


def __getattr__(name: str) -> Any:
    return _lazy.attribute(__name__, _LAZY, name)
