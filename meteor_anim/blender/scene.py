"""The character in a Blender scene and back (runs inside Blender: imports ``bpy``).

:func:`load_character_into_scene` builds the armature (one bone per node, the game's
hierarchy), the skinned textured mesh and one action per playable pose (keys at the pose's
key times on the game's clock, 30 fps scene, linear), with the pose table on each action;
:func:`action_rig` turns an action back into a :class:`~meteor_anim.inputs.source.SampledRig`
for the library's importer, and :func:`mesh_arrays` a mesh into
:class:`~meteor_anim.inputs.mesh.MeshArrays`.  The numbers are :mod:`.rig`'s.
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

import bpy  # noqa: F401  (inside Blender)
from mathutils import Euler, Matrix, Quaternion

from ..errors import MeteorError
from ..formats.skc_json import material_from_dict, material_to_dict
from ..inputs.mesh import MeshArrays, SkinLayout
from ..inputs.source import MARKER_PROPERTY, SampledRig
from ..model.character import Character, load_character
from ..model.clip import SOURCE_FILES
from ..model.folder import GameFolder
from ..model.skeleton import Skeleton
from . import rig

__all__ = ["GAME_FPS", "load_character_into_scene", "action_rig", "mesh_arrays", "find_character",
           "TABLE_PROPERTY", "BNC_PROPERTY"]

#: the game's clock (docs/timing.md): 30 frames a second
GAME_FPS = 30
#: custom properties the add-on keeps (the .bnc the armature is, the file-level table)
BNC_PROPERTY = "meteor_anim_bnc"
TABLE_PROPERTY = "meteor_anim_table"
SKC_PROPERTY = "meteor_anim_skc"
MATERIAL_PROPERTY = "meteor_anim_material"
_CHAR_FILE = re.compile(r"^p(\d+)(?:_(?:800|300))?\.(bnc|skc|amb|pos)$", re.I)


def find_character(filepath: str, character: int) -> Tuple[GameFolder, int]:
    """(folder, character number) from a game folder or any of a character's files."""
    p = Path(filepath)
    if not p.exists():
        raise MeteorError(f"{p}: no such file or folder")
    folder = GameFolder(p if p.is_dir() else p.parent)
    if p.is_file() and not folder.textures and p.parent.parent != p.parent:
        # a character's file in the game's characters/ folder: the textures are beside it
        up = GameFolder(p.parent.parent)
        if up.textures and set(folder.characters) <= set(up.characters):
            folder = up
    if not folder.characters:
        raise MeteorError(f"{folder.path}: no characters found (no p<N>.bnc/.skc/.amb/.pos files)")
    if character >= 0:
        return folder, character
    m = _CHAR_FILE.match(p.name) if p.is_file() else None
    if m:
        return folder, int(m.group(1))
    return folder, next(iter(folder.characters))


def _unplayable(ch: Character) -> List[str]:
    """Why poses are not playable, counted by reason."""
    reasons: Dict[str, int] = {}
    total = 0
    for p in ch.poses or []:
        if ch.is_playable(p):
            continue
        total += 1
        if p.source is None or p.start is None or p.end is None:
            why = "are empty"
        elif ch.sources.get(p.source) is None:
            why = f"need {SOURCE_FILES.get(p.source, f'source {p.source}')}, not found"
        else:
            why = "have frames their file does not hold"
        reasons[why] = reasons.get(why, 0) + 1
    if not total:
        return []
    n = len(ch.poses or [])
    return [f"{total} of {n} poses are not playable: " + "; ".join(f"{k} {w}" for w, k in reasons.items())]


