"""Run a ``simulate`` script (:mod:`.script`) on a character and report every tick.

Tick ``i`` is at ``t = i * dt``: the player advances by ``dt`` (tick 0 does not), then the
commands due by ``t`` run in order, then the tick is recorded: where the character is after
moving up to ``t``, the pose shown, and the events since the last tick.  Output (native
space, a public contract)::

    {"ticks": [{"t", "position": [x, y, z], "velocity": [vx, vy, vz], "facing_deg",
                "on_ground", "touching_wall", "pose", "frame", "blending", "events": [...]}]}

:data:`HANDLERS` maps each script action to what it does to the crowd; the
character-motion issue adds its own (``jump``, ``target``).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Callable, Dict, List, Optional

from ..errors import MeteorError

if TYPE_CHECKING:   # the module stays light: the package root binds ``simulate`` eagerly
    import numpy as np

    from ..model.character import Character
    from .crowd import Crowd
    from .script import Command, Script

__all__ = ["simulate", "HANDLERS", "tick_record"]


def _play(crowd: Crowd, cmd: Command) -> None:
    crowd.play(int(cmd.value), None, cmd.blend, cmd.mode)


def _queue(crowd: Crowd, cmd: Command) -> None:
    crowd.queue(int(cmd.value), None, cmd.blend, cmd.mode)


def _face(crowd: Crowd, cmd: Command) -> None:
    crowd.set_facing(float(cmd.value))


#: script action -> what it does
HANDLERS: Dict[str, Callable[[Crowd, Command], None]] = {"play": _play, "queue": _queue, "face_deg": _face}


def tick_record(crowd: Crowd, t: float, records: np.ndarray) -> Dict[str, Any]:
    """One entry of ``ticks`` for character 0 of ``crowd``."""
    s = crowd.state(0)
    s["t"] = round(t, 9)
    s["events"] = [e.to_dict() for e in crowd.events(0, records)]
    for k in ("position", "velocity"):
        if not all(math.isfinite(v) for v in s[k]):
            raise MeteorError(f"simulate: tick at t = {t:g} s: the {k} is not finite")
    return s


def simulate(character: Character, script: Script, *, crowd: Optional[Crowd] = None,
             handlers: Optional[Dict[str, Callable[[Crowd, Command], None]]] = None,
             record: Optional[Callable[[Crowd, Dict[str, Any]], None]] = None,
             **options: Any) -> Dict[str, Any]:
    """Play ``script`` on ``character`` (one character; ``options`` go to :class:`Crowd`).

    ``handlers`` replaces :data:`HANDLERS` (character motion adds ``jump`` and ``target``);
    ``record(crowd, tick)`` may add fields to each tick's entry."""
    table = HANDLERS if handlers is None else handlers
    import numpy as np

    from .crowd import Crowd
    cr = crowd if crowd is not None else Crowd(character, 1, **options)
    cr.place(script.position)
    cr.set_facing(script.facing_deg)
    cmds = list(script.commands)
    nxt = 0
    ticks: List[Dict[str, Any]] = []
    dt = script.dt
    for i in range(script.num_ticks):
        t = i * dt
        parts = []
        if i:
            parts.append(cr.update(dt))
        while nxt < len(cmds) and cmds[nxt].t <= t + 1e-9:
            cmd = cmds[nxt]
            handler = table.get(cmd.action)
            if handler is None:   # the schema and HANDLERS disagree: a programming error
                raise MeteorError(f"simulate: no handler for the action {cmd.action!r}")
            try:
                handler(cr, cmd)
            except MeteorError as e:
                raise MeteorError(f"simulate: commands at t = {cmd.t:g} s ({cmd.action}): {e}") from None
            nxt += 1
        parts.append(cr.take_events())
        rec = np.concatenate(parts) if len(parts) > 1 else parts[0]
        entry = tick_record(cr, t, rec)
        if record is not None:
            record(cr, entry)
        ticks.append(entry)
    return {"ticks": ticks}
