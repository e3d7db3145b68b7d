"""Run inside Blender's Python (the ``bpy`` module) by tests/blender: install the add-on
zip the way a user does, then run the scenarios and print one JSON line of measurements.

Usage: python _scenarios.py ADDON.zip GAME_DIR WORK_DIR
"""
from __future__ import annotations

import json
import shutil
import sys
import traceback
from pathlib import Path

import numpy as np


class _Absent:
    """Blender's Python has neither numba nor Pillow: make them absent here too."""

    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("numba", "llvmlite", "PIL"):
            raise ImportError(f"{name} is not in Blender's Python")
        return None


sys.meta_path.insert(0, _Absent())

import bpy  # noqa: E402

ZIP, GAME, WORK = (Path(a) for a in sys.argv[1:4])
OUT: dict = {}


def op_error(fn, **kw):
    """The one-line report of an operator that must fail (None if it did not)."""
    try:
        fn(**kw)
    except RuntimeError as e:
        return str(e).strip()
    return None


def world_positions(arm, action, frame):
    arm.animation_data.action = action
    f = int(np.floor(frame))
    bpy.context.scene.frame_set(f, subframe=float(frame - f))
    return np.array([list(arm.matrix_world @ pb.matrix.translation) for pb in arm.pose.bones])


def fresh():
    """An empty scene (factory settings would disable the add-on)."""
    for coll in (bpy.data.objects, bpy.data.meshes, bpy.data.armatures, bpy.data.actions, bpy.data.materials,
                 bpy.data.images):
        for item in list(coll):
            coll.remove(item)


