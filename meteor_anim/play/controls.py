"""Key presses for a crowd: the game's keys pick the game's moves.

:class:`Controls` holds, per character, the weapon (a name of
:data:`~meteor_anim.model.controls.WEAPONS`, or None: every row of the key map counts, for a
table of one's own such as the sample character's), the anger (NaN: not counted) and the
heaven lance's stance, and the crowd's combo table (:class:`~meteor_anim.model.combos.ComboGraph`).
:meth:`Controls.press` picks each character's move with :func:`meteor_anim.model.combos.select`
(pure: the pose, the keys, on the ground or not, the weapon) and hands it to
:meth:`Crowd.queue <meteor_anim.play.crowd.Crowd.queue>`, which applies the game's timing and
gating (the NextPose window, Blend cut-ins) as for any queued move.  A move taken costs its
row's anger (MeteorController.CheckPos deducts it when it accepts).

Events (in the crowd's log): ``pressed`` (``pose``: the pose playing, ``move``: the move picked,
``keys``: the key sequence of the game's key map that picked it) or ``press_unanswered``
(``reason``: :data:`PRESS_REASONS`), and the queue's own ``queued`` / ``queue_refused`` /
``pose_started`` (listed before ``pressed`` at the same time: events.KINDS order).
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np

from ..errors import MeteorError
from ..model.combos import REASONS as PRESS_REASONS
from ..model.combos import Choice, ComboGraph, check_weapon, parse_keys, select
from .events import SEQUENCE_NAMES
from .table import PlayerError

__all__ = ["Controls", "KeyPresses", "PRESS_REASONS", "SEQUENCE_NAMES", "allowed_matrix"]

_CODE_OF = {name: i for i, name in enumerate(SEQUENCE_NAMES) if name}


def allowed_matrix(graph: ComboGraph, pose_ids: np.ndarray) -> np.ndarray:
    """(M, M) bool over a pose table's poses: ``[i, j]`` = the table lets pose ``j`` follow
    pose ``i``, or ``j`` is none of the table's moves (walking, jumping, idle: not its to refuse)."""
    ids = [int(p) for p in pose_ids]
    col = {p: j for j, p in enumerate(ids)}
    m = np.zeros((len(ids), len(ids)), bool)
    m[:, [j for j, p in enumerate(ids) if not graph.is_move(p)]] = True
    for i, p in enumerate(ids):
        js = [col[t] for t in graph.targets(graph.lookup_pose(p)) if t in col]
        if js:
            m[i, js] = True
    return m


