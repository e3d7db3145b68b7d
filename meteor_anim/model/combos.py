"""The combo graph (pose -> the moves that may follow) and the choice a key press makes.

Built from the game's ``characteract`` (:mod:`meteor_anim.formats.characteract`) the way
the remake builds it (``Assets/Meteor/ResLoader/ActionInterrupt.cs`` ``Init``, about
402-615): idle (0) and the "level 0" poses (:data:`~meteor_anim.model.controls.START_POSES`:
running, jumping, dodging, ready, ...) lead to the first pose of every group; each pose of
a group belongs to that group's row; each link line adds its targets to its pose (a
repeat once).  The key map and the weapons' rows are facts in
:mod:`meteor_anim.model.controls`.

:func:`select` is the game's choice (InputBase.cs ``InputModule.OnKeyDown`` and
``InputItem.Check``), a pure function of the pose, the keys and the character's state;
:func:`accepts_input` is ``AcceptInput``.  The player (:mod:`meteor_anim.play`) adds the
timing: the NextPose window, Blend cut-ins.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Dict, Iterator, List, Optional, Tuple, Union

from ..errors import MeteorError
from ..formats.characteract import CharacterAct
from . import controls as K

__all__ = ["ComboGraph", "Choice", "REASONS", "select", "accepts_input", "parse_keys", "completes", "load_combos",
           "move_list",
           "check_weapon"]


class ComboGraph:
    """Which move may follow which, and the row of every grouped pose.

    ``targets(pose)``: the moves that may follow ``pose`` (file order, without repeats);
    ``row_of(pose)``: its group's row (None outside every group); ``row_poses(row)``; ``problems``:
    what the remake could not have loaded (a pose in two groups, a target in no group and
    no earlier link), each with its line; such entries are left out here.
    """

    def __init__(self, table: CharacterAct, path: Union[str, os.PathLike, None] = None) -> None:
        self.path = None if path is None else str(path)
        self.table = table
        self._targets: Dict[int, List[int]] = {K.IDLE: []}
        self._row: Dict[int, int] = {}
        self._rows: Dict[int, Tuple[int, ...]] = {}
        self.problems: List[str] = []
        starters: List[int] = []
        level0 = sorted(K.START_POSES)
        for p in level0:
            self._targets[p] = []
        where = f"{self.path or 'characteract'}"
        for g in table.groups:
            fresh = [p for p in g.poses if p not in self._targets]
            if len(fresh) < len(g.poses):
                twice = sorted(set(g.poses) - set(fresh))
                self.problems.append(f"{where}:{g.line}: group of row {g.row} repeats pose(s) "
                                     f"{', '.join(map(str, twice))} already known (the remake stops loading here)")
            self._rows[g.row] = tuple(g.poses)
            for p in fresh:
                self._row[p] = g.row
                self._targets[p] = []
            if g.first in fresh:
                starters.append(g.first)
        for p in [K.IDLE, *level0]:
            self._targets[p].extend(starters)
        for k in table.links:
            own = self._targets.setdefault(k.source, [])
            for t in k.targets:
                if t not in self._targets:
                    self.problems.append(f"{where}:{k.line}: pose {k.source}'s target {t} is in no group and "
                                         f"no earlier link (the remake stops loading here)")
                elif t not in own:
                    own.append(t)

    # lookups ------------------------------------------------------------------------------
    def knows(self, pose: int) -> bool:
        """Whether ``pose`` is in the table (grouped, linked, idle or a level-0 pose)."""
        return int(pose) in self._targets

    def targets(self, pose: int) -> Tuple[int, ...]:
        return tuple(self._targets.get(int(pose), ()))

    def row_of(self, pose: int) -> Optional[int]:
        return self._row.get(int(pose))

    def row_poses(self, row: int) -> Tuple[int, ...]:
        return self._rows.get(int(row), ())

    @property
    def rows(self) -> Dict[int, Tuple[int, ...]]:
        return dict(self._rows)

    def lookup_pose(self, pose: int) -> int:
        """The pose whose links a press from ``pose`` uses: idle for dodges, rolls, ready poses
        and lying on the floor (:data:`~meteor_anim.model.controls.AS_IDLE`)."""
        return K.IDLE if int(pose) in K.AS_IDLE else int(pose)

    def allows(self, pose: int, target: int) -> bool:
        """Whether the table lets ``target`` follow ``pose``."""
        return int(target) in self._targets.get(self.lookup_pose(pose), ())

    def is_move(self, pose: int) -> bool:
        """Whether ``pose`` is one of the table's moves (in a group): the ones it may refuse."""
        return int(pose) in self._row

    def links(self) -> Iterator[Tuple[int, int]]:
        """Every (pose, next move) of the link lines, in file order, repeats once."""
        for k in self.table.links:
            seen = set()
            for t in k.targets:
                if t not in seen and t in self._targets:
                    seen.add(t)
                    yield k.source, t

    def weapon_of(self, pose: int) -> Tuple[str, ...]:
        """The weapons whose rows hold ``pose`` (empty outside every group)."""
        r = self.row_of(pose)
        return () if r is None else K.row_weapons(r)


