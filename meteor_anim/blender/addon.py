"""The add-on's operators and menus (runs inside Blender; see docs/blender.md).

- ``import_scene.meteor_blade``: File > Import > Meteor Blade character;
- ``export_anim.meteor_blade``: File > Export > Meteor Blade move (the active action ->
  ``.amb`` frames and a ``.pos`` pose, through :func:`meteor_anim.inputs.import_files`);
- ``export_mesh.meteor_blade``: File > Export > Meteor Blade mesh (-> ``.skc``).

A bad input is one line in Blender's info area (an operator error) and nothing is
written: the library checks everything before its atomic writes.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, List

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from ..errors import MeteorError
from . import scene as S

__all__ = ["register", "unregister", "IMPORT_OT_meteor_blade", "EXPORT_OT_meteor_blade_move",
           "EXPORT_OT_meteor_blade_mesh"]


def _one_line(e: BaseException) -> str:
    return str(e).replace("\r", " ").replace("\n", " ")[:400]


def _report(op: Any, lines: List[str], level: str = "INFO") -> None:
    for ln in lines:
        op.report({level}, ln)


class IMPORT_OT_meteor_blade(bpy.types.Operator, ImportHelper):
    """Open a Meteor Blade character: skeleton, skinned textured mesh and every playable move"""

    bl_idname = "import_scene.meteor_blade"
    bl_label = "Import Meteor Blade character"
    bl_options = {"REGISTER", "UNDO"}
    filter_glob: StringProperty(default="*.bnc;*.skc;*.amb;*.pos", options={"HIDDEN"})  # type: ignore[valid-type]
    character: IntProperty(name="Character", default=-1, min=-1, max=999,  # type: ignore[valid-type]
                           description="Character number (-1: from the file's name, else the folder's first)")
    poses: StringProperty(name="Poses", default="",  # type: ignore[valid-type]
                          description="Pose ids like 0,20-22 (empty: every playable pose)")
    lod: EnumProperty(name="Mesh", default="full",  # type: ignore[valid-type]
                      items=[("full", "Full", "the full mesh"), ("800", "800", "about 800 triangles"),
                             ("300", "300", "about 300 triangles")])
    weapon: EnumProperty(name="Weapon", default="none",  # type: ignore[valid-type]
                         items=[("none", "None", "no weapon (weapons are not read yet)")])

    def execute(self, context: Any) -> Any:
        try:
            _, lines = S.load_character_into_scene(self.filepath, self.character, self.poses, self.lod, self.weapon)
        except MeteorError as e:
            self.report({"ERROR"}, _one_line(e))
            return {"CANCELLED"}
        self.report({"INFO"}, lines[0])
        _report(self, lines[1:], "WARNING")
        return {"FINISHED"}


class EXPORT_OT_meteor_blade_move(bpy.types.Operator, ExportHelper):
    """Write the active action as the game's frames (.amb) and a pose (.pos)"""

    bl_idname = "export_anim.meteor_blade"
    bl_label = "Export Meteor Blade move"
    filename_ext = ".amb"
    filter_glob: StringProperty(default="*.amb", options={"HIDDEN"})  # type: ignore[valid-type]
    pos: StringProperty(name="Pose table", default="", subtype="FILE_PATH",  # type: ignore[valid-type]
                        description="The .pos to add the pose to (empty: frames only)")
    pose_id: IntProperty(name="Pose id", default=-1, min=-1,  # type: ignore[valid-type]
                         description="-1: one past the highest id of the table")
    name: StringProperty(name="Name", default="",  # type: ignore[valid-type]
                         description="Pose name (empty: the action's pose table, else the action's name)")
    append_to: StringProperty(name="Append to", default="", subtype="FILE_PATH",  # type: ignore[valid-type]
                              description="An existing .amb whose frames are kept, the new ones after them "
                                          "(empty: the output itself when it exists)")
    replace: BoolProperty(name="Replace the .amb", default=False,  # type: ignore[valid-type]
                          description="Write a new .amb instead of appending to the existing one")

    def execute(self, context: Any) -> Any:
        from ..inputs import import_files
        try:
            obj = context.view_layer.objects.active
            sk, bnc = S.armature_skeleton(obj)
            ad = obj.animation_data
            action = ad.action if ad is not None else None
            if action is None:
                raise MeteorError(f"armature {obj.name!r} has no active action to export")
            rig = S.action_rig(obj, action, sk)
            # a character's .amb holds its other moves: an existing output is appended to
            append = self.append_to or (self.filepath if Path(self.filepath).is_file() and not self.replace else "")
            r = import_files(bnc, rig, self.filepath, pos=self.pos or None,
                             pose_id=None if self.pose_id < 0 else self.pose_id, name=self.name or None,
                             append_to=append or None, force=True)
        except MeteorError as e:
            self.report({"ERROR"}, _one_line(e))
            return {"CANCELLED"}
        _report(self, r["warnings"], "WARNING")
        carried = f"; carried {', '.join(r['carried'])}" if r["carried"] else ""
        self.report({"INFO"}, f"{Path(self.filepath).name}: frames {r['start']}..{r['end']} ({r['frames']} at "
                              f"{r['fps']} fps)" + (f", pose {r['pose']} in {Path(r['pos']).name}" if r["pos"] else "")
                    + carried)
        return {"FINISHED"}