class Controls:
    """The key-press state of a crowd (see the module).  Made by :meth:`Crowd.press` on
    first use; set ``weapon``, ``anger``, ``stance`` through :meth:`set`."""

    def __init__(self, crowd: Any, graph: ComboGraph) -> None:
        self.graph = graph
        c = crowd.count
        self.weapon: List[Optional[str]] = [None] * c
        self.anger = np.full(c, np.nan)
        self.stance = np.zeros(c, np.int8)
        self.allowed = allowed_matrix(graph, crowd.table.pose_ids)
        self._cache: Dict[Tuple[int, str, bool, Optional[str], float, int], Choice] = {}

    def set(self, rows: np.ndarray, *, weapon: Union[None, str, bool] = False, anger: Optional[float] = None,
            stance: Optional[int] = None) -> None:
        """Set the weapon (``False``: leave it; None: no weapon), anger, stance of ``rows``."""
        if weapon is not False:
            check_weapon(weapon)   # type: ignore[arg-type]
            for r in rows:
                self.weapon[int(r)] = weapon   # type: ignore[assignment]
        if anger is not None:
            a = float(anger)
            if not (np.isnan(a) or 0.0 <= a <= 1000.0):
                raise MeteorError(f"anger must be in [0, 1000] (or NaN: not counted), got {anger!r}")
            self.anger[rows] = a
        if stance is not None:
            if int(stance) not in (0, 1, 2):
                raise MeteorError(f"stance must be 0, 1 or 2 (the heaven lance's), got {stance!r}")
            self.stance[rows] = int(stance)

    def choose(self, pose: int, keys: str, on_ground: bool, row: int) -> Choice:
        """The move a press of ``keys`` picks for character ``row`` playing ``pose``."""
        a = float(self.anger[row])
        key = (int(pose), keys, bool(on_ground), self.weapon[row], a, int(self.stance[row]))
        c = self._cache.get(key)
        if c is None:
            c = select(self.graph, pose, keys, on_ground=bool(on_ground), weapon=self.weapon[row],
                       anger=None if np.isnan(a) else a, stance=int(self.stance[row]))
            if len(self._cache) > 4096:
                self._cache.clear()
            self._cache[key] = c
        return c

    def press(self, crowd: Any, keys: str, rows: np.ndarray) -> np.ndarray:
        """Press ``keys`` for ``rows``: returns the move each took (-1: none)."""
        k = parse_keys(keys)
        ids = crowd.pose_ids[rows]
        ground = crowd.on_ground[rows]
        moves = np.full(rows.size, -1, np.int64)
        costs = np.zeros(rows.size)
        seq = np.zeros(rows.size, np.int8)
        why = np.zeros(rows.size, np.int8)
        for n, r in enumerate(rows):
            c = self.choose(int(ids[n]), k, bool(ground[n]), int(r))
            if c and not crowd.table.has(c.pose):
                why[n] = PRESS_REASONS.index("not_playable")
                continue
            moves[n], costs[n], why[n] = c.pose, c.anger, c.code
            seq[n] = _CODE_OF.get(c.keys, 0)
        log = crowd._log
        picked = moves >= 0
        log.add("press_unanswered", rows[~picked], crowd.time, ids[~picked], moves[~picked], code=why[~picked])
        log.add("pressed", rows[picked], crowd.time, ids[picked], moves[picked], code=seq[picked])
        out = np.full(rows.size, -1, np.int64)
        if picked.any():
            pr = rows[picked]
            took = crowd.queue(moves[picked], pr, allow_any=True)
            # queue answers in sorted row order
            order = np.argsort(pr, kind="stable")
            ok = np.empty(pr.size, bool)
            ok[order] = took
            got = np.nonzero(picked)[0][ok]
            out[got] = moves[got]
            paid = rows[got]
            self.anger[paid] = np.where(np.isnan(self.anger[paid]), np.nan, self.anger[paid] - costs[got])
        return out


class KeyPresses:
    """:class:`~meteor_anim.play.crowd.Crowd`'s key-press methods (a mixin: the crowd keeps its
    combo table in ``combos`` and its :class:`Controls` in ``_controls``)."""

    combos: Any
    _controls: Any

    def _rows(self, chars: Any) -> np.ndarray:      # the crowd's own (checked character indices)
        raise NotImplementedError

    @property
    def controls(self) -> Any:
        """The key-press state (:class:`~meteor_anim.play.controls.Controls`: weapon, anger,
        stance per character); needs a combo table."""
        if self._controls is None:
            if self.combos is None:
                raise PlayerError("no combo table: the folder has no characteract (pass combos= a ComboGraph)")
            self._controls = Controls(self, self.combos)
        return self._controls

    def press(self, keys: str, chars: Any = None) -> np.ndarray:
        """Press ``keys`` (the game's letters: W A S D directions relative to the facing, J
        attack, K jump, L defence; e.g. ``"SJ"``): each character's move is the one the keys
        pick among its pose's links (:func:`meteor_anim.model.combos.select`, with its
        weapon, see :meth:`set_controls`), then queued as :meth:`queue` queues.  Returns the
        move each character of ``chars`` (sorted) took, -1 for none; events ``pressed`` /
        ``press_unanswered`` say what was picked or why not."""
        return self.controls.press(self, keys, self._rows(chars))

    def set_controls(self, chars: Any = None, *, weapon: Any = False, anger: Optional[float] = None,
                     stance: Optional[int] = None) -> None:
        """The weapon (a name of ``model.controls.WEAPONS``; None: no weapon, every row of the
        key map counts), anger (NaN: not counted, the default) and heaven-lance stance
        :meth:`press` picks with."""
        self.controls.set(self._rows(chars), weapon=weapon, anger=anger, stance=stance)

