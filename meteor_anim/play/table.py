"""A character's playable poses packed for the player: keys, clock and root-motion track.

:class:`PoseTable` puts every pose a crowd may play into one key bank (the shown pose, with
``d_base`` held at its rest transform) beside the clock's :class:`~meteor_anim.model.clock.TimingTable`
(same order, same key indices), plus what the player needs per pose that the clock answers
once per pose: the blend times of the game's rules, the loop exit kind, the link, the trail
window.  The ``d_base`` track (position and turn about the vertical axis, float64) is kept
apart: it drives the character, not the skeleton.  Pose *indices* are positions in the table;
``index_of`` maps ``.pos`` ids to them.
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from typing import Any, Dict, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from ..errors import MeteorError
from ..model import timing as T
from ..model.character import Character
from ..model.clock import TimingTable
from ..model.timing import PoseTiming
from . import root_motion

__all__ = ["PoseTable", "PlayerError"]


class PlayerError(MeteorError, ValueError):
    """A request the player cannot follow (a pose that is not playable, a bad argument)."""


class StartStates(NamedTuple):
    """Where a pose starts, by ``[pose, after an attack, real blend]`` (M,2,2): a new pose's
    clock, keys, current frame and root-motion reference depend on nothing else."""

    time: np.ndarray       # (M,2,2) float64 clock value (TimingTable.start_time)
    key_a: np.ndarray      # (M,2,2) int64 keys and weight there (TimingTable.locate)
    key_b: np.ndarray
    alpha: np.ndarray      # float32
    frame: np.ndarray      # (M,2,2) int64 the game's current frame (TimingTable.frame_at)
    track: np.ndarray      # (M,2,2,4) float64 d_base track value (root_motion.sample_track)


@dataclass(eq=False)
class PoseTable:
    character: Character
    clock: TimingTable
    pose_ids: np.ndarray      # (M,) int64 .pos id of each table pose
    rotations: np.ndarray     # (K,N,4) float32 shown keys (d_base at rest), clock key order
    translations: np.ndarray  # (K,N,3) float32
    track: np.ndarray         # (K,4) float64 d_base x, y, z and turn about Z (radians, unwrapped)
    link: np.ndarray          # (M,) int64 table index of the link pose, -1 when none/unplayable
    blend_cut: np.ndarray     # (M,) float64 blend time when an input cuts in (timing.blend_time)
    blend_end: np.ndarray     # (M,) float64 blend time at a natural end
    exit_kind: np.ndarray     # (M,) int8 timing.loop_exit_kind
    drag_times: np.ndarray    # (M,2) float64 trail window t0 <= t <= t1 (t0 > t1 when none)
    next_times: np.ndarray    # (M,2) float64 NextPose window t0 < t <= t1 (NaN when none)
    _index: Dict[int, int]
    _starts: Optional[StartStates] = field(default=None, init=False, repr=False)
    _lut: Optional[np.ndarray] = field(default=None, init=False, repr=False)

    @classmethod
    def of(cls, character: Character, pose_ids: Optional[Sequence[int]] = None) -> "PoseTable":
        """The table of ``pose_ids`` of ``character``, built once and then shared (players
        of one character need not build their own; kept while the character lives)."""
        key = None if pose_ids is None else tuple(dict.fromkeys(int(p) for p in pose_ids))
        per_char = _TABLES.setdefault(character, {})
        tb = per_char.get(key)
        if tb is None:
            tb = per_char[key] = cls.build(character, pose_ids)
        return tb

    @classmethod
    def build(cls, character: Character, pose_ids: Optional[Sequence[int]] = None) -> "PoseTable":
        """Table of ``pose_ids`` (default: every playable pose of the character)."""
        if pose_ids is None:
            poses = character.playable_poses()
        else:
            poses = []
            for pid in dict.fromkeys(int(p) for p in pose_ids):
                p = character.pose(pid)
                why = character.why_not_playable(p)
                if why is not None:
                    raise PlayerError(f"character {character.number}: pose {pid} is not playable: {why}")
                poses.append(p)
        if not poses:
            raise PlayerError(f"character {character.number}: no playable pose")
        timings, rots, trans, tracks = [], [], [], []
        sk = character.skeleton
        rm = sk.root_motion_node
        for p in poses:
            clip = character.clip(p.id)
            pt = PoseTiming.from_pose(p, fps=clip.fps)
            if pt.num_keys != clip.num_keys:   # both are Start..End; a mismatch is a bug
                raise PlayerError(f"pose {p.id}: clock has {pt.num_keys} keys, clip {clip.num_keys}")
            timings.append(pt)
            r, t = root_motion.apply_root_motion(sk, clip.rotations, clip.translations, "drop")
            rots.append(r)
            trans.append(t)
            tracks.append(root_motion.track(clip.rotations, clip.translations, rm))
        clock = TimingTable.build(timings)
        ids = np.array([p.id for p in poses], dtype=np.int64)
        index = {int(pid): i for i, pid in enumerate(ids)}
        link = np.array([index.get(int(p.link), -1) if p.link else -1 for p in poses], dtype=np.int64)
        cut = np.array([T.blend_time(pt, T.CUT_IN) for pt in timings])
        end = np.array([T.blend_time(pt, T.NATURAL_END) for pt in timings])
        drag = np.array([pt.drag_seconds or (1.0, 0.0) for pt in timings], dtype=np.float64).reshape(-1, 2)
        nxt = np.array([pt.next_pose_seconds or (np.nan, np.nan) for pt in timings], dtype=np.float64).reshape(-1, 2)
        return cls(character, clock, ids, np.concatenate(rots), np.concatenate(trans), np.concatenate(tracks),
                   link, cut, end, T.loop_exit_kind(ids), drag, nxt, index)

    @property
    def starts(self) -> StartStates:
        """Every pose's start states, computed once with the clock's own rules: the player
        starts ~40 poses a tick, and looking them up is a gather instead of the clock's calls."""
        if self._starts is None:
            m, ck = self.num_poses, self.clock
            p = np.repeat(np.arange(m, dtype=np.int64), 4)
            after_attack = np.tile(np.array([False, False, True, True]), m)
            blend = np.tile(np.array([0.0, 1.0, 0.0, 1.0]), m)          # a cut / a real blend
            t = ck.start_time(p, after_attack, blend)
            ka, kb, al = ck.locate(p, t, ck.has_loop[p])
            frame = ck.frame_at(p, t)
            tr = root_motion.sample_track(self.track, ka, kb, al)
            self._starts = StartStates(t.reshape(m, 2, 2), ka.reshape(m, 2, 2), kb.reshape(m, 2, 2),
                                       al.reshape(m, 2, 2), frame.reshape(m, 2, 2), tr.reshape(m, 2, 2, 4))
        return self._starts

    # lookups --------------------------------------------------------------------------
    @property
    def num_poses(self) -> int:
        return len(self.pose_ids)

    @property
    def num_nodes(self) -> int:
        return int(self.rotations.shape[1])

    def has(self, pose_id: int) -> bool:
        return int(pose_id) in self._index

    def index_of(self, pose_id: int) -> int:
        """Table index of ``.pos`` pose ``pose_id``; :class:`PlayerError` if not in the table."""
        i = self._index.get(int(pose_id))
        if i is None:
            raise PlayerError(f"character {self.character.number}: pose {pose_id} is {self._why_not(pose_id)}")
        return i

    def indices_of(self, pose_ids: np.ndarray) -> np.ndarray:
        """Table indices of an integer array of ``.pos`` ids (one gather); :class:`PlayerError`
        as :meth:`index_of` for the smallest id that is not in the table."""
        if self._lut is None:
            self._lut = np.full(int(self.pose_ids.max()) + 1, -1, np.int64)
            self._lut[self.pose_ids] = np.arange(self.num_poses)
        ids = np.asarray(pose_ids)
        inside = (ids >= 0) & (ids < self._lut.size)
        idx = self._lut[np.where(inside, ids, 0).astype(np.int64)]
        bad = ~inside | (idx < 0)
        if bad.any():
            for v in np.unique(ids[bad]):
                self.index_of(int(v))             # raises, naming the pose
            raise PlayerError(f"pose ids {ids[bad][:5].tolist()} are not in this player's table")
        return idx

    def optional_index(self, pose_id: Optional[int]) -> int:
        """Table index, or -1 when ``pose_id`` is None or not in the table."""
        return -1 if pose_id is None else self._index.get(int(pose_id), -1)

    def _why_not(self, pose_id: int) -> str:
        """Why ``pose_id`` is not in the table, in the words ``poses`` uses."""
        try:
            why = self.character.why_not_playable(int(pose_id))
        except MeteorError as e:         # no such pose
            return f"not a pose of this character ({e})"
        return "playable, but not in this player's table" if why is None else f"not playable: {why}"

    def timing(self, index: int) -> PoseTiming:
        return self.clock.poses[index]

    def window_info(self, kind: str, pose_id: int, arg: int) -> Dict[str, Any]:
        """What an event about a window carries (attack: the block's bones and values)."""
        if kind not in ("attack_on", "attack_off") or arg < 0:
            return {}
        pose = self.character.pose(pose_id)
        if arg >= len(pose.attacks):
            return {"attack": arg}
        a = pose.attacks[arg]
        out: Dict[str, Any] = {"attack": arg}
        if kind == "attack_on":
            out.update(bones=list(a.bones), attack_type=a.attack_type, check_friend=a.check_friend,
                       defense_value=a.defense_value, defense_move=a.defense_move,
                       target_value=a.target_value, target_move=a.target_move, target_pose=a.target_pose,
                       target_pose_front=a.target_pose_front, target_pose_back=a.target_pose_back,
                       target_pose_left=a.target_pose_left, target_pose_right=a.target_pose_right)
        return out

    def key_range(self, index: int) -> Tuple[int, int]:
        """(first, last) bank key of table pose ``index``."""
        a = int(self.clock.offsets[index])
        return a, a + int(self.clock.counts[index]) - 1


#: tables already built, per character (weakly: they go with the character)
_TABLES: "weakref.WeakKeyDictionary[Character, Dict[Optional[Tuple[int, ...]], PoseTable]]" = \
    weakref.WeakKeyDictionary()
