"""The skinned mesh of a glTF/GLB as :class:`~.mesh.MeshArrays` in native space.

The vertices are posed at the file's rest (each vertex by its joints' rest matrices times
their inverse bind matrices, as glTF skins them, so a mesh node's own transform does not
count) and converted from glTF's Y-up metres to the game's space (scale from the export's
``extras.meteor_anim``, else glTF's 0.05 m per unit).  Joints match the skeleton's nodes by
name (:func:`.retarget.normalize_name`).  A file exported by this project keeps the
``.skc``'s material table, skins, header and triangle order in the mesh's extras, and
comes back as the same ``.skc``.  Every index and count is checked against the file.
"""
from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np

from ..errors import FormatError, MeteorError, OutputError
from ..formats.skc import Material
from ..formats.skc_json import from_run_lengths, material_from_dict
from ..model.skeleton import Skeleton
from . import gltf as G
from .mesh import GAME_MAX_INFLUENCES, MeshArrays, SkinLayout, build_skc
from .retarget import normalize_name

#: a skin name as the .skc writes it: one word of printable bytes
_NAME = re.compile(r"^[^\x00-\x20\x7f-\xff{}]+$")

__all__ = ["read_gltf_mesh", "import_mesh_files", "MAX_MESH_VERTICES"]

#: most vertices (and triangles) read: the game's meshes have ~1,300; a million bounds memory
MAX_MESH_VERTICES = 1_000_000


class _Obj:
    """A JSON object read by attribute (a missing key is None), as _Buffers reads
    pygltflib's objects; building pygltflib's for every accessor costs ~1 s a GLB."""

    def __init__(self, d: Any) -> None:
        self.__dict__.update({str(k): v for k, v in d.items()} if isinstance(d, dict) else {})

    def __getattr__(self, name: str) -> Any:
        return None


class _Doc:
    def __init__(self, raw: Dict[str, Any]) -> None:
        self.buffers = [_Obj(b) for b in _l(raw.get("buffers"))]
        self.bufferViews = [_Obj(b) for b in _l(raw.get("bufferViews"))]
        self.accessors = [_Obj(b) for b in _l(raw.get("accessors"))]


def _marker(extras: Any) -> Optional[Dict[str, Any]]:
    m = _d(extras).get(G.MARKER)
    return m if isinstance(m, dict) and m.get("schema") == G.SCHEMA else None


def _d(v: Any) -> Dict[str, Any]:
    return v if isinstance(v, dict) else {}


def _l(v: Any) -> List[Any]:
    return v if isinstance(v, list) else []


