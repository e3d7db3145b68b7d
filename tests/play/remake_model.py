"""An independent model of the Unity remake's per-frame code for one character, written from
``Assets/Meteor/ResLoader/PoseStatus.cs`` (P), ``MeteorController.cs`` (MC) and
``MeteorUnit.cs`` (MU) at the remake's HEAD (fd705f38c), to check the player against.

Deliberately not built on the player: it reads the ``.pos`` blocks itself and only takes
the key times of a pose from the static clock (``PoseTiming.key_times``, checked against
the remake's ``Pose.Bake`` elsewhere).  One frame = :meth:`Remake.frame` (the animation half,
MU 696: ``UpdateAnimation2``); inputs between two frames are the controller half (MU 704).
The game's float32 arithmetic is replaced by float64 with a 1e-9 slack where it compares an
accumulated clock with a key time (the same convention as the project's clock).  Only what
the scenarios need: the freeze blend, no gun, no lock target, no defence, on the ground.
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Tuple

from meteor_anim.model.timing import PoseTiming

EPS = 1e-9


class RPose:
    """What the remake's ``Pose`` holds, read from the ``.pos`` pose (P Parse 1442-1690)."""

    def __init__(self, pose: Any, fps: float) -> None:
        self.idx = int(pose.id)
        self.start, self.end = int(pose.start), int(pose.end)
        self.keys = [float(k) for k in PoseTiming.from_pose(pose, fps=fps).key_times]
        ls = pose.loop_start
        if ls is not None and ls < self.start:
            ls = self.start
        self.loop_start, self.loop_end = int(ls or 0), int(pose.loop_end or 0)
        self.actions = [(s.kind, int(s.start), int(s.end)) for s in pose.segments]   # ActionList
        self.attacks = [(int(a.start), int(a.end)) for a in pose.attacks]
        self.next = None
        if pose.next_poses:
            n = pose.next_poses[-1]
            self.next = (int(n.start), int(n.end), 0.0 if n.time is None else float(n.time))
        self.link = int(pose.link or 0)

    def key(self, frame: int) -> float:
        return self.keys[frame - self.start]

    @property
    def loops(self) -> bool:
        return self.loop_start != 0 and self.loop_end != 0

    def is_attack(self) -> bool:
        return bool(self.attacks)


def accept_input(p: RPose, cur_index: int) -> bool:
    """MeteorController.AcceptInput (MC 257-325), for the poses the scenarios meet."""
    i = p.idx
    if 218 <= i <= 225:
        return False
    if 40 <= i <= 88:
        return False
    if 112 <= i <= 113:
        return True
    if 90 <= i <= 121:
        return False
    if i in (0, 213) or 1 <= i <= 9 or 400 <= i <= 404 or 151 <= i <= 160 or i in (144, 150) or 176 <= i <= 179:
        return True
    if p.next is not None:
        return p.next[0] < cur_index < p.next[1]
    if i in (24, 36):
        return False
    return True          # the key table (ActionInterrupt) is not modelled: accept


