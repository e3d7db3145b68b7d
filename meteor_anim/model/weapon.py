"""Weapons and scene objects: a ``.gmb``/``.gmc`` mesh with its ``.des``, built once into
drawable parts and dummies, and a :class:`Weapon` (one weapon item: one model per hand).

How the remake builds one (``Assets/Meteor/ResLoader/WeaponLoader.cs``
``GenerateWeaponModel``, about lines 414-660 for ``.gmc`` and 670-900 for ``.gmb``; game
behaviour notes section 10):

* the ``.gmc`` is used when present, else the ``.gmb``; the ``.des`` is needed either way;
* the first *scene-objects* items of the ``.des`` (the mesh file's declared count) are the
  meshes, matched **by index**, placed at identity under the holder; an object with
  ``visible=0`` is a helper (a hit box), kept but not drawn; an object whose name ends in
  ``Box`` is drawn and is a hit box too;
* the other items are dummies, placed at their ``.des`` position and rotation, each value
  rounded **down** to 4 decimals (``DESLoader.cs`` lines 85-94, in float32);
* the trail runs between ``d_wpnRS`` and ``d_wpnRE`` (``d_wpnLS``/``d_wpnLE`` on the left),
  found by name in any letter case (``NodeHelper.Find``).

Everything stays in native space (the remake's axis swap is the native -> Unity conversion
of :mod:`meteor_anim.spaces`).  Placing the weapon on a character is
:mod:`meteor_anim.play.weapons`.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, List, Optional, Tuple, Union

import numpy as np

from .. import formats
from ..errors import MeteorError
from ..formats._geometry import Shader
from ..formats.des import DesFile
from .folder import GameFolder, ModelFiles
from .mesh import vertex_normals
from .weapon_table import WeaponItem, item_for_model, own_weapon, weapon_item

__all__ = ["ModelPart", "ModelDummy", "ModelMaterial", "GameModel", "Weapon", "build_model", "load_model",
           "load_weapon", "default_weapon_name", "choose_weapon", "load_file_model", "floor4", "TRAIL_DUMMIES", "HANDS"]

#: side -> (trail start dummy, trail end dummy)
TRAIL_DUMMIES = {"R": ("d_wpnRS", "d_wpnRE"), "L": ("d_wpnLS", "d_wpnLE")}
#: side -> the character's hand dummy the weapon hangs under
HANDS = {"R": "d_wpnR", "L": "d_wpnL"}


def floor4(values: "np.typing.ArrayLike") -> np.ndarray:
    """Round down to 4 decimals in float32, as ``Mathf.FloorToInt(10000 * v) / 10000f``."""
    v = np.asarray(values, dtype=np.float32)
    return (np.floor(np.float32(10000) * v) / np.float32(10000)).astype(np.float32)


@dataclass(eq=False)
class ModelPart:
    """One mesh object, ready to draw (native space, at identity under the model)."""

    name: str
    positions: np.ndarray         #: (V,3) float32
    normals: np.ndarray           #: (V,3) float32 (recomputed from the faces, as the remake's RecalculateNormals)
    uvs: np.ndarray               #: (V,2) float32 as written
    colors: np.ndarray            #: (V,4) uint8
    triangles: np.ndarray         #: (T,3) int32, file order
    triangle_shaders: np.ndarray  #: (T,) int32 shader index (-1 or out of range: untextured)
    visible: bool = True          #: False for ``visible=0`` helpers
    hit_box: bool = False         #: a collider in the remake (``visible=0`` or a name ending in ``Box``)

    @property
    def num_vertices(self) -> int:
        return len(self.positions)

    def bounds(self) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        """(min, max) corners of the part's vertices, or None for an empty part."""
        if not self.num_vertices:
            return None
        return self.positions.min(axis=0), self.positions.max(axis=0)


@dataclass(eq=False)
class ModelDummy:
    """A ``.des`` dummy: a named point with a rotation under the model (floored to 4 decimals)."""

    name: str
    position: np.ndarray          #: (3,) float32
    rotation: np.ndarray          #: (4,) float32 w x y z, normalised (identity when all zero)


@dataclass(eq=False)
class ModelMaterial:
    """A shader of the mesh with the texture file found for it (None: none or not found)."""

    shader: Shader
    texture: Optional[str]
    texture_path: Optional[Path]


