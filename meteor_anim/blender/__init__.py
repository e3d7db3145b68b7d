"""The Blender add-on ``meteor_blade`` (docs/blender.md): :mod:`.rig` (what goes into a
scene, plain numpy), :mod:`.addon` (the operators; imports ``bpy``, so only inside
Blender), :mod:`.build` (``meteor-anim blender-addon``: the extension zip)."""
from __future__ import annotations

__all__: list = []