class EXPORT_OT_meteor_blade_mesh(bpy.types.Operator, ExportHelper):
    """Write the selected skinned mesh as the game's .skc"""

    bl_idname = "export_mesh.meteor_blade"
    bl_label = "Export Meteor Blade mesh"
    filename_ext = ".skc"
    filter_glob: StringProperty(default="*.skc", options={"HIDDEN"})  # type: ignore[valid-type]
    max_influences: IntProperty(name="Most influences", default=5, min=1, max=32,  # type: ignore[valid-type]
                                description="Bone weights a vertex keeps (the game's meshes use up to 5)")

    def execute(self, context: Any) -> Any:
        from .. import _atomic
        from ..formats import skc as skc_mod
        from ..inputs.mesh import build_skc
        try:
            obj = context.view_layer.objects.active
            if obj is not None and obj.type == "ARMATURE":
                kids = [c for c in obj.children if c.type == "MESH"]
                obj = kids[0] if kids else None
            if obj is None or obj.type != "MESH":
                raise MeteorError("select the mesh (or its armature) to export")
            arm = obj.parent if obj.parent is not None and obj.parent.type == "ARMATURE" else next(
                (m.object for m in obj.modifiers if m.type == "ARMATURE" and m.object is not None), None)
            sk, _ = S.armature_skeleton(arm)
            skc, notes = build_skc(sk, S.mesh_arrays(obj, arm, sk), max_influences=self.max_influences,
                                   where=f"mesh {obj.name!r}")
            data = skc_mod.serialize(skc)
            skc_mod.parse(data, self.filepath, num_bones=sk.num_bones)
            _atomic.atomic_write_bytes(self.filepath, data, overwrite=True)
        except MeteorError as e:
            self.report({"ERROR"}, _one_line(e))
            return {"CANCELLED"}
        _report(self, notes, "WARNING")
        s = skc.skins
        self.report({"INFO"}, f"{Path(self.filepath).name}: {sum(k.num_vertices for k in s)} vertices, "
                              f"{sum(k.num_triangles for k in s)} triangles, {len(s)} skin(s)")
        return {"FINISHED"}


def _menu_import(self: Any, context: Any) -> None:
    self.layout.operator(IMPORT_OT_meteor_blade.bl_idname, text="Meteor Blade character")


def _menu_export(self: Any, context: Any) -> None:
    self.layout.operator(EXPORT_OT_meteor_blade_move.bl_idname, text="Meteor Blade move (.amb/.pos)")
    self.layout.operator(EXPORT_OT_meteor_blade_mesh.bl_idname, text="Meteor Blade mesh (.skc)")


_CLASSES = (IMPORT_OT_meteor_blade, EXPORT_OT_meteor_blade_move, EXPORT_OT_meteor_blade_mesh)


def register() -> None:
    for c in _CLASSES:
        bpy.utils.register_class(c)
    bpy.types.TOPBAR_MT_file_import.append(_menu_import)
    bpy.types.TOPBAR_MT_file_export.append(_menu_export)


def unregister() -> None:
    bpy.types.TOPBAR_MT_file_export.remove(_menu_export)
    bpy.types.TOPBAR_MT_file_import.remove(_menu_import)
    for c in reversed(_CLASSES):
        bpy.utils.unregister_class(c)
