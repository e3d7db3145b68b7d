"""Per-pose movement flags of the game's action table.

The game's ``.pos`` files do not say which poses ignore root motion or gravity; the remake
(``365082218/meteor_original_ios``, commit fd705f38) keeps them in its own action table,
``Assets/Resources/Action.json`` (one entry per pose id with 0/1 fields ``IgnoreMove``,
``IgnoreGravity``, ``IgnoreXZVelocity``, read by ``Assets/Meteor/ResLoader/PoseStatus.cs``:
``IgnoreActionMove``, ``IgnoreGravity``, ``IgnoreVelocityXZ``).  The id sets below record
which pose ids carry each flag there (facts, listed here so the library needs no remake
files).  What the flags do (game-behaviour notes sections 5 and 6):

* ``ignore_move``: the pose contributes no root motion (the ``d_base`` travel is not applied);
* ``ignore_gravity``: vertical speed is held at zero while the pose plays;
* ``ignore_xz_velocity``: horizontal speed is scaled by :data:`XZ_VELOCITY_SCALE` while it plays.

Users pass their own :class:`ActionFlags` (or ``None`` / :data:`NO_FLAGS` for none) to the
player and the motion driver.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import FrozenSet, Iterable, Optional

from ..errors import MeteorError

__all__ = ["ActionFlags", "GAME_FLAGS", "NO_FLAGS", "XZ_VELOCITY_SCALE", "IGNORE_MOVE", "IGNORE_GRAVITY",
           "IGNORE_XZ_VELOCITY", "resolve_flags"]

#: horizontal speed factor of ``IgnoreXZVelocity`` poses (game-behaviour notes section 6)
XZ_VELOCITY_SCALE = 0.3


def _ids(*parts: Iterable[int]) -> FrozenSet[int]:
    return frozenset(i for p in parts for i in p)


#: pose ids with ``IgnoreMove: 1`` in the remake's Action.json (72 poses)
IGNORE_MOVE: FrozenSet[int] = _ids(
    [118], range(151, 164), [180], range(200, 203), range(204, 213), range(214, 219), [226, 227, 246, 247, 252],
    [260, 261, 265, 282, 310, 311, 326, 327, 329], range(331, 335), range(338, 343), range(427, 430),
    [458, 459, 467, 478, 479, 483, 484, 488, 489, 535, 541, 542, 551, 557])

#: pose ids with ``IgnoreGravity: 1`` (39 poses)
IGNORE_GRAVITY: FrozenSet[int] = _ids(
    [100], range(202, 205), [214, 226, 227, 228, 229, 235, 245, 246, 247, 253, 260, 261, 298, 314, 325, 326, 338],
    [405, 406, 410, 425, 426, 458, 471, 478, 479], range(530, 534), [551, 554, 558, 562, 563])

#: pose ids with ``IgnoreXZVelocity: 1`` (18 poses)
IGNORE_XZ_VELOCITY: FrozenSet[int] = _ids(
    [227, 229, 235, 236, 252, 256, 265, 446, 465, 478], range(526, 534))


@dataclass(frozen=True)
class ActionFlags:
    """Which pose ids ignore root motion, gravity, or horizontal speed (see the module)."""

    ignore_move: FrozenSet[int] = frozenset()
    ignore_gravity: FrozenSet[int] = frozenset()
    ignore_xz_velocity: FrozenSet[int] = frozenset()
    xz_velocity_scale: float = XZ_VELOCITY_SCALE

    def __post_init__(self) -> None:
        for name in ("ignore_move", "ignore_gravity", "ignore_xz_velocity"):
            object.__setattr__(self, name, frozenset(int(i) for i in getattr(self, name)))
        s = float(self.xz_velocity_scale)
        if not (0.0 <= s <= 1.0):
            raise MeteorError(f"ActionFlags.xz_velocity_scale must be in [0, 1], got {self.xz_velocity_scale!r}")
        object.__setattr__(self, "xz_velocity_scale", s)


#: the game's table (the remake's Action.json)
GAME_FLAGS = ActionFlags(IGNORE_MOVE, IGNORE_GRAVITY, IGNORE_XZ_VELOCITY)
#: no pose flagged: the behaviour before flags were modelled
NO_FLAGS = ActionFlags()

def resolve_flags(flags: Optional[object]) -> ActionFlags:
    """``None`` means no flags; an :class:`ActionFlags` is used as given."""
    if flags is None:
        return NO_FLAGS
    if isinstance(flags, ActionFlags):
        return flags
    raise MeteorError(f"flags must be an ActionFlags or None, got {type(flags).__name__}")