@dataclass(eq=False)
class GameModel:
    """A weapon or scene-object model: parts, dummies and materials."""

    name: str
    parts: List[ModelPart]
    dummies: List[ModelDummy]
    materials: List[ModelMaterial]
    mesh_path: Optional[Path] = None
    des_path: Optional[Path] = None
    notes: List[str] = field(default_factory=list)

    def dummy(self, name: str) -> Optional[ModelDummy]:
        """The dummy called ``name`` in any letter case (``D_wpnRS`` in some files)."""
        low = name.lower()
        return next((d for d in self.dummies if d.name.lower() == low), None)

    def trail(self, side: str) -> Optional[Tuple[ModelDummy, ModelDummy]]:
        """(start, end) trail dummies for hand ``side`` ("R"/"L"), or None when absent."""
        a, b = (self.dummy(n) for n in TRAIL_DUMMIES[side])
        return None if a is None or b is None else (a, b)

    @property
    def drawn(self) -> List[ModelPart]:
        return [p for p in self.parts if p.visible and p.num_vertices and len(p.triangles)]

    @property
    def num_vertices(self) -> int:
        return sum(p.num_vertices for p in self.parts)

    def bounds(self) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        bs = [b for b in (p.bounds() for p in self.parts) if b is not None]
        if not bs:
            return None
        return np.min([b[0] for b in bs], axis=0), np.max([b[1] for b in bs], axis=0)


def _rotation(q) -> np.ndarray:
    r = floor4(np.asarray(q, dtype=np.float32))
    n = float(np.linalg.norm(r))
    return (r / n).astype(np.float32) if n > 0 else np.array([1, 0, 0, 0], np.float32)


def build_model(name: str, mesh, des: DesFile, resolve_texture: Callable[[str], Optional[Path]],
                mesh_path: Optional[Path] = None, des_path: Optional[Path] = None) -> GameModel:
    """Build a model from a parsed mesh (:class:`GmbFile` or :class:`GmcFile`) and its ``.des``."""
    declared = mesh.declared[0] if isinstance(mesh.declared, tuple) else mesh.declared.get("objects", 0)
    n_mesh = max(int(declared), 0)
    notes: List[str] = []
    mats = []
    for sh in mesh.shaders:
        tex = mesh.textures[sh.texture] if 0 <= sh.texture < len(mesh.textures) else None
        path = resolve_texture(tex) if tex else None
        if tex and path is None:
            notes.append(f"{name}: texture {tex} not found (drawn grey)")
        mats.append(ModelMaterial(sh, tex, path))
    parts: List[ModelPart] = []
    dummies: List[ModelDummy] = []
    for i, item in enumerate(des.items):
        if i < n_mesh:
            if i < len(mesh.objects):
                o = mesh.objects[i]      # by index: the names often differ (w1_5: wpnLD02 / 1.obj33S01)
                pos = np.asarray(o.positions, np.float32)
                tri = np.asarray(o.faces, np.int32)
                parts.append(ModelPart(item.name, pos, vertex_normals(pos, tri), np.asarray(o.uvs, np.float32),
                                       np.asarray(o.colors, np.uint8), tri, np.asarray(o.materials, np.int32),
                                       item.visible, (not item.visible) or item.name.endswith("Box")))
            else:
                notes.append(f"{name}: the mesh lacks object {i} ({item.name!r}) that the .des names; kept empty")
                e3 = np.zeros((0, 3), np.float32)
                parts.append(ModelPart(item.name, e3, e3, np.zeros((0, 2), np.float32), np.zeros((0, 4), np.uint8),
                                       np.zeros((0, 3), np.int32), np.zeros(0, np.int32), item.visible,
                                       (not item.visible) or item.name.endswith("Box")))
        else:
            dummies.append(ModelDummy(item.name, floor4(item.position), _rotation(item.quaternion)))
    if len(mesh.objects) > len(des.items):
        notes.append(f"{name}: {len(mesh.objects) - len(des.items)} mesh object(s) beyond the .des items "
                     "are not shown (the remake builds the .des items only)")
    return GameModel(name, parts, dummies, mats, mesh_path, des_path, notes)


def load_model(folder: Union[str, os.PathLike, GameFolder], name: str) -> GameModel:
    """Load weapon or object model ``name`` (``w7_15``, ``BBox01``; any letter case) from a
    game folder: the ``.gmc`` when present, else the ``.gmb``, with its ``.des``."""
    gf = folder if isinstance(folder, GameFolder) else GameFolder(folder)
    mf: ModelFiles = gf.model(name)
    if mf.des is None:
        raise MeteorError(f"{gf.path}: model {mf.name} has no .des (the game needs one: WeaponLoader.cs "
                          "about 303-317)")
    mesh_path = mf.mesh
    assert mesh_path is not None      # gf.model checked
    return build_model(mf.name, formats.read(mesh_path), formats.read(mf.des), gf.texture, mesh_path, mf.des)


def load_file_model(path: Union[str, os.PathLike]) -> GameModel:
    """A model from one ``.gmb``/``.gmc`` file and the ``.des`` beside it (same stem, any case)."""
    p = Path(path)
    return load_model(GameFolder(p.parent), p.stem)