def _armature(name: str, sk: Skeleton, scale: float) -> Any:
    arm = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, arm)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    rot, pos = rig.rest_world(sk, scale)
    length = rig.bone_length(sk, scale)
    bpy.ops.object.mode_set(mode="EDIT")
    bones: List[Any] = []
    for i, nm in enumerate(sk.names):
        eb = arm.edit_bones.new(nm)
        eb.head = (0.0, 0.0, 0.0)
        eb.tail = (0.0, float(length[i]), 0.0)
        m = Quaternion([float(x) for x in rot[i]]).to_matrix().to_4x4()
        m.translation = [float(x) for x in pos[i]]
        eb.matrix = m
        p = int(sk.parents[i])
        if p >= 0:
            eb.parent = bones[p]
        eb.use_connect = False
        eb.use_deform = sk.kinds[i] == "bone"
        bones.append(eb)
    bpy.ops.object.mode_set(mode="OBJECT")
    for i, nm in enumerate(sk.names):
        arm.bones[nm]["meteor_kind"] = sk.kinds[i]
        pb = obj.pose.bones[nm]
        pb.rotation_mode = "QUATERNION"
    return obj


def _material(mm: Any, index: int) -> Any:
    """A Blender material as the game draws it: the texture unlit-looking (roughness 1), an
    ``Option ALPHA`` texture as a cut-out (alpha > 0.5), back faces for ``TwoSide``."""
    m = mm.material
    mat = bpy.data.materials.new(f"{index} {m.texture}")
    mat.use_nodes = True
    nt = mat.node_tree
    bsdf = next(n for n in nt.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Roughness"].default_value = 1.0
    bsdf.inputs["Base Color"].default_value = (*[float(c) for c in m.diffuse], 1.0)
    mat.use_backface_culling = not bool(m.two_side)
    mat[MATERIAL_PROPERTY] = json.dumps(material_to_dict(m))
    if mm.texture_path is not None:
        tex = nt.nodes.new("ShaderNodeTexImage")
        tex.image = bpy.data.images.load(str(mm.texture_path), check_existing=True)
        nt.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
        if mm.alpha_blend:
            cut = nt.nodes.new("ShaderNodeMath")
            cut.operation = "GREATER_THAN"
            cut.inputs[1].default_value = 0.5
            nt.links.new(tex.outputs["Alpha"], cut.inputs[0])
            nt.links.new(cut.outputs[0], bsdf.inputs["Alpha"])
            if hasattr(mat, "surface_render_method"):
                mat.surface_render_method = "DITHERED"
            mat.blend_method = "CLIP" if "CLIP" in {i.identifier for i in
                                                     mat.bl_rna.properties["blend_method"].enum_items} else "HASHED"
    return mat


def _mesh(ch: Character, arm_obj: Any, scale: float) -> Optional[Any]:
    m = ch.mesh
    if m is None:
        return None
    sk = ch.skeleton
    name = f"p{ch.number}_mesh"
    me = bpy.data.meshes.new(name)
    v, t = m.num_vertices, len(m.triangles)
    me.vertices.add(v)
    me.vertices.foreach_set("co", (m.positions.astype(np.float64) * scale).ravel())
    me.loops.add(3 * t)
    me.loops.foreach_set("vertex_index", m.triangles.astype(np.int32).ravel())
    me.polygons.add(t)
    me.polygons.foreach_set("loop_start", np.arange(0, 3 * t, 3, dtype=np.int32))
    me.polygons.foreach_set("loop_total", np.full(t, 3, np.int32))
    me.polygons.foreach_set("material_index", m.triangle_materials.astype(np.int32))
    uv = me.uv_layers.new(name="UVMap")
    uv.data.foreach_set("uv", m.uvs[m.triangles.ravel()].astype(np.float64).ravel())   # both bottom-left
    # no me.validate(): it deletes faces over the same corners, and p0.skc has two such
    # pairs (both sides of a face); the .skc must come back with them
    me.update(calc_edges=True)
    for i, mm in enumerate(m.materials):
        me.materials.append(_material(mm, i))
    me[SKC_PROPERTY] = json.dumps({"header": list(m.header), "skins": [list(s) for s in m.skins]})
    obj = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(obj)
    obj.parent = arm_obj
    mod = obj.modifiers.new("Armature", "ARMATURE")
    mod.object = arm_obj
    groups = {}
    for node in np.unique(m.joints[m.weights > 0]).tolist():
        groups[node] = obj.vertex_groups.new(name=sk.names[node])
    for vi in range(v):
        for k in range(m.joints.shape[1]):
            w = float(m.weights[vi, k])
            if w > 0:
                groups[int(m.joints[vi, k])].add([vi], w, "ADD")
    return obj


def _fcurves(action: Any, names: List[str], frames: np.ndarray, qb: np.ndarray, tb: np.ndarray) -> None:
    """Linear keys of every node: rotation_quaternion (w x y z) and location."""
    k = len(frames)
    for i, nm in enumerate(names):
        for path, vals in (("rotation_quaternion", qb[:, i]), ("location", tb[:, i])):
            for c in range(vals.shape[1]):
                fc = action.fcurves.new(f'pose.bones["{nm}"].{path}', index=c, action_group=nm)
                fc.keyframe_points.add(k)
                co = np.empty((k, 2))
                co[:, 0], co[:, 1] = frames, vals[:, c]
                fc.keyframe_points.foreach_set("co", co.ravel())
                fc.keyframe_points.foreach_set("interpolation", np.ones(k, np.int32))   # 1 = LINEAR
                fc.update()


def _markers(action: Any, entry: Dict[str, Any], fps: float) -> List[Tuple[str, float]]:
    """(name, frame) of the loop and every Attack / NextPose / Drag window (their key times)."""
    out: List[Tuple[str, float]] = []
    lp = entry.get("loop")
    if isinstance(lp, dict) and lp.get("start_time") is not None:
        out += [("loop start", lp["start_time"]), ("loop end", lp["end_time"])]
    for key, label in (("attacks", "attack"), ("next_poses", "NextPose"), ("drags", "drag")):
        for j, b in enumerate(entry.get(key) or []):
            if b.get("start_time") is not None:
                out += [(f"{label} {j} start", b["start_time"]), (f"{label} {j} end", b["end_time"])]
    res = []
    for nm, t in out:
        f = float(rig.key_frames(np.array([t]), fps)[0])
        mk = action.pose_markers.new(nm)
        mk.frame = int(round(f))
        res.append((nm, f))
    return res


def load_character_into_scene(filepath: str, character: int = -1, poses: str = "", lod: str = "full",
                              weapon: str = "none") -> Tuple[Any, List[str]]:
    """Build character ``character`` of ``filepath`` into the current scene; returns the
    armature object and the report lines (actions made, poses not playable and why)."""
    from ..outputs.options import parse_pose_list, select_poses
    from ..outputs.pose_table import pose_table
    if weapon not in ("none", ""):
        raise MeteorError(f"weapon {weapon!r}: weapons are not available yet (only 'none')")
    folder, number = find_character(filepath, int(character))
    ch = load_character(folder, number, None if lod in ("", "full") else lod)
    sk = ch.skeleton
    bnc = folder.character(number).bnc
    try:
        wanted = parse_pose_list(poses) if poses.strip() else None
    except ValueError as e:
        raise MeteorError(f"poses {poses!r}: {e}") from None
    chosen, warns = select_poses(ch, wanted)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = GAME_FPS, 1.0
    scale = rig.scale_of()
    if bpy.context.object is not None and bpy.context.object.mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")
    arm = _armature(f"p{number}", sk, scale)
    arm[BNC_PROPERTY] = str(bnc)
    _mesh(ch, arm, scale)
    table = pose_table(ch, {p.id: i for i, p in enumerate(chosen)}, fmt="blender", scale=scale, root_motion="keep")
    head = {k: v for k, v in table.items() if k != "poses"}
    head["poses"] = [{"id": e["id"]} for e in table["poses"]]
    by_id = {e["id"]: e for e in table["poses"]}
    ad = arm.animation_data_create()
    first = None
    last_frame = float(rig.FIRST_FRAME)
    for p in chosen:
        clip = ch.clip(p.id)
        qb, tb = rig.basis_from_local(sk, clip.rotations, clip.translations, scale)
        frames = rig.key_frames(clip.key_times, GAME_FPS)
        act = bpy.data.actions.new(f"{p.id} {p.name or ''}".strip())
        act.use_fake_user = True
        _fcurves(act, sk.names, frames, qb, tb)
        entry = by_id[p.id]
        act[MARKER_PROPERTY] = json.dumps(entry, ensure_ascii=False)
        act[TABLE_PROPERTY] = json.dumps(head, ensure_ascii=False)
        for key, val in (("pose_id", p.id), ("Start", p.start), ("End", p.end), ("LoopStart", p.loop_start),
                         ("LoopEnd", p.loop_end), ("link", p.link)):
            if val is not None:
                act[key] = int(val)
        act["NextPose"] = len(p.next_poses)
        _markers(act, entry, GAME_FPS)
        track = ad.nla_tracks.new()
        track.name = act.name
        track.strips.new(act.name, rig.FIRST_FRAME, act)
        track.mute = True
        if first is None:
            first = act
            last_frame = float(frames[-1])
    if first is not None:
        ad.action = first
        scene.frame_start = rig.FIRST_FRAME
        scene.frame_end = int(math.ceil(last_frame))
        scene.timeline_markers.clear()
        for mk in first.pose_markers:
            scene.timeline_markers.new(mk.name, frame=mk.frame)
    report = [f"character {number}: {len(chosen)} actions at {GAME_FPS} fps, {sk.num_nodes} bones "
              f"({sk.num_bones} bones, {sk.num_dummies} dummies)" + ("" if ch.mesh is None else
                                                                     f", mesh of {ch.mesh.num_vertices} vertices")]
    notes = list(dict.fromkeys(n for n in ch.notes if "texture" in n))
    return arm, report + _unplayable(ch) + warns + notes


# ---------------------------------------------------------------------------------------
# back to the game
# ---------------------------------------------------------------------------------------
def armature_skeleton(obj: Any) -> Tuple[Skeleton, str]:
    """The skeleton an armature was made from (its .bnc), and that path."""
    from .. import formats
    if obj is None or obj.type != "ARMATURE" or BNC_PROPERTY not in obj:
        raise MeteorError("the active object is not a Meteor Blade armature (import a character first)")
    bnc = str(obj[BNC_PROPERTY])
    sk = Skeleton.from_bnc(formats.read(bnc))
    missing = [n for n in sk.names if n not in obj.data.bones]
    if missing:
        raise MeteorError(f"bones missing from the armature {obj.name!r}: {', '.join(missing[:8])}")
    return sk, bnc


_PATH = re.compile(r'^pose\.bones\["((?:[^"\\]|\\.)*)"\]\.(\w+)$')


def action_rig(obj: Any, action: Any, sk: Skeleton) -> SampledRig:
    """The action as a rig the importer samples: every channel evaluated by Blender at any
    time (scene frames at the scene's rate), turned into native local poses (:mod:`.rig`)."""
    scene = bpy.context.scene
    rate = scene.render.fps / scene.render.fps_base
    curves: Dict[Tuple[str, str], Dict[int, Any]] = {}
    foreign = set()
    for fc in action.fcurves:
        m = _PATH.match(fc.data_path)
        if not m:
            continue
        bone, prop = m.group(1), m.group(2)
        if bone not in obj.pose.bones:
            foreign.add(bone)
        curves.setdefault((bone, prop), {})[fc.array_index] = fc
    if foreign:
        raise MeteorError(f"action {action.name!r} moves bones the armature does not have (another skeleton?): "
                          f"{', '.join(sorted(foreign)[:8])}")
    f0, f1 = (float(x) for x in action.frame_range)
    modes = [obj.pose.bones[n].rotation_mode for n in sk.names]
    if any(md == "AXIS_ANGLE" for md in modes):
        raise MeteorError(f"action {action.name!r}: axis-angle bones are not read; use quaternion or Euler rotation")

    def value(bone: str, prop: str, c: int, f: float, default: float) -> float:
        fc = curves.get((bone, prop), {}).get(c)
        return float(fc.evaluate(f)) if fc is not None else default

    def sample(times: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        n = sk.num_nodes
        qb = np.zeros((len(times), n, 4))
        tb = np.zeros((len(times), n, 3))
        for k, t in enumerate(np.asarray(times, np.float64).tolist()):
            f = f0 + t * rate
            for i, nm in enumerate(sk.names):
                md = modes[i]
                if md == "QUATERNION":
                    q = [value(nm, "rotation_quaternion", c, f, 1.0 if c == 0 else 0.0) for c in range(4)]
                else:
                    e = Euler([value(nm, "rotation_euler", c, f, 0.0) for c in range(3)], md)
                    q = list(e.to_quaternion())
                qb[k, i] = q
                tb[k, i] = [value(nm, "location", c, f, 0.0) for c in range(3)]
        ln = np.linalg.norm(qb, axis=-1, keepdims=True)
        qb = np.where(ln > 1e-12, qb / np.where(ln > 1e-12, ln, 1.0), np.array([1.0, 0, 0, 0]))
        return rig.local_from_basis(sk, qb, tb, rig.scale_of())

    entry = table = None
    if MARKER_PROPERTY in action:
        try:
            entry = json.loads(str(action[MARKER_PROPERTY]))
            table = json.loads(str(action[TABLE_PROPERTY])) if TABLE_PROPERTY in action else None
        except ValueError as e:
            raise MeteorError(f"action {action.name!r}: custom property {MARKER_PROPERTY} is not JSON ({e})") from None
    return SampledRig(f"Blender action {action.name!r}", action.name, list(sk.names), sk.parents.copy(),
                      sk.rest_rotations.astype(np.float64), sk.rest_translations.astype(np.float64),
                      (f1 - f0) / rate, float(rate), sample, entry, table)


def mesh_arrays(obj: Any, arm: Any, sk: Skeleton) -> MeshArrays:
    """A mesh object bound to the armature as native arrays: vertices at the armature's rest
    (the mesh's own coordinates, relative to the armature), one vertex per distinct UV of a
    vertex (a UV seam splits it, as the .skc has one UV a vertex), polygons as triangles."""
    me = obj.data
    scale = rig.scale_of()
    rel = arm.matrix_world.inverted() @ obj.matrix_world
    v = len(me.vertices)
    flat_co = np.empty(v * 3)
    me.vertices.foreach_get("co", flat_co)
    co = flat_co.reshape(v, 3)
    m = np.array(rel)
    co = co @ m[:3, :3].T + m[:3, 3]
    me.calc_loop_triangles()
    t = len(me.loop_triangles)
    if t == 0:
        raise MeteorError(f"mesh {obj.name!r} has no faces")
    tri_loops = np.empty(t * 3, np.int32)
    me.loop_triangles.foreach_get("loops", tri_loops)
    tmat = np.empty(t, np.int32)
    me.loop_triangles.foreach_get("material_index", tmat)
    loop_vert = np.empty(len(me.loops), np.int32)
    me.loops.foreach_get("vertex_index", loop_vert)
    if me.uv_layers.active is not None:
        flat = np.empty(len(me.loops) * 2)
        me.uv_layers.active.data.foreach_get("uv", flat)
        uvl = flat.reshape(-1, 2)
    else:
        uvl = np.zeros((len(me.loops), 2))
    # one .skc vertex per (Blender vertex, UV), in Blender's vertex order (a seam's copies
    # right after the vertex); a vertex on no face is kept, with UV 0 0
    keys = np.round(uvl, 6)
    per_v: List[List[Tuple[float, float]]] = [[] for _ in range(v)]
    for lp in np.unique(tri_loops).tolist():
        key = (float(keys[lp, 0]), float(keys[lp, 1]))
        if key not in per_v[int(loop_vert[lp])]:
            per_v[int(loop_vert[lp])].append(key)
    index: Dict[Tuple[int, float, float], int] = {}
    src_v_l: List[int] = []
    uv_new: List[Tuple[float, float]] = []
    for vi in range(v):
        for key in per_v[vi] or [(0.0, 0.0)]:
            index[(vi, key[0], key[1])] = len(src_v_l)
            src_v_l.append(vi)
            uv_new.append(key)
    loop_new = np.zeros(len(me.loops), np.int64)
    for lp in np.unique(tri_loops).tolist():
        loop_new[lp] = index[(int(loop_vert[lp]), float(keys[lp, 0]), float(keys[lp, 1]))]
    src_v = np.array(src_v_l, np.int64)
    exact_uv = np.zeros((len(src_v), 2))
    for lp in np.unique(tri_loops).tolist():
        exact_uv[loop_new[lp]] = uvl[lp]
    tri = loop_new[tri_loops].reshape(t, 3)
    # weights: vertex groups named as the skeleton's nodes
    lut = {nm: i for i, nm in enumerate(sk.names)}
    group_node = {g.index: lut.get(g.name, -1) for g in obj.vertex_groups}
    k = max([len(vx.groups) for vx in me.vertices] + [1])
    jj = np.zeros((v, k), np.int64)
    ww = np.zeros((v, k))
    ignored = set()
    for vi, vx in enumerate(me.vertices):
        for c, g in enumerate(vx.groups):
            node = group_node.get(g.group, -1)
            if node < 0:
                ignored.add(obj.vertex_groups[g.group].name)
                continue
            jj[vi, c], ww[vi, c] = node, g.weight
    mats = []
    for i, slot in enumerate(me.materials):
        if slot is not None and MATERIAL_PROPERTY in slot:
            mats.append(material_from_dict(json.loads(str(slot[MATERIAL_PROPERTY])), f"material {slot.name!r}"))
        else:
            mats.append(_plain_material(slot))
    if not mats:
        from ..formats.skc import Material
        mats = [Material("NULL")]
    tmat = np.minimum(tmat, len(mats) - 1)
    layout = header = None
    if SKC_PROPERTY in me:
        rec = json.loads(str(me[SKC_PROPERTY]))
        header = rec.get("header")
        layout = [SkinLayout(str(s[0]), int(s[1]), int(s[2]), int(s[3])) for s in rec.get("skins") or []] or None
    notes = [f"mesh {obj.name!r}: vertex groups that are no node of the skeleton are left out: "
             f"{', '.join(sorted(ignored)[:8])}"] if ignored else []
    return MeshArrays(co[src_v] / scale, exact_uv, tri, tmat, jj[src_v], ww[src_v], mats, layout, header, notes)


def _plain_material(mat: Any) -> Any:
    """A material the add-on did not make: its first image texture's file name, cut-out when
    its alpha is used, two-sided unless back faces are culled."""
    from ..formats.skc import Material
    tex = "NULL"
    alpha = False
    if mat is not None and mat.use_nodes:
        for n in mat.node_tree.nodes:
            if n.type == "TEX_IMAGE" and n.image is not None:
                name = Path(n.image.filepath or n.image.name).name
                if name and all(32 <= ord(c) < 256 for c in name):
                    tex = name
                alpha = any(lk.from_socket.name == "Alpha" for lk in mat.node_tree.links if lk.from_node == n)
                break
    two = bool(mat is not None and not mat.use_backface_culling)
    return Material(tex, option="ALPHA" if alpha else "NONE", two_side=two)