class Remake:
    """One character as PoseStatus plays it."""

    def __init__(self, poses: Dict[int, RPose]) -> None:
        self.poses = poses
        self.active: Optional[RPose] = None
        self.t = 0.0               # playedTimeFadeIn
        self.tw = 0.0              # playedTimeFadeInWrapped
        self.loop = False
        self.cur = 0               # curIndex
        self.blend_time = 0.0
        self.blending_time = 0.0
        self.blend_start = 0
        self.link_input: Dict[int, int] = {}
        self.queued2: Dict[int, Tuple[int, float]] = {}
        self.straight = 0.0        # PoseStraight
        self.lock_frame = False    # LockCurrentFrame
        self.events: List[Tuple[str, int, Any]] = []
        self.ran = False           # this frame showed the pose's clock (PlayNextKeyFrame ran)
        self.change_action(0, 0.0)
        self.events.clear()

    # P ChangeAction 653-782 and ChangeActionCore 1240-1362 --------------------------------
    def change_action(self, idx: int, time: float) -> None:
        if self.active is not None and self.active.idx == idx:
            time = 0.0                                         # P 771-772
        pos = self.poses[idx]
        prev = self.active
        self.ran = False                                       # the new pose is shown from the next frame
        is_attack_pos = prev is not None and prev.is_attack()  # P 1260-1264
        self.events.append(("pose_started", idx, round(time if time > 0.01 else 0.0, 9)))
        self.active = pos
        self.loop = pos.loops                                  # P 1272
        act = None
        if pos.actions:
            if is_attack_pos:
                for a in pos.actions:
                    if a[1] == pos.start and a[2] == pos.end:
                        continue
                    act = a
                    break
            else:
                act = pos.actions[0]
        if act is None:
            cur = pos.start
        elif act[0] == "action":
            cur = act[1] if is_attack_pos else pos.start
        else:
            cur = act[2] if is_attack_pos else act[1]         # P 1295
        cur = max(cur, pos.start)
        self.cur = self.blend_start = cur
        self.blend_time = 0.0
        if time > 0.01:                                        # P 1310-1324
            self.blend_time = time
            self.t = pos.key(self.blend_start)
        else:
            self.t = 0.0
        if self.loop:                                          # P 1327-1335
            tl = pos.key(pos.loop_start)
            if self.t > tl:
                self.t = tl
                self.blend_start = self.cur = pos.loop_start
        self.lock_frame = False                                # P 1248
        if idx in (112, 113) and self.straight <= 0.32:        # P 1357-1360
            self.straight = 0.32
        self.link_input.clear()                                # P 780

    # P UpdateAnimation2 926-1010 ------------------------------------------------------------
    def frame(self, dt: float) -> None:
        self.ran = False
        p = self.active
        assert p is not None
        if self.blend_time == 0.0:
            self.tw = self.wrap(p, self.t, self.loop)
            self.t += dt
            self.cur = self.eval_frame(p, self.tw)
            self.ran = True
            self.play_next_key_frame(dt)
        else:
            if self.blending_time < self.blend_time - EPS:
                self.blending_time += dt
            else:
                self.blend_time = 0.0
                self.cur = self.blend_start
                self.blending_time = 0.0
                self.events.append(("blend_done", p.idx, None))

    @staticmethod
    def wrap(p: RPose, t: float, use_loop: bool) -> float:     # P WrapperTime 1013-1035
        if use_loop and p.loops:
            s, e = p.key(p.loop_start), p.key(p.loop_end)
            if t > e:
                if s == e:
                    return s
                left = t - e
                return s + left - int(left // (e - s)) * (e - s)
            return t
        return min(max(t, 0.0), p.keys[-1])

    @staticmethod
    def eval_frame(p: RPose, t: float) -> int:                # Pose.GetFrame 1723, EvaluatePoseClamp 1738-1767
        k = 0
        for i, kt in enumerate(p.keys):
            if kt < t - EPS:          # a tie on paper (n ticks meeting a key time) is not past it
                k = i
            else:
                break
        lhs = p.start + k
        if lhs >= p.end:
            return p.end
        return lhs + 1

    def in_blend(self) -> bool:
        p = self.active
        assert p is not None
        return any(a[0] == "blend" and a[1] <= self.cur <= a[2] for a in p.actions)

    # P PlayNextKeyFrame 793-898 ---------------------------------------------------------------
    def play_next_key_frame(self, dt: float) -> None:
        p = self.active
        assert p is not None
        if p.idx in self.link_input and self.in_blend():      # TestInputLink 1420-1440
            target = self.link_input[p.idx]
            self.change_action(target, p.next[2] if p.next else 0.0)
            self.link_input.clear()
            self.ran = False
            return
        if self.loop:
            if self.lock_frame:                                # P 819-828
                if self.straight > 0.0:
                    self.straight -= dt
                if self.straight <= 0.0:
                    self.loop = False
                    self.t = p.key(p.loop_end)
                    self.lock_frame = False
                    return
            if self.t >= p.key(p.loop_end) - EPS:              # P 830-842
                self.play_pos_event()
                if self.loop:
                    self.t = p.key(p.loop_start)
                    self.events.append(("loop_wrapped", p.idx, None))
                else:
                    self.t = p.key(p.loop_end)
                return
        else:
            if self.t >= p.keys[-1] - EPS:                     # P 844-846
                self.on_action_finished()

    def play_pos_event(self) -> None:                          # P 1122-1169 (on the ground)
        p = self.active
        assert p is not None
        if self.straight > 0.0:
            self.lock_frame = True
            return
        i = p.idx
        if 0 <= i <= 21 or 140 <= i <= 150 or i in (219, 221, 223):
            return
        self.loop = False                                      # 180/332, 24/36, the rest on the ground

    def on_action_finished(self) -> None:                      # P 381-518 (no gun, on the ground)
        p = self.active
        assert p is not None
        if p.idx in (112, 113):
            return
        self.events.append(("pose_finished", p.idx, None))
        self.ran = False
        if p.idx in self.queued2:                              # P 397-402: no return
            action, fade = self.queued2.pop(p.idx)
            self.change_action(action, fade)
            p = self.active
        if p.idx in self.link_input:                           # P 470-476
            self.change_action(self.link_input[p.idx], p.next[2] if p.next else 0.1)
            self.link_input.clear()
        elif p.link != 0:                                      # P 478-483
            self.change_action(p.link, p.next[2] if p.next else 0.1)
        else:                                                  # P 510-515
            self.change_action(0, p.next[2] if p.next else 0.1)

    # the controller half: MC NetUpdate 1915-1942, CheckPos -> AcceptInput, then LinkAction
    def press(self, idx: int) -> str:
        p = self.active
        assert p is not None
        if self.straight > 0.0:                                # MC 1932
            return "stunned"
        if not accept_input(p, self.cur):
            ids = 218 <= p.idx <= 225 or 40 <= p.idx <= 88 or (90 <= p.idx <= 121 and p.idx not in (112, 113))
            return "pose_refuses" if ids else "window_shut"
        self.link_action(idx)
        return "ok"

    def link_action(self, idx: int) -> None:                   # P 325-377
        p = self.active
        assert p is not None
        for kind, a, b in p.actions:
            if kind == "blend":
                if a <= self.cur <= b:
                    self.change_action(idx, p.next[2] if p.next else 0.0)
                    return
                if self.cur < a:
                    self.link_input[p.idx] = idx
                    return
        if p.is_attack():
            self.link_input[p.idx] = idx
        elif p.next is not None:
            if p.idx not in self.queued2:                       # QueueAction2 308-311
                self.queued2[p.idx] = (idx, p.next[2])
        else:
            self.change_action(idx, 0.0)

    # what the tests compare ----------------------------------------------------------------
    def state(self) -> Dict[str, Any]:
        p = self.active
        assert p is not None
        running = self.ran and self.blend_time == 0.0
        attack = -1
        if running:
            for i, (a, b) in enumerate(p.attacks):              # ChangeAttack / IsInKeyFrame 1387-1405
                lo, hi = min(max(a, p.start), p.end), min(max(b, p.start), p.end)
                if p.key(lo) <= self.tw <= p.key(hi):
                    attack = i
                    break
        return {"pose": p.idx, "blending": self.blend_time != 0.0, "frame": self.cur,
                "clock": self.tw if running else self.t, "attack": attack,
                "next_open": p.next is not None and p.next[0] < self.cur < p.next[1]}
