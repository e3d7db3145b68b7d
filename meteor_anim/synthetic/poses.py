"""The sample character's pose table: ids the game gives a meaning, our own frames.

This table is the contract other tests rely on (see docs/synthetic.md): every number
below is written to the sample's ``.pos`` exactly, and the frames are generated to match
(root motion at the stated velocity, loops that close, attack windows on the swing).

Frame ranges: source 1 is the character's own ``.amb`` (frame 0 = T-pose, numbered from
0); source 0 is the sample ``character.amb`` (numbered from 1).  All at 30 fps.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

from ..formats.pos import Attack, Drag, NextPose, Pose, PosFile, Segment

#: Frames per second of both sample .amb files.
FPS = 30
#: Native-space forward of the character (the game's characters face -Y, Z up).
FORWARD = (0.0, -1.0, 0.0)


@dataclass(frozen=True)
class Window:
    """An attack window: bones (as the .pos writes them, with spaces) and frames."""

    bones: Tuple[str, ...]
    start: int
    end: int


@dataclass(frozen=True)
class SamplePose:
    """One pose of the sample: what its ``.pos`` entry holds and how its frames move.

    ``root_velocity``: d_base's constant velocity (native units per second at speed 1)
    over every frame of the pose, or None.  ``lunge``: (first frame, last frame,
    displacement) of d_base moving forward with a smooth ease, or None.  Poses with
    neither keep d_base still.
    """

    id: int
    name: str
    motion: str                                 # generator used for the frames
    source: int
    start: int
    end: int
    loop: Optional[Tuple[int, int]] = None      # (LoopStart, LoopEnd)
    link: Optional[int] = None
    segments: Tuple[Tuple[str, int, int, float], ...] = ()   # (kind, start, end, speed)
    attack: Optional[Window] = None
    next_pose: Optional[Tuple[int, int, float]] = None       # (start, end, blend time s)
    drag: Optional[Tuple[int, int, float, Tuple[int, int, int]]] = None
    root_velocity: Optional[Tuple[float, float, float]] = None
    lunge: Optional[Tuple[int, int, Tuple[float, float, float]]] = None
    period: int = 0                             # frames per motion cycle (0: not cyclic)
    #: The game's clock: seconds from Start to End (End not held), and one loop cycle
    #: (t(LoopEnd) - t(LoopStart); 0 is a frame hold), at the segments' speeds.
    duration: float = 0.0
    cycle: Optional[float] = None

    @property
    def frames(self) -> range:
        return range(self.start, self.end + 1)


# --------------------------------------------------------------------------------- table
#: Walk speed (native units/s, along FORWARD) and run speed, exact in every frame.
WALK_SPEED = 60.0
RUN_SPEED = 180.0

POSES: Tuple[SamplePose, ...] = (
    # own .amb (source 1): frame 0 is the T-pose, then the idle
    SamplePose(0, "待機", "idle", 1, 1, 61, loop=(1, 61), period=60,
               duration=60 / 30, cycle=60 / 30),
    # character.amb (source 0), numbered from 1
    SamplePose(1, "待機二", "idle", 0, 1, 41, loop=(1, 41), period=40,
               duration=40 / 30, cycle=40 / 30),
    SamplePose(140, "走路", "walk", 0, 42, 112, loop=(47, 107),
               segments=(("action", 42, 112, 1.0),),
               root_velocity=(0.0, -WALK_SPEED, 0.0), period=30, duration=70 / 30, cycle=60 / 30),
    SamplePose(144, "跑步", "run", 0, 113, 157, loop=(115, 155),
               root_velocity=(0.0, -RUN_SPEED, 0.0), period=20, duration=44 / 30, cycle=40 / 30),
    SamplePose(151, "前跳", "jump", 0, 158, 172, link=152, duration=14 / 30),
    SamplePose(152, "前跳回落", "fall", 0, 173, 177, link=180, segments=(("action", 173, 177, 1.0),),
               duration=4 / 30),
    SamplePose(180, "落地", "land", 0, 178, 193, loop=(178, 178), segments=(("action", 178, 188, 1.0),),
               duration=15 / 30, cycle=0.0),
    SamplePose(161, "爬牆上", "climb_up", 0, 194, 209, loop=(194, 209),
               period=15, duration=15 / 30, cycle=15 / 30),
    SamplePose(162, "爬牆左", "climb_left", 0, 210, 225, loop=(210, 225),
               period=15, duration=15 / 30, cycle=15 / 30),
    SamplePose(163, "爬牆右", "climb_right", 0, 226, 241, loop=(226, 241),
               period=15, duration=15 / 30, cycle=15 / 30),
    SamplePose(295, "輕擊右揮", "swing_right", 0, 242, 276,
               segments=(("blend", 242, 246, 2.0), ("action", 247, 256, 1.0),
                         ("action", 257, 260, 0.5), ("blend", 261, 276, 1.5)),
               attack=Window(("bau R Hand", "bau R Forearm"), 252, 258),
               next_pose=(254, 270, 0.15), drag=(250, 258, 0.2, (255, 200, 80)),
               lunge=(247, 256, (0.0, -24.0, 0.0)), duration=4 / 60 + 10 / 30 + 4 / 15 + 16 / 45),
    SamplePose(296, "重擊左揮", "swing_left", 0, 277, 311, link=297,
               segments=(("blend", 277, 281, 2.0), ("action", 282, 295, 1.0), ("blend", 296, 311, 1.0)),
               attack=Window(("bau L Hand", "bau L Forearm", "bau L UpperArm"), 286, 292),
               next_pose=(288, 300, 0.1),
               lunge=(282, 292, (0.0, -30.0, 0.0)), duration=4 / 60 + 14 / 30 + 16 / 30),
    SamplePose(297, "收招", "recover", 0, 312, 326, segments=(("blend", 312, 326, 1.0),),
               duration=14 / 30),
)
#: Last frame of each source.
LAST_FRAME = {1: 61, 0: 326}


def by_id() -> Dict[int, SamplePose]:
    return {p.id: p for p in POSES}


def _attack(w: Window) -> Attack:
    return Attack(bones_raw=list(w.bones), bones=[b.replace(" ", "_") for b in w.bones],
                  start=w.start, end=w.end, attack_type=0, check_friend=0,
                  defense_value=5.0, defense_move=0.6, target_value=10.0, target_move=1.25,
                  target_pose=40, target_pose_front=40, target_pose_back=41,
                  target_pose_left=42, target_pose_right=43)


def pose_entry(p: SamplePose) -> Pose:
    """The ``.pos`` entry of one sample pose."""
    return Pose(
        id=p.id, name=p.name, name_codec="big5", source=p.source, start=p.start, end=p.end,
        loop_start=p.loop[0] if p.loop else None, loop_end=p.loop[1] if p.loop else None,
        link=p.link,
        segments=[Segment(k, a, b, s) for k, a, b, s in p.segments],
        attacks=[_attack(p.attack)] if p.attack else [],
        drags=[Drag(p.drag[0], p.drag[1], p.drag[2], p.drag[3])] if p.drag else [],
        next_poses=[NextPose(*p.next_pose)] if p.next_pose else [])


def build_pos() -> PosFile:
    """The sample ``.pos``, poses in id order (names Big5, as the game writes most)."""
    poses: List[Pose] = [pose_entry(p) for p in sorted(POSES, key=lambda q: q.id)]
    return PosFile(poses=poses, newline="\n",
                   header=[b"# meteor-anim sample character (generated; not game data)"])
