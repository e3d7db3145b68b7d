"""``simulate`` with character motion: the player's script run through a World.

The player's runner (:func:`meteor_anim.play.simulate.simulate`) with a :class:`WorldMover`
(the endless floor at z = 0 unless a world is given) and two more script actions:
``{"t": 1.0, "jump": 368.8}`` (take-off speed; ``"direction": "forward"`` (or back, left,
right) adds the game's horizontal jump speed, 180 forward, 100 otherwise),
``{"t": 1.2, "wall_kick": true}`` (the jump key in the air, :meth:`Body.wall_kick`: off a wall
run 100 off the wall and 200 up, or 100 up; rising in a jump beside a wall 100 away from it and
447.2 up; else nothing), ``{"t": 2.0, "target": [x, y, z]}`` / ``{"t": 2.0, "target": null}`` and
``{"t": 0.0, "move": "forward"}`` (the stick held for walking and running: forward, back,
left, right or ``[right, forward]`` in [-1, 1], null to let go; optional ``"speed"``, the
character's move speed, 1000: 135 units/s forward, 45 otherwise, on the ground; the game
moves its walks and runs this way, their frames do not move d_base).  ``{"t": 1.0, "queue":
300}`` goes through :meth:`WorldMover.queue` (a move started in the air zeroes the vertical
speed, as in the game).  The script's ``"integrator"`` (``"exact"`` or ``"game"``) is the
mover's.  Each tick gains ``contact_normal``: the normal of the most wall-like surface the
character touched in that tick (``[x, y, z]``), or null.  ``on_ground`` and
``touching_wall`` are the controller's.
"""
from __future__ import annotations

import csv
import io
import math
from typing import Any, Dict, List, Optional

from ..errors import MeteorError
from ..model.character import Character
from ..play.crowd import Crowd
from ..play.script import Command, Script
from ..play.simulate import HANDLERS
from ..play.simulate import simulate as _play_simulate
from . import constants as K
from .driver import WorldMover
from .world import World

__all__ = ["simulate", "MOTION_HANDLERS", "CSV_COLUMNS", "to_csv"]


def _mover(crowd: Crowd) -> WorldMover:
    m = crowd.mover
    if not isinstance(m, WorldMover):
        raise MeteorError("jump and target need character motion (a WorldMover)")
    return m


def _jump(crowd: Crowd, cmd: Command) -> None:
    _mover(crowd).jump(0, float(cmd.value), cmd.extra.get("direction"))


def _wall_kick(crowd: Crowd, cmd: Command) -> None:
    _mover(crowd).wall_kick(0)


def _move(crowd: Crowd, cmd: Command) -> None:
    v = cmd.value
    _mover(crowd).set_move(0, v if v is None or isinstance(v, str) else (float(v[0]), float(v[1])),
                           float(cmd.extra.get("speed", K.MOVE_SPEED)))


def _queue(crowd: Crowd, cmd: Command) -> None:
    _mover(crowd).queue(0, int(cmd.value), cmd.blend, cmd.mode)


def _target(crowd: Crowd, cmd: Command) -> None:
    _mover(crowd).set_target(0, None if cmd.value is None else [float(v) for v in cmd.value])


#: the player's handlers plus character motion's
MOTION_HANDLERS = {**HANDLERS, "queue": _queue, "jump": _jump, "target": _target, "wall_kick": _wall_kick,
                   "move": _move}


def simulate(character: Character, script: Script, world: Optional[World] = None, *,
             snap: bool = True, warp: bool = True, weapon: Any = None, **options: Any) -> Dict[str, Any]:
    """Run ``script`` on ``character`` in ``world`` (default: the endless floor at z = 0).
    ``options`` go to :class:`~meteor_anim.play.crowd.Crowd`.  Each tick also lists its
    ``attack_volumes`` (play/attack_volumes.py): while an Attack window is open, the boxes
    that strike (the bones it names; the ``weapon``'s hit boxes when it names ``weapon``),
    as world boxes ``{kind, name, min, max}``; empty otherwise."""
    from ..play.attack_volumes import AttackVolumes
    w = world if world is not None else World.endless_floor()
    mover = WorldMover(w, 1, snap=snap, warp=warp, integrator=script.integrator)
    crowd = Crowd(character, 1, mover=mover, **options)
    crowd.place(script.position)
    mover.bind(crowd)
    if weapon is not None:
        crowd.set_weapon(weapon)
    volumes = AttackVolumes(character, None if crowd.weapon is None else crowd.weapon.held)

    def record(cr: Crowd, tick: Dict[str, Any]) -> None:
        n = mover.contact_normal(0)
        if n is not None and not all(math.isfinite(float(v)) for v in n):
            raise MeteorError(f"simulate: tick at t = {tick['t']:g} s: the contact normal is not finite")
        tick["contact_normal"] = None if n is None else [round(float(v), 9) + 0.0 for v in n]   # no -0.0
        live: List[Dict[str, Any]] = []
        a = int(cr.attack[0])
        if a >= 0:
            pose = character.pose(tick["pose"])
            if a < len(pose.attacks):
                wm = cr.weapon_mat
                live = volumes.live(pose.attacks[a].bones, cr.world_mat[0], None if wm is None else wm[0],
                                    tick["position"], tick["facing_deg"])
        tick["attack_volumes"] = live

    return _play_simulate(character, script, crowd=crowd, handlers=MOTION_HANDLERS, record=record)


#: columns of the trajectory CSV (one row per tick)
CSV_COLUMNS = ("t", "x", "y", "z", "vx", "vy", "vz", "facing_deg", "on_ground", "touching_wall",
               "nx", "ny", "nz", "pose", "frame")


def to_csv(result: Dict[str, Any]) -> str:
    """The trajectory of a simulate result as CSV text (header + one row per tick)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for t in result["ticks"]:
        n = t.get("contact_normal") or ["", "", ""]
        w.writerow([f"{t['t']:.6f}", *(f"{v:.6f}" for v in t["position"]), *(f"{v:.6f}" for v in t["velocity"]),
                    f"{t['facing_deg']:.6f}", int(t["on_ground"]), int(t["touching_wall"]),
                    *("" if v == "" else f"{v:.6f}" for v in n), t["pose"], t["frame"]])
    return buf.getvalue()


def rows(result: Dict[str, Any]) -> List[Dict[str, Any]]:
    """The ticks as flat rows (for tables and plots)."""
    return [dict(zip(CSV_COLUMNS, r)) for r in csv.reader(io.StringIO(to_csv(result)))][1:]
