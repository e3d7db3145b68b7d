"""Exporters: glTF 2.0 / GLB and BVH, for one character or a whole game folder, CPU
previews and the browser viewer.

:mod:`.options` (what an export writes, ``--poses``), :mod:`.prepare` (clips after the
root-motion mode; the load-select-prepare step), :mod:`.pose_table` (the ``extras``
schema); the writers :mod:`.gltf`, :mod:`.bvh`; :mod:`.batch` runs them for one or all
characters with atomic, non-clobbering writes.  Everything stays in the native space
until the writers convert through :mod:`meteor_anim.spaces`.
"""
from __future__ import annotations

from typing import Any

from .. import _lazy
from .pose_table import EXTRAS_VERSION, _clean, pose_entry, pose_table   # eager: see _lazy


__all__ = ["FORMATS", "ROOT_MOTION_MODES", "ALPHA_MODES", "ExportOptions", "ExportClip", "parse_pose_list",
           "select_poses", "prepare_clips", "prepare_export", "Prepared", "pose_table", "pose_entry",
           "apply_root_motion", "root_displacements", "EXTRAS_VERSION", "MAX_POSE_IDS",
           "build_gltf", "export_gltf", "build_bvh", "export_bvh",
           "export_character", "export_folder", "ExportResult", "BatchResult", "output_paths"]

# Lazy: the writers pull in pygltflib and the batch machinery, which adds ~300 ms (measured:
# 0.48 s -> 0.78 s) to every CLI start, since the CLI reads the option tables; and the
# rest pulls in numpy and the model, which a command reading one .pos file never needs.
_LAZY = {"ALPHA_MODES": "options", "FORMATS": "options", "MAX_POSE_IDS": "options", "ROOT_MOTION_MODES": "options",
         "ExportOptions": "options", "parse_pose_list": "options", "select_poses": "options",
         "ExportClip": "prepare", "Prepared": "prepare", "prepare_clips": "prepare", "prepare_export": "prepare",
         "apply_root_motion": "meteor_anim.play.root_motion", "root_displacements": "meteor_anim.play.root_motion",
         "build_gltf": "gltf", "export_gltf": "gltf", "build_bvh": "bvh", "export_bvh": "bvh",
         "export_character": "batch", "export_folder": "batch", "ExportResult": "batch",
         "BatchResult": "batch", "output_paths": "batch"}


def __getattr__(name: str) -> Any:
    return _lazy.attribute(__name__, _LAZY, name)
