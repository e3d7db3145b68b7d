"""Character-level glue: a loaded character's rest pose, clip samples and raw frames
through the jobs (sample -> local_to_model -> skin), for the CLI, exporters and tests.

The jobs know arrays only; this module knows which arrays a Character holds.
"""
from __future__ import annotations

from typing import Any, Optional, Tuple

import numpy as np

from .. import spaces
from ..errors import MeteorError, MissingDataError
from ..model.character import Character
from ..model.clip import SOURCE_FILES, frame_pose
from ..runtime.local_to_model import local_to_model
from ..runtime.sample import sample
from ..runtime.skin import skin, skinning_matrices


def local_pose(ch: Character, *, rest: bool = False, pose: Optional[int] = None, time: float = 0.0,
               frame: Optional[int] = None, source: int = 1) -> Tuple[np.ndarray, np.ndarray]:
    """Local (N,4)/(N,3) pose of one character: rest, pose ``pose`` at ``time`` seconds,
    or raw ``frame`` of ``source``."""
    sk = ch.skeleton
    if rest or (pose is None and frame is None):
        return sk.rest_rotations.copy(), sk.rest_translations.copy()
    if pose is not None:
        clip = ch.clip(pose)
        ka, kb, alpha = clip.locate(np.array([time], dtype=np.float64))
        rot, trans = sample(clip.rotations, clip.translations, ka, kb, alpha)
        return rot[0], trans[0]
    amb = ch.sources.get(source)
    if amb is None:
        raise MissingDataError(f"character {ch.number}: frame {frame} needs "
                               f"{SOURCE_FILES.get(source, f'source {source}')}, not found")
    try:
        idx = amb.frame_indices(np.array([frame]))
    except KeyError as e:
        raise MeteorError(f"character {ch.number}: {e}") from None
    rot, trans = frame_pose(sk, amb, idx)
    return rot[0], trans[0]


def sample_world(ch: Character, *, space: str = "native", scale: Optional[float] = None,
                 weapon: Optional[Any] = None, **mode) -> Tuple[np.ndarray, np.ndarray]:
    """World rotations (N,4) and positions (N,3) of every node, converted to ``space``.

    With ``weapon`` (a :class:`~meteor_anim.model.weapon.Weapon` or a
    :class:`~meteor_anim.play.weapons.HeldWeapon`) the weapon's nodes follow the skeleton's
    rows: its holders (the meshes' transforms) and dummies such as the trail points, named
    by ``play.weapons.hold(...).names``, placed as the remake places them."""
    rot, trans = local_pose(ch, **mode)
    world = local_to_model(ch.skeleton.parents, rot, trans)
    wr, wp = world.rot, world.pos
    if weapon is not None:
        from .weapons import HeldWeapon, hold, weapon_world
        held = weapon if isinstance(weapon, HeldWeapon) else hold(ch.skeleton, weapon)
        r2, p2 = weapon_world(held, wr, wp)
        wr, wp = np.concatenate([wr, r2]), np.concatenate([wp, p2])
    if space == "native":
        return wr, wp
    return spaces.convert_pose(wr, wp, "native", space, scale=scale)


def skin_pose(ch: Character, local_rot: np.ndarray, local_trans: np.ndarray,
              with_normals: bool = False) -> Tuple[np.ndarray, Optional[np.ndarray]]:
    """Deformed mesh positions (and normals) for a batch of local poses (C,N,4)/(C,N,3)."""
    if ch.mesh is None:
        raise MissingDataError(f"character {ch.number}: no mesh loaded")
    sk = ch.skeleton
    world = local_to_model(sk.parents, local_rot, local_trans, want_matrices=True)
    assert world.mat is not None    # want_matrices=True
    mats = skinning_matrices(world.mat, sk.inverse_bind_matrices())
    m = ch.mesh
    return skin(m.positions, m.normals if with_normals else None, m.influences, None, mats)