def main() -> None:
    r = bpy.ops.extensions.package_install_files(filepath=str(ZIP), repo="user_default", enable_on_install=True)
    OUT["installed"] = sorted(r)
    import importlib
    mod = importlib.import_module("bl_ext.user_default.meteor_blade.meteor_anim")
    OUT["library_from_zip"] = str(Path(mod.__file__).resolve()).startswith(str(Path(bpy.utils.user_resource("EXTENSIONS")).resolve()))
    from bl_ext.user_default.meteor_blade.meteor_anim.model.character import load_character
    from bl_ext.user_default.meteor_blade.meteor_anim.play.character import sample_world
    from bl_ext.user_default.meteor_blade.meteor_anim.runtime import get_backend
    OUT["backend"] = get_backend()
    OUT["numba_imported"] = "numba" in sys.modules
    OUT["pil_imported"] = "PIL" in sys.modules
    chars = GAME / "characters"
    # ---- import P0 and P1; world positions against the library at several key times
    for n in (0, 1):
        fresh()
        msgs = bpy.ops.import_scene.meteor_blade(filepath=str(chars / f"P{n}.pos"))
        ch = load_character(str(GAME), n)
        arm = bpy.data.objects[f"p{n}"]
        worst, checked = 0.0, 0
        for act in list(bpy.data.actions)[:6]:
            pid = int(act["pose_id"])
            clip = ch.clip(pid)
            kt = clip.key_times
            # every key is a frame of the file (the whole pose, also after a loop, which the
            # game's clock would not reach): the raw frame; keys on the clock up to LoopEnd too
            end = len(kt) - 1 if clip.loop is None else clip.loop[1] - clip.frame_numbers[0]
            for k in sorted({0, len(kt) // 3, len(kt) // 2, len(kt) - 1}):
                t = float(kt[k])
                _, want = sample_world(ch, frame=int(clip.frame_numbers[k]), source=clip.source, space="blender")
                got = world_positions(arm, act, 1 + t * 30)
                names = [pb.name for pb in arm.pose.bones]
                order = [ch.skeleton.names.index(nm) for nm in names]
                worst = max(worst, float(np.abs(got - want[order]).max()))
                if k < end:
                    _, clock = sample_world(ch, pose=pid, time=t, space="blender")
                    worst = max(worst, float(np.abs(got - clock[order]).max()))
                checked += 1
        OUT[f"p{n}"] = {"actions": len(bpy.data.actions), "bones": len(arm.pose.bones), "checked": checked,
                        "worst_m": worst, "fps": bpy.context.scene.render.fps,
                        "meshes": len(bpy.data.meshes), "images": len(bpy.data.images),
                        "nla_tracks": len(arm.animation_data.nla_tracks),
                        "names": [a.name for a in bpy.data.actions][:40],
                        "markers": {a.name: [m.name for m in a.pose_markers] for a in bpy.data.actions},
                        "cutout": any(any(nd.type == "MATH" for nd in m.node_tree.nodes)
                                      for m in bpy.data.materials if m.use_nodes),
                        "pose_props": {k: bpy.data.actions[0].get(k) for k in ("pose_id", "Start", "End", "LoopStart",
                                                                                 "LoopEnd")}}
    # ---- export an action back (P1, still the scene): frames equal the original's
    from bl_ext.user_default.meteor_blade.meteor_anim import formats
    arm = bpy.data.objects["p1"]
    ch = load_character(str(GAME), 1)
    export = {}
    for act in bpy.data.actions:
        if act.get("pose_id") in (0, 140):
            pid = int(act["pose_id"])
            arm.animation_data.action = act
            out = WORK / f"back{pid}.amb"
            pos = WORK / f"back{pid}.pos"
            bpy.ops.export_anim.meteor_blade(filepath=str(out), pos=str(pos), pose_id=600 + pid)
            back = formats.read(out)
            table = formats.read(pos)
            clip = ch.clip(pid)
            p = table.get(600 + pid)
            idx = back.frame_indices(np.arange(p.start, p.end + 1))
            orig_p = ch.pose(pid)
            src = ch.sources[1]
            oidx = src.frame_indices(np.arange(orig_p.start, orig_p.end + 1))
            export[pid] = {"frames": int(len(idx)), "orig_frames": int(len(oidx)),
                           "rot": float(np.abs(np.abs(np.einsum("fbi,fbi->fb", back.rotations[idx], src.rotations[oidx])) - 1).max()),
                           "root": float(np.abs(back.root_positions[idx] - src.root_positions[oidx]).max()),
                           "dummy": float(np.abs(back.dummy_positions[idx] - src.dummy_positions[oidx]).max()),
                           "loop": [p.loop_start, p.loop_end], "orig_loop": [orig_p.loop_start, orig_p.loop_end],
                           "segments": len(p.segments) == len(orig_p.segments),
                           "offset": p.start - orig_p.start,
                           "loop_shifted": None if orig_p.loop_start is None else
                           [orig_p.loop_start + p.start - orig_p.start, orig_p.loop_end + p.start - orig_p.start]}
    OUT["export"] = export
    # exporting into an existing .amb appends (its frames kept byte for byte); the table gains the pose
    before = (WORK / "back0.amb").read_bytes()
    arm.animation_data.action = next(a for a in bpy.data.actions if a.get("pose_id") == 140)
    bpy.ops.export_anim.meteor_blade(filepath=str(WORK / "back0.amb"), pos=str(WORK / "back0.pos"))
    after = (WORK / "back0.amb").read_bytes()
    OUT["append"] = {"kept": after[17:len(before)] == before[17:], "frames": formats.read(WORK / "back0.amb").num_frames,
                     "before": formats.read_bytes(WORK / "back0.amb", 1 << 30) is not None and
                     int.from_bytes(before[13:17], "little"),
                     "poses": [p.id for p in formats.read(WORK / "back0.pos").poses]}
    # ---- a 24 fps scene: resampled with a warning, no frame dropped
    # the pose re-timed for a 24 fps scene (as Blender's glTF importer does): same seconds
    src_act = next(a for a in bpy.data.actions if a.get("pose_id") == 140)
    act = src_act.copy()
    for fc in act.fcurves:
        for kp in fc.keyframe_points:
            kp.co.x = 1 + (kp.co.x - 1) * 24 / 30
    arm.animation_data.action = act
    bpy.context.scene.render.fps = 24
    out24 = WORK / "back24.amb"
    import io
    import contextlib
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        bpy.ops.export_anim.meteor_blade(filepath=str(out24))
    f0, f1 = act.frame_range
    b24 = formats.read(out24)
    orig = ch.sources[1]
    p140 = ch.pose(140)
    oidx = orig.frame_indices(np.arange(p140.start, p140.end + 1))
    idx = b24.frame_indices(np.arange(1, b24.num_frames))     # frame 0 is the rest pose
    OUT["fps24"] = {"frames": int(len(idx)), "orig_frames": int(len(oidx)), "action_frames": [f0, f1],
                    "rot": float(np.abs(np.abs(np.einsum("fbi,fbi->fb", b24.rotations[idx], orig.rotations[oidx]))
                                        - 1).max()) if len(idx) == len(oidx) else None,
                    "log": buf.getvalue()}
    bpy.context.scene.render.fps = 30
    # ---- the path: an export through Blender's own glTF importer and exporter in a
    # 24 fps scene (its last key lands between two 30 fps frames); import-anim runs outside
    glb = WORK / "p1_pose0.glb"
    if glb.exists():
        fresh()
        bpy.context.scene.render.fps = 24
        bpy.ops.import_scene.gltf(filepath=str(glb))
        OUT["gltf24_range"] = list(bpy.data.actions[0].frame_range)
        bpy.ops.export_scene.gltf(filepath=str(WORK / "blender24.glb"), export_format="GLB")
        bpy.context.scene.render.fps = 30
        fresh()
        bpy.ops.import_scene.meteor_blade(filepath=str(chars / "P1.pos"), poses="0")
        arm = bpy.data.objects["p1"]
        act = bpy.data.actions[0]
    # ---- bad inputs: one line, nothing written
    bad = {}
    bad["no_characters"] = op_error(bpy.ops.import_scene.meteor_blade, filepath=str(WORK))
    nobnc = WORK / "nobnc"
    nobnc.mkdir(exist_ok=True)
    shutil.copy(chars / "P1.pos", nobnc / "P1.pos")
    bad["no_skeleton"] = op_error(bpy.ops.import_scene.meteor_blade, filepath=str(nobnc / "P1.pos"))
    amb_before = (WORK / "back0.amb").read_bytes()
    pos_before = (WORK / "back0.pos").read_bytes()
    # an action of another skeleton
    other = bpy.data.actions.new("other")
    other.fcurves.new('pose.bones["NotABone"].location', index=0).keyframe_points.insert(1, 0.0)
    arm.animation_data.action = other
    bad["other_skeleton"] = op_error(bpy.ops.export_anim.meteor_blade, filepath=str(WORK / "back0.amb"),
                                     pos=str(WORK / "back0.pos"))
    # bones missing from the armature
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    arm.data.edit_bones.remove(arm.data.edit_bones["d_wpnL"] if "d_wpnL" in arm.data.edit_bones else arm.data.edit_bones[-1])
    bpy.ops.object.mode_set(mode="OBJECT")
    arm.animation_data.action = act
    bad["bones_missing"] = op_error(bpy.ops.export_anim.meteor_blade, filepath=str(WORK / "back0.amb"),
                                    pos=str(WORK / "back0.pos"))
    bad["unchanged"] = (WORK / "back0.amb").read_bytes() == amb_before and (WORK / "back0.pos").read_bytes() == pos_before
    OUT["bad"] = bad
    # ---- the mesh back: P0 imported, exported, equal to the original .skc
    fresh()
    bpy.ops.import_scene.meteor_blade(filepath=str(chars / "p0.skc"), poses="0")
    bpy.context.view_layer.objects.active = bpy.data.objects["p0_mesh"]
    bpy.ops.export_mesh.meteor_blade(filepath=str(WORK / "p0_back.skc"))
    a = formats.read(chars / "p0.skc")
    b = formats.read(WORK / "p0_back.skc")
    sa, sb = a.skins[0], b.skins[0]
    from bl_ext.user_default.meteor_blade.meteor_anim.formats.skc import _used_influences
    ab, aw = _used_influences(sa)
    bb, bw = _used_influences(sb)
    # an edited mesh: a vertex weighted to 7 bones; written with 5, a note says so
    mesh = bpy.data.objects["p0_mesh"]
    for g in list(mesh.vertex_groups)[:7]:
        g.add([0], 0.2, "REPLACE")
    import io
    import contextlib
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        bpy.ops.export_mesh.meteor_blade(filepath=str(WORK / "p0_edited.skc"))
    ed = formats.read(WORK / "p0_edited.skc").skins[0]
    OUT["mesh_edited"] = {"log": buf.getvalue(), "max_influences": ed.max_influences,
                          "sum": float(ed.influence_weights[0].sum())}
    OUT["mesh"] = {"skins": [len(a.skins), len(b.skins)], "vertices": [sa.num_vertices, sb.num_vertices],
                   "pos": float(np.abs(sa.vertices - sb.vertices).max()) if sa.num_vertices == sb.num_vertices else None,
                   "uv": float(np.abs(sa.uvs - sb.uvs).max()) if sa.num_vertices == sb.num_vertices else None,
                   "triangles": bool(np.array_equal(sa.triangles, sb.triangles)),
                   "tri_materials": bool(np.array_equal(sa.triangle_materials, sb.triangle_materials)),
                   "bones": bool(ab.shape == bb.shape and np.array_equal(ab, bb)),
                   "weights": float(np.abs(aw - bw).max()) if aw.shape == bw.shape else None,
                   "materials": [m.texture for m in sb.materials] == [m.texture for m in sa.materials],
                   "header": b.header == a.header, "name": sb.name == sa.name}


if __name__ == "__main__":
    try:
        main()
    except Exception:
        OUT["crash"] = traceback.format_exc()
    print("RESULT " + json.dumps(OUT, ensure_ascii=False, default=str))
