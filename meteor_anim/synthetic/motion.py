"""Frames for the sample character's poses, made from a few joint-angle channels.

Each motion is a set of channels (thigh pitch, knee bend, arm lowering, ...) as
functions of the frame number.  A channel turns into a rotation about a world axis of
the T-pose, applied relative to the parent (forward kinematics), so the same numbers
read naturally whatever the bones' own local axes are:
``local = rest_local * conj(rest_world) * Q * rest_world``.

Cyclic motions use only functions of the cycle phase, so the LoopEnd frame equals the
LoopStart frame and loops close without a jump; d_base (root motion) moves at the
table's exact velocity.
"""
from __future__ import annotations

from typing import Callable, Dict, List, Sequence, Tuple

import numpy as np

from ..formats.amb import AmbFile
from ..runtime import quat
from .poses import FPS, POSES, SamplePose
from .skeleton import BONE_NAMES, DUMMY_NAMES, SampleSkeleton

Channels = Dict[str, np.ndarray]
_X, _Y, _Z = np.eye(3)


def _q(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    return quat.from_axis_angle(np.broadcast_to(axis, angle.shape + (3,)), angle)


def keys(f: np.ndarray, points: Sequence[Tuple[int, float]]) -> np.ndarray:
    """Cosine-eased interpolation through (frame, value) points; constant outside them."""
    fr = np.array([p[0] for p in points], dtype=np.float64)
    va = np.array([p[1] for p in points], dtype=np.float64)
    x = np.asarray(f, dtype=np.float64)
    i = np.clip(np.searchsorted(fr, x, side="right") - 1, 0, len(fr) - 1)
    j = np.minimum(i + 1, len(fr) - 1)
    span = np.where(j > i, fr[j] - fr[i], 1.0)
    u = np.clip((x - fr[i]) / span, 0.0, 1.0)
    e = 0.5 - 0.5 * np.cos(np.pi * u)
    return va[i] + (va[j] - va[i]) * e


class _Legs:
    """Leg angles that keep the foot under the hip when the hips drop by ``depth``."""

    def __init__(self, sk: SampleSkeleton) -> None:
        wp = sk.world_pos
        hip, knee, ankle = (wp[sk.index(n)] for n in ("bad_L_Thigh", "bad_L_Calf", "bad_L_Foot"))
        self.thigh = float(np.linalg.norm(knee - hip))
        self.shin = float(np.linalg.norm(ankle - knee))

    def crouch(self, depth: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(thigh pitch, knee bend, foot pitch) for hips ``depth`` units lower."""
        leg = self.thigh + self.shin
        c = np.clip((leg - np.maximum(depth, 0.0)) / leg, -1.0, 1.0)
        a = np.arccos(c)
        return -a, 2 * a, -a


def _stance(f: np.ndarray) -> Channels:
    """Arms down, elbows and fingers a little bent: the resting stance."""
    one = np.ones_like(f, dtype=np.float64)
    return {"arm_down_L": 1.2 * one, "arm_down_R": 1.2 * one, "fore_L": 0.3 * one,
            "fore_R": 0.3 * one, "curl": 0.6 * one}


def _phase(f: np.ndarray, p: SamplePose) -> np.ndarray:
    return 2 * np.pi * (f - p.start) / p.period


def idle(f: np.ndarray, p: SamplePose, legs: _Legs) -> Channels:
    ph = _phase(f, p)
    ch = _stance(f)
    ch["arm_down_L"] = ch["arm_down_L"] + 0.04 * np.sin(ph)
    ch["arm_down_R"] = ch["arm_down_R"] + 0.04 * np.sin(ph)
    ch["chest_pitch"] = 0.03 * np.sin(ph)
    ch["head_yaw"] = 0.08 * np.sin(ph)
    depth = 0.15 * (1 - np.cos(ph))
    ch["root_z"] = -depth
    t, k, ft = legs.crouch(depth)
    for s in "LR":
        ch[f"thigh_{s}"], ch[f"calf_{s}"], ch[f"foot_{s}"] = t, k, ft
    return ch


def _gait(f: np.ndarray, p: SamplePose, thigh: float, knee: float, arm: float, fore: float,
          lean: float, bob: float) -> Channels:
    ph = _phase(f, p)
    s = np.sin(ph)
    ch = _stance(f)
    ch["thigh_L"], ch["thigh_R"] = -thigh * s, thigh * s
    ch["calf_L"] = knee * (0.35 + 0.65 * np.maximum(0.0, np.sin(ph - 0.6 * np.pi)))
    ch["calf_R"] = knee * (0.35 + 0.65 * np.maximum(0.0, np.sin(ph + 0.4 * np.pi)))
    ch["foot_L"], ch["foot_R"] = -0.3 * ch["calf_L"], -0.3 * ch["calf_R"]
    ch["arm_swing_L"], ch["arm_swing_R"] = arm * s, -arm * s
    ch["fore_L"] = ch["fore_L"] + fore
    ch["fore_R"] = ch["fore_R"] + fore
    ch["chest_pitch"] = lean + 0.0 * s
    ch["chest_twist"] = 0.1 * s
    ch["root_z"] = -bob * (0.5 + 0.5 * np.cos(2 * ph))
    return ch


def walk(f: np.ndarray, p: SamplePose, legs: _Legs) -> Channels:
    return _gait(f, p, thigh=0.45, knee=0.6, arm=0.35, fore=0.1, lean=0.05, bob=0.5)


def run(f: np.ndarray, p: SamplePose, legs: _Legs) -> Channels:
    return _gait(f, p, thigh=0.8, knee=1.4, arm=0.7, fore=1.0, lean=0.25, bob=1.2)


def jump(f: np.ndarray, p: SamplePose, legs: _Legs) -> Channels:
    a, b = p.start, p.end
    mid, top = a + 5, a + 9
    depth = keys(f, [(a, 0.0), (mid, 4.0), (top, 0.0), (b, 0.0)])
    ch = _stance(f)
    t, k, ft = legs.crouch(depth)
    tuck = keys(f, [(top, 0.0), (b, 0.4)])
    for s in "LR":
        ch[f"thigh_{s}"], ch[f"calf_{s}"], ch[f"foot_{s}"] = t - tuck, k + 1.5 * tuck, ft
    ch["root_z"] = -depth + keys(f, [(top, 0.0), (b, 1.0)])
    ch["chest_pitch"] = keys(f, [(a, 0.0), (mid, 0.35), (top, -0.05), (b, 0.05)])
    for s in "LR":
        ch[f"arm_down_{s}"] = keys(f, [(a, 1.2), (mid, 1.3), (top, -0.1), (b, 0.3)])
        ch[f"arm_swing_{s}"] = keys(f, [(a, 0.0), (mid, 0.6), (top, -0.9), (b, -0.5)])
    return ch


def fall(f: np.ndarray, p: SamplePose, legs: _Legs) -> Channels:
    ch = _stance(f)
    for s, sign in (("L", 1.0), ("R", -1.0)):
        ch[f"thigh_{s}"] = keys(f, [(p.start, -0.4), (p.end, -0.25 + 0.1 * sign)])
        ch[f"calf_{s}"] = keys(f, [(p.start, 1.0), (p.end, 0.6)])
        ch[f"arm_down_{s}"] = keys(f, [(p.start, 0.3), (p.end, 0.5)])
        ch[f"arm_swing_{s}"] = keys(f, [(p.start, -0.5), (p.end, -0.3)])
    ch["chest_pitch"] = keys(f, [(p.start, 0.05), (p.end, 0.1)])
    return ch


def land(f: np.ndarray, p: SamplePose, legs: _Legs) -> Channels:
    depth = keys(f, [(p.start, 5.0), (p.start + 3, 6.0), (p.end - 3, 0.0)])
    ch = _stance(f)
    t, k, ft = legs.crouch(depth)
    for s in "LR":
        ch[f"thigh_{s}"], ch[f"calf_{s}"], ch[f"foot_{s}"] = t, k, ft
        ch[f"arm_down_{s}"] = keys(f, [(p.start, 0.6), (p.end - 3, 1.2)])
        ch[f"arm_swing_{s}"] = keys(f, [(p.start, -0.4), (p.end - 3, 0.0)])
    ch["root_z"] = -depth
    ch["chest_pitch"] = keys(f, [(p.start, 0.45), (p.end - 3, 0.0)])
    return ch


def _climb(f: np.ndarray, p: SamplePose, roll: float) -> Channels:
    ph = _phase(f, p)
    s = np.sin(ph)
    ch = _stance(f)
    high = -0.9 if roll == 0 else -0.5
    ch["thigh_L"], ch["thigh_R"] = high - 0.5 * s, high + 0.5 * s
    ch["calf_L"] = 1.1 + 0.4 * np.sin(ph + 0.5 * np.pi)
    ch["calf_R"] = 1.1 - 0.4 * np.sin(ph + 0.5 * np.pi)
    ch["root_roll"] = roll + 0.0 * s
    if roll == 0:       # wall ahead: reach up the wall, look up
        for side, sign in (("L", 1.0), ("R", -1.0)):
            ch[f"arm_down_{side}"] = -0.3 + 0.0 * s
            ch[f"arm_swing_{side}"] = -1.2 + 0.4 * sign * s
        ch["head_pitch"] = -0.3 + 0.0 * s
        ch["chest_pitch"] = -0.1 + 0.0 * s
    else:               # wall to one side: run along it, the wall-side hand on the wall
        wall = "L" if roll > 0 else "R"
        free = "R" if wall == "L" else "L"
        ch[f"arm_down_{wall}"] = 0.2 + 0.0 * s
        ch[f"arm_swing_{free}"] = 0.6 * s * (1 if free == "L" else -1)
        ch["chest_twist"] = 0.15 * s
    return ch


def climb_up(f: np.ndarray, p: SamplePose, legs: _Legs) -> Channels:
    return _climb(f, p, 0.0)


def climb_left(f: np.ndarray, p: SamplePose, legs: _Legs) -> Channels:
    return _climb(f, p, -0.35)


def climb_right(f: np.ndarray, p: SamplePose, legs: _Legs) -> Channels:
    return _climb(f, p, 0.35)


def _swing(f: np.ndarray, a: int, wind: int, hit: int, hold: int, b: int, side: str, power: float,
           end_stance: bool) -> Channels:
    """A one-arm horizontal swing: wind up to ``wind``, strike through ``hit``, hold to
    ``hold``, then back to the stance at ``b`` (or stay in the follow-through)."""
    sign = 1.0 if side == "R" else -1.0           # R sweeps to the character's left (+yaw)
    other = "L" if side == "R" else "R"
    ch = _stance(f)
    back = 1.2 if end_stance else None

    def path(start: float, w: float, h: float, end: float) -> List[Tuple[int, float]]:
        pts = [(a, start), (wind, w), (hit, h), (hold, h)]
        if end_stance:
            pts.append((b, end))
        return pts

    ch[f"arm_down_{side}"] = keys(f, path(1.2, 0.1, 0.2, back or 0.2))
    ch[f"arm_swing_{side}"] = keys(f, path(0.0, 0.5, -1.4, 0.0))
    ch[f"arm_yaw_{side}"] = keys(f, path(0.0, -0.5 * sign, 0.9 * sign * power, 0.0))
    ch[f"fore_{side}"] = keys(f, path(0.3, 1.2, 0.1, 0.3))
    ch["chest_twist"] = keys(f, path(0.0, -0.4 * sign, 0.5 * sign * power, 0.0))
    ch[f"arm_swing_{other}"] = keys(f, path(0.0, -0.3, 0.3, 0.0))
    ch[f"thigh_{'L' if side == 'R' else 'R'}"] = keys(f, path(0.0, -0.35, -0.4, 0.0))
    ch[f"thigh_{side}"] = keys(f, path(0.0, 0.2, 0.25, 0.0))
    ch["root_z"] = keys(f, path(0.0, -1.0, -1.5, 0.0))
    return ch


def swing_right(f: np.ndarray, p: SamplePose, legs: _Legs) -> Channels:
    return _swing(f, p.start, 246, 256, 260, p.end, "R", 1.0, True)


def swing_left(f: np.ndarray, p: SamplePose, legs: _Legs) -> Channels:
    return _swing(f, p.start, 281, 292, 295, p.end, "L", 1.3, False)


def recover(f: np.ndarray, p: SamplePose, legs: _Legs) -> Channels:
    """From 296's follow-through (its last frame) back to the stance."""
    prev = next(q for q in POSES if q.link == p.id)
    end = _swing(np.array([float(prev.end)]), prev.start, 281, 292, 295, prev.end, "L", 1.3, False)
    stance = _stance(np.array([0.0]))
    ch: Channels = {}
    for name in set(end) | set(stance):
        v0 = float(end.get(name, np.zeros(1))[0])
        v1 = float(stance.get(name, np.zeros(1))[0])
        ch[name] = keys(f, [(p.start, v0), (p.end, v1)])
    return ch


MOTIONS: Dict[str, Callable[[np.ndarray, SamplePose, _Legs], Channels]] = {
    "idle": idle, "walk": walk, "run": run, "jump": jump, "fall": fall, "land": land,
    "climb_up": climb_up, "climb_left": climb_left, "climb_right": climb_right,
    "swing_right": swing_right, "swing_left": swing_left, "recover": recover,
}


def _deltas(ch: Channels, n: int) -> Dict[str, np.ndarray]:
    """World-axis rotation (relative to the parent, at rest) of every animated bone."""
    z = np.zeros(n)

    def g(name: str) -> np.ndarray:
        return np.asarray(ch.get(name, z), dtype=np.float64)

    out = {
        "b": quat.mul(_q(_Y, g("root_roll")), _q(_X, g("root_pitch"))),
        "bau_Spine1": quat.mul(_q(_Z, g("chest_twist")), _q(_X, g("chest_pitch"))),
        "bau_Head": quat.mul(_q(_Z, g("head_yaw")), _q(_X, g("head_pitch"))),
        "bau_L_UpperArm": quat.mul(quat.mul(_q(_Z, g("arm_yaw_L")), _q(_X, g("arm_swing_L"))),
                                   _q(_Y, g("arm_down_L"))),
        "bau_R_UpperArm": quat.mul(quat.mul(_q(_Z, g("arm_yaw_R")), _q(_X, g("arm_swing_R"))),
                                   _q(_Y, -g("arm_down_R"))),
        "bau_L_Forearm": _q(_Z, -g("fore_L")),
        "bau_R_Forearm": _q(_Z, g("fore_R")),
    }
    for s in "LR":
        out[f"bad_{s}_Thigh"] = _q(_X, g(f"thigh_{s}"))
        out[f"bad_{s}_Calf"] = _q(_X, g(f"calf_{s}"))
        out[f"bad_{s}_Foot"] = _q(_X, g(f"foot_{s}"))
        sign = 1.0 if s == "L" else -1.0
        for fn in ("Finger1", "Finger11", "Finger01"):
            out[f"bbu_{s}_{fn}"] = _q(_Y, sign * g("curl"))
    return out


def _root_motion(f: np.ndarray, p: SamplePose) -> np.ndarray:
    """d_base position per frame: 0 at the pose's Start, then the table's velocity/lunge."""
    pos = np.zeros((len(f), 3))
    if p.root_velocity is not None:
        pos += np.outer((f - p.start) / FPS, np.array(p.root_velocity))
    if p.lunge is not None:
        a, b, disp = p.lunge
        u = np.clip((f - a) / (b - a), 0.0, 1.0)
        pos += np.outer(u * u * (3 - 2 * u), np.array(disp))
    return pos


def _frames_for(sk: SampleSkeleton, poses: Sequence[SamplePose], first: int, last: int,
                with_tpose: bool) -> AmbFile:
    bnc = sk.bnc
    nb, nd = bnc.num_bones, bnc.num_dummies
    nums = np.arange(first, last + 1)
    F = len(nums)
    rest_local = quat.normalize(bnc.rotations.astype(np.float64))
    rw = sk.world_rot
    legs = _Legs(sk)
    # every frame starts as the rest pose; T-pose frames stay exactly the .bnc values
    rot = np.repeat(bnc.rotations[None, :nb], F, axis=0).astype(np.float64)
    root = np.repeat(bnc.translations[None, 0], F, axis=0).astype(np.float64)
    dpos = np.repeat(bnc.translations[None, nb:], F, axis=0).astype(np.float64)
    drot = np.repeat(bnc.rotations[None, nb:], F, axis=0).astype(np.float64)
    covered = np.zeros(F, bool)
    covered[nums == 0] = with_tpose
    for p in poses:
        sel = (nums >= p.start) & (nums <= p.end)
        f = nums[sel].astype(np.float64)
        ch = MOTIONS[p.motion](f, p, legs)
        for name, d in _deltas(ch, len(f)).items():
            i = bnc.index(name)
            conj_rw = quat.conj(rw[i])
            rot[sel, i] = quat.canonical(quat.normalize(
                quat.mul(rest_local[i], quat.mul(conj_rw, quat.mul(d, rw[i])))))
        root[sel, 2] += ch.get("root_z", np.zeros(len(f)))
        dpos[sel, 0] = _root_motion(f, p)
        covered |= sel
    if not covered.all():
        raise AssertionError(f"frames {nums[~covered].tolist()} belong to no sample pose")
    tags = np.array([r for r in bnc.parent_refs[nb:]], dtype="S5")
    return AmbFile.from_arrays(fps=FPS, frame_numbers=nums, root_positions=root, rotations=rot,
                               dummy_parents=tags, dummy_positions=dpos, dummy_rotations=drot)


def build_own_amb(sk: SampleSkeleton) -> AmbFile:
    """The character's own frames (source 1): frame 0 = T-pose, then its poses."""
    mine = [p for p in POSES if p.source == 1]
    return _frames_for(sk, mine, 0, max(p.end for p in mine), with_tpose=True)


def build_shared_amb(sk: SampleSkeleton) -> AmbFile:
    """The sample ``character.amb`` (source 0), numbered from 1."""
    shared = [p for p in POSES if p.source == 0]
    return _frames_for(sk, shared, 1, max(p.end for p in shared), with_tpose=False)


__all__ = ["build_own_amb", "build_shared_amb", "keys", "MOTIONS", "BONE_NAMES", "DUMMY_NAMES"]
