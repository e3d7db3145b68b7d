"""Importers: animations made elsewhere (glTF/GLB, BVH) into the game's ``.amb`` frames and
``.pos`` poses, the inverse of :mod:`meteor_anim.outputs`.  See docs/authoring.md."""
from __future__ import annotations

from .importer import DEFAULT_FPS, ImportedAnimation, dummy_tags, import_animation, import_files
from .retarget import load_bone_map, normalize_name
from .source import ANIM_EXTENSIONS, MAX_IMPORT_FRAMES, MAX_JOINT_FRAMES, MAX_SECONDS

__all__ = ["import_animation", "import_files", "ImportedAnimation", "dummy_tags", "DEFAULT_FPS",
           "load_bone_map", "normalize_name", "ANIM_EXTENSIONS", "MAX_SECONDS", "MAX_IMPORT_FRAMES", "MAX_JOINT_FRAMES"]