#: why a press picked nothing (:attr:`Choice.code`; the player's ``press_unanswered`` events)
REASONS = ("none", "not_in_table", "no_move", "not_this_weapon", "stance", "anger", "on_ground_only",
           "no_weapon", "direction_only", "not_playable")
_R = {name: i for i, name in enumerate(REASONS)}


@dataclass(frozen=True)
class Choice:
    """What a press picked: ``pose`` (-1: nothing), the row and key sequence that picked it,
    the anger it costs, or ``reason`` why nothing was picked (and its :data:`REASONS` code)."""

    pose: int
    row: int = 0
    keys: str = ""
    anger: int = 0
    reason: str = ""
    code: int = 0

    def __bool__(self) -> bool:
        return self.pose >= 0


def parse_keys(keys: str) -> str:
    """The keys as the game's letters (upper case, blanks dropped); anything else is a
    :class:`MeteorError` naming the letters the game has."""
    if not isinstance(keys, str):
        raise MeteorError(f"keys must be a string of the letters {K.KEYS}, got {type(keys).__name__}")
    k = "".join(keys.split()).upper()
    bad = sorted(set(k) - set(K.KEYS))
    if not k or bad:
        raise MeteorError(f"keys must be letters of {K.KEYS} (W A S D: directions, J attack, K jump, L defence), "
                          f"got {keys!r}")
    if len(k) > 16:
        raise MeteorError(f"at most 16 keys in one press, got {len(k)}")
    return k


def completes(sequence: str, keys: str) -> bool:
    """Whether pressing ``keys`` completes ``sequence`` on its last key: each of the game's
    sequences advances on its next letter and ignores the others (InputItem.OnKeyDown)."""
    if not keys or sequence[-1] != keys[-1]:
        return False
    i = 0
    for c in keys[:-1]:
        if i < len(sequence) - 1 and c == sequence[i]:
            i += 1
    return i == len(sequence) - 1


def _weapon_row(weapon: Optional[str], row: int, anger: Optional[float],
                stance: int) -> Tuple[bool, int, str, int]:
    if weapon is None:
        return True, 0, "", 0
    spec = K.WEAPON_ROWS[weapon].get(row)
    if spec is None:
        return False, 0, f"row {row} is not the {weapon}'s", _R["not_this_weapon"]
    if spec.stance is not None and spec.stance != stance:
        return False, 0, f"row {row} needs the {weapon}'s stance {spec.stance}", _R["stance"]
    if anger is not None and spec.anger and anger < spec.anger:
        return False, spec.anger, f"row {row} costs {spec.anger} anger, {anger:g} left", _R["anger"]
    return True, spec.anger, "", 0


def check_weapon(weapon: Optional[str]) -> Optional[str]:
    if weapon is not None and weapon not in K.WEAPONS:
        raise MeteorError(f"unknown weapon {weapon!r}; expected one of {', '.join(K.WEAPON_NAMES)}")
    return weapon


def select(graph: ComboGraph, pose: int, keys: str, *, on_ground: bool = True, weapon: Optional[str] = None,
           anger: Optional[float] = None, stance: int = 0) -> Choice:
    """The move a press of ``keys`` picks from ``pose`` (input timing aside: see
    :func:`accepts_input`).

    ``weapon`` (a name of :data:`~meteor_anim.model.controls.WEAPONS`) limits the rows to the
    weapon's, as the game always does; None accepts every row (a table of one's own, the
    sample character).  ``anger`` None does not count anger; a number refuses rows that cost
    more.  ``stance`` is the heaven lance's (0-2).  ``K`` (jump) and ``L`` (defence) are not
    combos: they give the jump pose for the direction pressed with them and the weapon's
    defence pose, from a pose that takes input.
    """
    k = parse_keys(keys)
    check_weapon(weapon)
    here = graph.lookup_pose(pose)
    last = k[-1]
    if last == K.JUMP:
        if not on_ground:
            return Choice(-1, keys=k, reason="a jump starts on the ground", code=_R["on_ground_only"])
        dirs = [c for c in k[:-1] if c in K.DIRECTIONS]
        return Choice(K.JUMP_POSES[dirs[-1] if dirs else ""], keys=K.JUMP)
    if last == K.DEFENCE:
        if weapon is None:
            return Choice(-1, keys=k, reason="defence needs a weapon (its defence pose)", code=_R["no_weapon"])
        return Choice(K.DEFENCE_POSES[weapon], keys=K.DEFENCE)
    if last != K.ATTACK:
        return Choice(-1, keys=k, reason="a direction alone is a move of the stick, not a combo",
                      code=_R["direction_only"])
    if not graph.knows(here):
        return Choice(-1, keys=k, reason=f"pose {pose} is not in the combo table", code=_R["not_in_table"])
    targets = graph.targets(here)
    why, why_code = "", 0
    for seq in reversed(K.KEY_SEQUENCES):
        if not completes(seq.keys, k):
            continue
        for row in (seq.ground if on_ground else seq.air):
            in_row = graph.row_poses(row)
            for t in targets:
                if t in in_row:
                    ok, cost, no, code = _weapon_row(weapon, row, anger, stance)
                    if ok:
                        return Choice(t, row, seq.keys, cost)
                    if not why:
                        why, why_code = no, code
    where = "on the ground" if on_ground else "in the air"
    return Choice(-1, keys=k, reason=why or f"no move of pose {pose} answers {k} {where}",
                  code=why_code or _R["no_move"])


