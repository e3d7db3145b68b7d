"""The moves ``meteor-anim demo`` shows, played on the action player (no rendering here:
``synthetic`` sits beside ``outputs``; the command in ``cli/demo.py`` draws them).

:func:`pick_moves` chooses a walk loop and an attack a character can play (the sample's 140
and 295); :func:`walk_into_attack` ticks a player through them, the game's freeze blend
included, and returns the shown local poses frame by frame.
"""
from __future__ import annotations

from typing import List, Optional, Tuple

import numpy as np

from ..errors import MeteorError
from ..model.character import Character
from .poses import by_id

#: GIF frame rate and size (pixels): small enough to stay fast on one core.
GIF_FPS = 15
GIF_SIZE = 240
#: The walk -> attack clip of the GIF: walk for WALK_S seconds, then the attack cuts in with
#: a freeze blend of BLEND_S (the sample's pose ids; a game folder picks its own).
WALK_S = 1.0
BLEND_S = 0.15


def pick_moves(ch: Character) -> Tuple[int, Optional[int]]:
    """A walk loop and an attack the character can play: the sample's 140 and 295, else the
    first playable looping walk/run (140-150) or loop, and the first playable attack."""
    playable = {p.id: p for p in ch.playable_poses()}
    sample = by_id()
    if 140 in playable and 295 in playable and len(playable) == len(sample):
        return 140, 295
    walk = next((i for i in range(140, 151) if i in playable and playable[i].loop_end), None)
    if walk is None:
        walk = next((i for i, p in playable.items() if p.loop_start and p.loop_end), None)
    if walk is None:
        if not playable:
            raise MeteorError(f"character {ch.number}: no playable pose to show")
        walk = next(iter(playable))
    attack = next((i for i, p in playable.items() if p.attacks), None)
    return walk, attack


def walk_into_attack(ch: Character, walk: int, attack: Optional[int], *, fps: float = GIF_FPS,
                     pose_times: Optional[List[float]] = None
                     ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, List[int]]:
    """Tick an action player through ``walk`` then ``attack`` (freeze blend ``BLEND_S``) until
    it is back at idle; (local_rot, local_trans, positions, facing_deg, pose per frame).
    ``pose_times`` (a list) receives each tick's clock in its pose (for trail windows)."""
    from ..play import ActionPlayer
    pl = ActionPlayer(ch)
    pl.play(walk, blend=0.0)
    dt = 1.0 / fps
    rots, trans, pos, face, poses = [], [], [], [], []
    t, cut, done_at = 0.0, False, None
    limit = WALK_S + ch.clip(attack).duration + 1.5 if attack is not None else 2.0
    while t < limit:
        if not cut and attack is not None and t >= WALK_S - 1e-9:
            pl.play(attack, blend=BLEND_S, mode="freeze")
            cut = True
        rots.append(pl.local_rot.copy())
        trans.append(pl.local_trans.copy())
        pos.append(pl.position)
        face.append(pl.facing_deg)
        poses.append(pl.pose)
        if pose_times is not None:
            pose_times.append(pl.clock)
        if cut and done_at is None and pl.pose != attack:
            done_at = t                      # back at idle (or the attack's link)
        if done_at is not None and t - done_at >= 0.4:
            break
        pl.update(dt)
        t += dt
    return np.array(rots), np.array(trans), np.array(pos), np.array(face), poses