@dataclass(eq=False)
class Weapon:
    """One weapon item in the hands: a model for the right hand, the left, or both."""

    name: str
    right: Optional[GameModel] = None
    left: Optional[GameModel] = None
    item: Optional[WeaponItem] = None
    pose: int = 0                     #: the item's weapon pose (0, 1 = A, 2 = B)

    def hands(self) -> List[Tuple[str, GameModel]]:
        """[(side, model)] for the hands that hold something, right first."""
        return [(s, m) for s, m in (("R", self.right), ("L", self.left)) if m is not None]

    @property
    def models(self) -> List[str]:
        return [m.name for _, m in self.hands()]

    @property
    def notes(self) -> List[str]:
        return [n for _, m in self.hands() for n in m.notes]

    def describe(self) -> dict:
        """What exports and sidecars say about the weapon (JSON-ready)."""
        return {"name": self.name, "models": self.models,
                "hands": {s: m.name for s, m in self.hands()},
                "item": None if self.item is None else self.item.id,
                "item_name": None if self.item is None else self.item.name,
                "type": None if self.item is None else self.item.type, "weapon_pose": self.pose}


def choose_weapon(folder: GameFolder, character: int, spec: Optional[str]) -> Optional[Weapon]:
    """The weapon an export, render or viewer shows: ``"none"`` (or None) = empty hands,
    ``"default"`` = the character's own (:func:`default_weapon_name`; none when the table
    gives none or its files are absent), else a name or item id for :func:`load_weapon`."""
    if spec is None or spec.lower() == "none":
        return None
    if spec.lower() == "default":
        name = default_weapon_name(folder, character)
        return None if name is None else load_weapon(folder, name)
    return load_weapon(folder, spec)


def _side_of(model: str, item: Optional[WeaponItem], pose: int) -> str:
    if item is not None:
        left, right = item.models(pose)
        if left and left.lower() == model.lower():
            return "L"
        if right and right.lower() == model.lower():
            return "R"
    return "L" if model.lower().endswith("l") and len(model) > 1 and model[-2].isdigit() else "R"


def load_weapon(folder: Union[str, os.PathLike, GameFolder], spec: Union[str, int], pose: Optional[int] = None
                ) -> Weapon:
    """A weapon by model name (``w7_15``; one of a pair, ``W8_0l``, brings the pair), by pair
    name (``w8_0``: the ``l``/``r`` or ``a``/``b`` models), or by weapon-item id (``541`` or
    ``"item:541"``); ``pose`` picks an item's weapon pose (default: the one the name is in,
    else 0).  MeteorError naming close names when nothing matches."""
    gf = folder if isinstance(folder, GameFolder) else GameFolder(folder)
    item: Optional[WeaponItem] = None
    text = str(spec).strip()
    if isinstance(spec, int) or text.lower().startswith("item:") or text.isdigit():
        item = weapon_item(int(text.split(":", 1)[-1]))
        wpose = 0 if pose is None else pose
        names = [n for n in item.models(wpose) if n]
        if not names:
            raise MeteorError(f"weapon item {item.id} ({item.name}) names no model for weapon pose {wpose}")
        return _from_item(gf, item, wpose, item.name)
    stem = os.path.splitext(text)[0] if os.path.splitext(text)[1].lower() in (".gmb", ".gmc", ".des") else text
    hit = item_for_model(stem)
    if hit is not None:
        item, in_pose = hit
        wpose = in_pose if pose is None else pose
        left, right = item.models(wpose)
        if left and right:           # a pair: both hands
            return _from_item(gf, item, wpose, stem)
    if stem.lower() in gf.models and gf.models[stem.lower()].mesh is not None:
        model = load_model(gf, stem)
        side = _side_of(stem, item, 0 if pose is None else pose)
        w = Weapon(model.name, item=item, pose=0 if pose is None else pose)
        setattr(w, "right" if side == "R" else "left", model)
        return w
    pair = [stem + s for s in ("r", "l", "b", "a")]
    found = [n for n in pair if n.lower() in gf.models]
    if found:
        r = next((n for n in found if n[-1] in "rb"), None)
        ll = next((n for n in found if n[-1] in "la"), None)
        return Weapon(stem, right=load_model(gf, r) if r else None, left=load_model(gf, ll) if ll else None,
                      item=item)
    gf.model(stem)                    # raises with close names
    raise MeteorError(f"no weapon {spec!r}")  # pragma: no cover - gf.model raised


def _from_item(gf: GameFolder, item: WeaponItem, pose: int, name: str) -> Weapon:
    left, right = item.models(pose)
    w = Weapon(name, item=item, pose=pose)
    if right:
        w.right = load_model(gf, right)
    if left:
        w.left = load_model(gf, left)
    return w


def default_weapon_name(folder: GameFolder, character: int) -> Optional[str]:
    """The character's own weapon (:data:`weapon_table.CHARACTER_WEAPONS`) as a spec
    :func:`load_weapon` takes, when the table gives one and its models are in the folder."""
    it = own_weapon(character)
    if it is None:
        return None
    have = [m for m in it.models(0) if m and m.lower() in folder.models]
    return f"item:{it.id}" if have and len(have) == len([m for m in it.models(0) if m]) else None