def accepts_input(graph: Optional[ComboGraph], pose: int, frame: int, next_window: Optional[Tuple[int, int]]) -> bool:
    """MeteorController.AcceptInput: whether ``pose`` at ``frame`` takes a press at all
    (``next_window``: its NextPose (start, end) frames, or None).  The pose-id rules and the
    window are the input gate's (:mod:`meteor_anim.model.input_gate`, one table); what it
    leaves to the key table is decided here: a pose none of its rules names and without
    NextPose takes input only when the table lists moves for it (MC 309-318)."""
    import numpy as np

    from . import input_gate as G
    p = int(pose)
    has_next = next_window is not None
    kind = G.gate_kind(np.array([p]), np.array([has_next]))
    lo, hi = next_window if next_window is not None else (0, 0)
    ok = int(G.gate(kind, np.array([int(frame)]), np.array([lo]), np.array([hi]), np.zeros(1))[0]) == G.OK
    named = any(a <= p <= b for a, b, _, _ in G.POSE_GATE)
    if ok and not has_next and not named:
        ok = graph is not None and bool(graph.targets(p))
    return ok


def load_combos(path: Union[str, os.PathLike]) -> ComboGraph:
    """Read a ``characteract`` file into its graph."""
    from ..formats import read
    table = read(path)
    if not isinstance(table, CharacterAct):
        raise MeteorError(f"{path}: not a combo table (characteract)")
    return ComboGraph(table, path)


def move_list(graph: ComboGraph, *, weapon: Optional[str] = None, from_pose: Optional[int] = None,
              anger: Optional[float] = None) -> List[Dict[str, Any]]:
    """From each pose, the moves that may follow and the keys that lead there: the data of
    ``meteor-anim combos``.

    One entry per pose (idle, then every pose with a link line, in file order; only
    ``from_pose`` when given), each with its ``moves``: every link of the table (for idle:
    the first pose of every group), with the move's ``row``, the ``weapons`` whose row it is,
    the key sequences whose row list names that row (``keys`` on the ground, ``air_keys``)
    and those that actually pick it (``picked_by``, ``picked_in_air_by``: a sequence may
    pick another link of the same pose first).  A pose's ``weapons`` are those of its own
    row; ``only_weapon`` names the one weapon all its links lead to, if there is one.
    ``weapon`` keeps the moves of that weapon's
    rows and picks as that weapon; without it each move is picked as its own row's weapon.
    """
    check_weapon(weapon)
    if from_pose is not None:
        if not graph.knows(from_pose):
            raise MeteorError(f"pose {from_pose} is not in the combo table")
        sources = [int(from_pose)]
    else:
        sources = [K.IDLE] + list(dict.fromkeys(k.source for k in graph.table.links))
    out: List[Dict[str, Any]] = []
    for s in sources:
        moves = []
        for t in graph.targets(graph.lookup_pose(s)):
            row = graph.row_of(t)
            owners = K.row_weapons(row) if row is not None else ()
            if weapon is not None and weapon not in owners:
                continue
            as_weapon = weapon if weapon is not None else (owners[0] if owners else None)
            picked = {True: [], False: []}  # type: Dict[bool, List[str]]
            if row is not None and (as_weapon is not None or not owners):
                for ground in (True, False):
                    for seq in K.KEY_SEQUENCES:
                        if row in (seq.ground if ground else seq.air):
                            c = select(graph, s, seq.keys, on_ground=ground, weapon=as_weapon, anger=anger)
                            if c.pose == t:
                                picked[ground].append(seq.keys)
            moves.append({"pose": t, "row": row, "weapons": list(owners),
                          "keys": [q.keys for q in K.KEY_SEQUENCES if row is not None and row in q.ground],
                          "air_keys": [q.keys for q in K.KEY_SEQUENCES if row is not None and row in q.air],
                          "picked_by": picked[True], "picked_in_air_by": picked[False]})
        if moves or from_pose is not None:
            every = {tuple(K.row_weapons(r)) for r in (graph.row_of(t) for t in graph.targets(graph.lookup_pose(s)))
                     if r is not None}
            only = next(iter(every))[0] if len(every) == 1 and len(next(iter(every))) == 1 else None
            out.append({"pose": s, "row": graph.row_of(s), "weapons": list(graph.weapon_of(s)),
                        "only_weapon": only, "moves": moves})
    return out