def _raw(data: bytes, path: str) -> Tuple[Dict[str, Any], Optional[bytes]]:
    if data[:4] == b"glTF":
        js, blob = G._glb(data, path)
    else:
        js, blob = (data[3:] if data[:3] == b"\xef\xbb\xbf" else data), None
    try:
        doc = json.loads(js.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as e:
        raise FormatError(f"JSON: {str(e)[:120]}", path) from None
    if not isinstance(doc, dict):
        raise FormatError("JSON document is not an object", path)
    return doc, blob


def _world(scene: G.GltfScene) -> np.ndarray:
    """(N,4,4) rest world matrices of the file's nodes (glTF space, file units)."""
    from ..runtime import quat
    n = scene.num_nodes
    local = np.zeros((n, 4, 4))
    local[:, :3, :3] = np.asarray(quat.to_matrix(scene.rotations), np.float64) * scene.scales[:, None, :]
    local[:, :3, 3] = scene.translations
    local[:, 3, 3] = 1.0
    out = np.zeros_like(local)
    done = np.zeros(n, bool)
    for i in range(n):
        chain = []
        j = i
        while j >= 0 and not done[j]:
            chain.append(j)
            j = int(scene.parents[j])
        for k in reversed(chain):
            p = int(scene.parents[k])
            out[k] = local[k] if p < 0 else out[p] @ local[k]
            done[k] = True
    return out


def read_gltf_mesh(path: Union[str, "os.PathLike[str]"], skeleton: Skeleton) -> MeshArrays:
    """The first skinned mesh of ``path`` for ``skeleton`` (FormatError / MeteorError when
    the file has none, or weights name joints the skeleton lacks)."""
    from ..formats import read_bytes
    p = Path(path)
    if p.suffix.lower() not in (".glb", ".gltf"):
        raise MeteorError(f"{p}: a mesh is read from a .glb or .gltf file")
    data = read_bytes(p, G.MAX_GLTF_BYTES)
    where = str(p)
    raw, blob = _raw(data, where)
    # the node tree through the animation reader's checked parse, handed only what it needs
    # (the export's pose table in extras is 500 poses of JSON; its scale is all we read)
    head: Dict[str, Any] = {k: raw[k] for k in ("asset", "nodes") if k in raw}
    marker = _marker(raw.get("extras")) or next(
        (m for m in (_marker(_d(x).get("extras")) for x in _l(raw.get("scenes"))) if m), None)
    if marker is not None:
        head["extras"] = {G.MARKER: {"schema": G.SCHEMA, "scale": marker.get("scale")}}
    head["skins"] = [{"joints": _d(sk).get("joints")} for sk in _l(raw.get("skins"))]
    scene = G.parse(json.dumps(head).encode(), where, select=lambda names: [])
    nodes = _l(raw.get("nodes"))
    meshes = _l(raw.get("meshes"))
    skins = _l(raw.get("skins"))
    hits = [(i, nd) for i, nd in enumerate(nodes) if isinstance(nd, dict) and "mesh" in nd and "skin" in nd]
    if not hits:
        raise MeteorError(f"{p}: has no skinned mesh (a mesh node with a skin)")
    notes: List[str] = []
    if len(hits) > 1:
        notes.append(f"{p}: {len(hits)} skinned meshes; the first, node {hits[0][0]}, is read")
    node_i, nd = hits[0]
    m_i = G._int(nd["mesh"], f"node {node_i} mesh", 0, len(meshes) - 1, where)
    s_i = G._int(nd["skin"], f"node {node_i} skin", 0, len(skins) - 1, where)
    mesh, skin = meshes[m_i], skins[s_i]
    if not isinstance(mesh, dict) or not isinstance(skin, dict):
        raise FormatError(f"mesh {m_i} or skin {s_i} is not an object", where)
    joints_nodes = skin.get("joints")
    if not isinstance(joints_nodes, list) or not joints_nodes:
        raise FormatError(f"skin {s_i} has no joints", where)
    jn = np.array([G._int(j, f"skin {s_i} joint", 0, scene.num_nodes - 1, where) for j in joints_nodes], np.int64)
    doc = _Doc(raw)        # the buffers, views and accessors _Buffers reads, as attributes
    n_acc = len(raw.get("accessors") or [])
    bufs = G._Buffers(doc, blob, where, p.parent, list(range(n_acc)))
    ibm = np.tile(np.eye(4), (len(jn), 1, 1))
    if skin.get("inverseBindMatrices") is not None:
        m, _ = bufs.accessor(skin["inverseBindMatrices"], f"skin {s_i} inverseBindMatrices")
        if m.shape != (len(jn), 16):
            raise FormatError(f"skin {s_i}: inverseBindMatrices holds {m.shape[0]} x {m.shape[1]}, expected "
                              f"{len(jn)} MAT4", where)
        ibm = m.reshape(-1, 4, 4).transpose(0, 2, 1)          # column-major
    skin_mats = _world(scene)[jn] @ ibm                          # (J,4,4) rest skinning matrices
    # bound at its rest (an export, most files): identity, not the float32 inverse bind
    # matrices' noise (~1e-6 units, enough to round a 5-decimal position the wrong way)
    at_rest = np.abs(skin_mats - np.eye(4)).max(axis=(1, 2)) <= 1e-5 * max(1.0, float(np.abs(skin_mats[:, :3, 3]).max()))
    skin_mats[at_rest] = np.eye(4)
    prims = mesh.get("primitives")
    if not isinstance(prims, list) or not prims:
        raise FormatError(f"mesh {m_i} has no primitives", where)
    groups: Dict[tuple, int] = {}
    pos_l: List[np.ndarray] = []
    uv_l: List[np.ndarray] = []
    j_l: List[np.ndarray] = []
    w_l: List[np.ndarray] = []
    tri_l: List[np.ndarray] = []
    tmat_l: List[np.ndarray] = []
    mat_of_prim: List[Any] = []
    base = 0
    for k, pr in enumerate(prims):
        pw = f"mesh {m_i} primitive {k}"
        if not isinstance(pr, dict) or not isinstance(pr.get("attributes"), dict):
            raise FormatError(f"{pw} has no attributes", where)
        if pr.get("mode", 4) != 4:
            raise MeteorError(f"{p}: {pw} is not triangles (mode {pr.get('mode')}); only triangles are imported")
        at = pr["attributes"]
        if "POSITION" not in at or "JOINTS_0" not in at or "WEIGHTS_0" not in at:
            raise FormatError(f"{pw} lacks POSITION, JOINTS_0 or WEIGHTS_0 (not a skinned mesh)", where)
        for a in ("POSITION", "TEXCOORD_0", "JOINTS_0", "WEIGHTS_0", "JOINTS_1", "WEIGHTS_1"):
            if a in at:
                G._int(at[a], f"{pw} attribute {a}", 0, max(n_acc - 1, 0), where)
        if ("JOINTS_1" in at) != ("WEIGHTS_1" in at):
            raise FormatError(f"{pw}: JOINTS_1 and WEIGHTS_1 come together", where)
        key = tuple(at.get(a) for a in ("POSITION", "TEXCOORD_0", "JOINTS_0", "WEIGHTS_0", "JOINTS_1", "WEIGHTS_1"))
        if key not in groups:
            pos, _ = bufs.accessor(at["POSITION"], f"{pw} POSITION")
            if pos.shape[1] != 3 or len(pos) > MAX_MESH_VERTICES:
                raise FormatError(f"{pw} POSITION: {pos.shape[0]} x {pos.shape[1]}, expected at most "
                                  f"{MAX_MESH_VERTICES} VEC3", where)
            v = len(pos)
            if "TEXCOORD_0" in at:
                uv, _ = bufs.accessor(at["TEXCOORD_0"], f"{pw} TEXCOORD_0")
                if uv.shape != (v, 2):
                    raise FormatError(f"{pw} TEXCOORD_0 holds {uv.shape}, expected ({v}, 2)", where)
                uv = np.column_stack([uv[:, 0], 1.0 - uv[:, 1]])      # glTF's top-left origin -> the .skc's
            else:
                uv = np.zeros((v, 2))
                notes.append(f"{p}: {pw} has no UVs; written as 0 0")
            js, ws = [], []
            for s in range(2):
                if f"JOINTS_{s}" not in at:
                    continue
                jj, _ = bufs.accessor(at[f"JOINTS_{s}"], f"{pw} JOINTS_{s}")
                ww, norm = bufs.accessor(at[f"WEIGHTS_{s}"], f"{pw} WEIGHTS_{s}")
                if jj.shape != (v, 4) or ww.shape != (v, 4):
                    raise FormatError(f"{pw} JOINTS_{s}/WEIGHTS_{s}: expected ({v}, 4) each", where)
                if norm:        # normalized UNSIGNED_BYTE / UNSIGNED_SHORT weights
                    ct = _d(_l(raw.get("accessors"))[at[f"WEIGHTS_{s}"]]).get("componentType")
                    ww = ww / {5121: 255.0, 5123: 65535.0}.get(ct if isinstance(ct, int) else 0, 1.0)
                if (jj < 0).any() or (jj >= len(jn)).any() or (jj != np.round(jj)).any():
                    raise FormatError(f"{pw} JOINTS_{s}: an index outside the skin's {len(jn)} joints", where)
                js.append(jj.astype(np.int64))
                ws.append(ww)
            jv, wv = np.concatenate(js, axis=1), np.concatenate(ws, axis=1)
            mats = np.einsum("vk,vkij->vij", wv / wv.sum(axis=1, keepdims=True).clip(1e-12), skin_mats[jv])
            world = np.einsum("vij,vj->vi", mats, np.column_stack([pos, np.ones(v)]))[:, :3]
            groups[key] = base
            pos_l.append(world)
            uv_l.append(uv)
            j_l.append(jn[jv])
            w_l.append(wv)
            base += v
        v0 = groups[key]
        nv = len(pos_l[list(groups).index(key)])
        if pr.get("indices") is None:
            idx = np.arange(nv, dtype=np.float64)[:, None]
        else:
            idx, _ = bufs.accessor(pr["indices"], f"{pw} indices")
        if idx.shape[1] != 1 or len(idx) % 3 or (idx < 0).any() or (idx >= nv).any():
            raise FormatError(f"{pw} indices: not triangles of its {nv} vertices", where)
        tri = idx[:, 0].astype(np.int64).reshape(-1, 3) + v0
        if sum(int(len(t)) for t in tri_l) + len(tri) > MAX_MESH_VERTICES:
            raise MeteorError(f"{p}: more than {MAX_MESH_VERTICES} triangles")
        tri_l.append(tri)
        mat_of_prim.append(pr.get("material"))
        tmat_l.append(np.full(len(tri), k, np.int64))
    positions_gltf = np.concatenate(pos_l)
    scale = _scale(scene)
    from .. import spaces
    positions = np.asarray(spaces.convert_positions(positions_gltf, "gltf", "native", scale), np.float64)
    tri = np.concatenate(tri_l)
    prim_of_tri = np.concatenate(tmat_l)
    # joints -> skeleton nodes by name
    lut = {normalize_name(nm): i for i, nm in enumerate(skeleton.names)}
    file_names = [scene.names[int(j)] for j in jn]
    node_of_joint = np.array([lut.get(normalize_name(nm), -1) for nm in file_names], np.int64)
    joints = np.concatenate([np.asarray(j, np.int64) for j in j_l])
    weights = np.concatenate(w_l)
    jidx = np.searchsorted(np.sort(jn), joints)   # file node -> its place in the skin
    order_j = np.argsort(jn)
    place = order_j[np.clip(jidx, 0, len(jn) - 1)]
    nodes_v = node_of_joint[place]
    missing = (weights > 0) & (nodes_v < 0)
    if missing.any():
        names = sorted({file_names[int(k)] for k in place[missing].tolist()})
        raise MeteorError(f"{p}: weights on joints the skeleton has no node for: {', '.join(names[:8])}")
    materials, tmat, layout, header = _materials(raw, mesh, m_i, mat_of_prim, prim_of_tri, tri, where, notes)
    if layout is not None and tmat is not None:
        tri = _restore_order(tri, prim_of_tri, tmat)
    else:
        tmat = _prim_materials(mat_of_prim, prim_of_tri)
    return MeshArrays(positions, np.concatenate(uv_l), tri, tmat, np.where(nodes_v < 0, 0, nodes_v),
                      np.where(nodes_v < 0, 0.0, weights), materials, layout, header, notes)


def _scale(scene: G.GltfScene) -> float:
    m = scene.marker()
    s = m.get("scale") if isinstance(m, dict) else None
    if isinstance(s, (int, float)) and not isinstance(s, bool) and np.isfinite(s) and s > 0:
        return float(s)
    from ..spaces import DEFAULT_GLTF_SCALE
    return DEFAULT_GLTF_SCALE


def _prim_materials(mat_of_prim: List[Any], prim_of_tri: np.ndarray) -> np.ndarray:
    """Triangle materials when the file keeps no .skc table: one per distinct glTF material."""
    ids: Dict[Any, int] = {}
    per_prim = [ids.setdefault(m if isinstance(m, int) else None, len(ids)) for m in mat_of_prim]
    return np.asarray(per_prim, np.int64)[prim_of_tri]


def _restore_order(tri: np.ndarray, prim_of_tri: np.ndarray, tmat: np.ndarray) -> np.ndarray:
    """The .skc's triangle order: the export wrote them grouped by material, stable."""
    out = np.empty_like(tri)
    out[np.argsort(tmat, kind="stable")] = tri
    return out


def _materials(raw: Dict[str, Any], mesh: Dict[str, Any], m_i: int, mat_of_prim: List[Any], prim_of_tri: np.ndarray,
               tri: np.ndarray, where: str, notes: List[str]
               ) -> Tuple[List[Material], Optional[np.ndarray], Optional[List[SkinLayout]], Optional[List[str]]]:
    """(materials, triangle materials or None, skins or None, header or None): the export's
    .skc table when the mesh keeps one that fits the primitives, else one material per glTF
    material (its extras, or its texture's name and alpha mode)."""
    ex = mesh.get("extras")
    skc = ex.get(G.MARKER, {}).get("skc") if isinstance(ex, dict) and isinstance(ex.get(G.MARKER), dict) else None
    gmats = _l(raw.get("materials"))
    if isinstance(skc, dict):
        w = f"{where}: meshes[{m_i}].extras.{G.MARKER}.skc"
        if not isinstance(skc.get("materials"), list):
            raise FormatError(f"{w}.materials: expected a list of materials")
        table = [material_from_dict(d, f"{w}.materials[{i}]") for i, d in enumerate(skc["materials"])]
        tmat = from_run_lengths(skc.get("triangle_materials"), f"{w}.triangle_materials", len(tri))
        counts = np.bincount(tmat, minlength=len(table)) if len(tmat) else np.zeros(0, np.int64)
        used = [m for m in range(len(counts)) if counts[m]]
        per_prim = np.bincount(prim_of_tri, minlength=len(mat_of_prim))
        fits = (len(tmat) == len(tri) and len(used) == len(mat_of_prim) and (tmat < len(table)).all()
                and all(int(per_prim[k]) == int(counts[m]) for k, m in enumerate(used)))
        if fits:
            layout = None
            sk = skc.get("skins")
            if isinstance(sk, list) and sk:
                ok = all(isinstance(s, dict) and isinstance(s.get("name"), str) and _NAME.match(s["name"])
                         and all(isinstance(s.get(k), int) and not isinstance(s.get(k), bool) and s[k] >= 0
                                 for k in ("vertices", "triangles", "materials")) for s in sk)
                if not ok:
                    raise FormatError(f"{w}.skins: each needs a name (one word) and vertices, triangles and "
                                      "materials counts")
                layout = [SkinLayout(s["name"], s["vertices"], s["triangles"], s["materials"]) for s in sk]
            hd = skc.get("header")
            header = None
            if isinstance(hd, list) and all(isinstance(h, str) and (not h.strip() or h.lstrip().startswith("#"))
                                            and "\n" not in h and "\r" not in h and all(ord(c) < 256 for c in h)
                                            for h in hd):
                header = list(hd)
            return table, tmat, layout, header
        notes.append(f"{w}: does not fit the mesh's primitives (edited); materials taken from the primitives")
    out: List[Material] = []
    seen: Dict[Any, int] = {}
    for m in mat_of_prim:
        key = m if isinstance(m, int) else None
        if key in seen:
            continue
        seen[key] = len(out)
        gm = gmats[key] if isinstance(key, int) and 0 <= key < len(gmats) and isinstance(gmats[key], dict) else {}
        mex = _d(gm.get("extras")).get(G.MARKER)
        if isinstance(mex, dict) and "texture" in mex:
            d = dict(mex)
            pbr = _d(gm.get("pbrMetallicRoughness"))
            bc = pbr.get("baseColorFactor")
            if "diffuse" not in d and isinstance(bc, list) and len(bc) == 4:
                d["diffuse"] = bc[:3]
            if "emissive" not in d and isinstance(gm.get("emissiveFactor"), list):
                d["emissive"] = gm["emissiveFactor"]
            out.append(material_from_dict(d, f"{where}: materials[{key}].extras.{G.MARKER}"))
        else:
            out.append(_plain_material(raw, gm))
    return out, None, None, None


def _plain_material(raw: Dict[str, Any], gm: Dict[str, Any]) -> Material:
    """A material from a foreign glTF: its base colour texture's image name, cut-out when
    its alpha mode is MASK or BLEND, two-sided when doubleSided."""
    tex = "NULL"
    pbr = _d(gm.get("pbrMetallicRoughness"))
    ti = _d(pbr.get("baseColorTexture")).get("index")
    textures = _l(raw.get("textures"))
    images = _l(raw.get("images"))
    if isinstance(ti, int) and 0 <= ti < len(textures) and isinstance(textures[ti], dict):
        src = textures[ti].get("source")
        if isinstance(src, int) and 0 <= src < len(images) and isinstance(images[src], dict):
            im = images[src]
            uri = im.get("uri")
            name = Path(uri).name if isinstance(uri, str) and not uri.startswith("data:") else im.get("name")
            if isinstance(name, str) and name.strip() and all(32 <= ord(c) < 256 for c in name):
                tex = name if "." in name else name + ".tga"
    bc = pbr.get("baseColorFactor")
    diffuse = tuple(float(c) for c in bc[:3]) if isinstance(bc, list) and len(bc) == 4 and all(
        isinstance(c, (int, float)) for c in bc) else (1.0, 1.0, 1.0)
    opacity = float(bc[3]) if isinstance(bc, list) and len(bc) == 4 and isinstance(bc[3], (int, float)) else 1.0
    alpha = gm.get("alphaMode") in ("MASK", "BLEND")
    return Material(tex, diffuse=diffuse, opacity=opacity, option="ALPHA" if alpha else "NONE",  # type: ignore[arg-type]
                    two_side=bool(gm.get("doubleSided", False)))


def import_mesh_files(skeleton_path: Union[str, "os.PathLike[str]"], mesh_file: Union[str, "os.PathLike[str]"],
                      out: Union[str, "os.PathLike[str]"], *, force: bool = False,
                      max_influences: int = GAME_MAX_INFLUENCES) -> Dict[str, Any]:
    """``meteor-anim import-mesh``: the skinned mesh of ``mesh_file`` (glTF/GLB) as the
    ``.skc`` ``out`` for the skeleton ``skeleton_path``; returns the summary."""
    from .. import _atomic, formats
    from ..formats import skc as skc_mod
    out = Path(out)
    if out.suffix.lower() != ".skc":
        raise MeteorError(f"{out}: the output must be a .skc file")
    if out.exists() and not force:
        raise OutputError(f"{out} exists; pass --force to replace it")
    if Path(skeleton_path).suffix.lower() != ".bnc":
        raise MeteorError(f"{skeleton_path}: the skeleton must be a .bnc file")
    sk = Skeleton.from_bnc(formats.read(skeleton_path))
    arrays = read_gltf_mesh(mesh_file, sk)
    skc, notes = build_skc(sk, arrays, max_influences=max_influences, where=str(mesh_file))
    try:
        data = skc_mod.serialize(skc)
    except ValueError as e:        # a name or header the .skc cannot hold
        raise MeteorError(f"{mesh_file}: cannot be written as a .skc: {e}") from None
    back = skc_mod.parse(data, out, num_bones=sk.num_bones)      # what is written reads back
    if not out.parent.is_dir() and str(out.parent):
        raise OutputError(f"{out}: cannot write: folder {out.parent} does not exist")
    _atomic.atomic_write_bytes(out, data, overwrite=force)
    return {"skc": str(out), "skins": len(back.skins), "vertices": sum(s.num_vertices for s in back.skins),
            "triangles": sum(s.num_triangles for s in back.skins),
            "materials": sum(len(s.materials) for s in back.skins),
            "max_influences": max((s.max_influences for s in back.skins), default=0),
            "textures": sorted({m.texture for s in back.skins for m in s.materials if m.has_texture}),
            "notes": notes}
