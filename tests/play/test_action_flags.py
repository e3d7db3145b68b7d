"""IgnoreMove poses give no root motion; ``flags=None`` restores the unflagged player."""
from __future__ import annotations

import numpy as np

from meteor_anim.model.action_flags import GAME_FLAGS, NO_FLAGS, ActionFlags
from meteor_anim.play import ActionPlayer, Crowd

DT = 1.0 / 30.0


def _walk(sample, flags, pose: int = 140, ticks: int = 20) -> np.ndarray:
    pl = ActionPlayer(sample, flags=flags)
    pl.play(pose, blend=0)
    for _ in range(ticks):
        pl.update(DT)
    return pl.position


def test_flagged_pose_moves_zero_unflagged_moves(sample) -> None:
    moved = _walk(sample, GAME_FLAGS)                         # walk 140 is not flagged in the game
    assert np.linalg.norm(moved[:2]) > 10.0
    held = _walk(sample, ActionFlags(ignore_move={140}))      # the same walk, flagged IgnoreMove
    assert np.array_equal(held, np.zeros(3))


def test_empty_flags_restore_old_behaviour(sample) -> None:
    flagged = ActionFlags(ignore_move={140, 144})
    a, b = _walk(sample, None), _walk(sample, NO_FLAGS)
    assert np.array_equal(a, b)
    assert np.array_equal(a, _walk(sample, GAME_FLAGS))       # 140 unflagged either way
    assert not np.array_equal(a, _walk(sample, flagged))


def test_game_table_flags_the_jump(sample) -> None:
    cr = Crowd(sample, 2)
    tb = cr.table
    assert cr.ignore_move[tb.index_of(151)] and cr.ignore_move[tb.index_of(180)]
    assert not cr.ignore_move[tb.index_of(140)]
    assert not Crowd(sample, 1, flags=None).ignore_move.any()


def test_crossfade_from_flagged_pose_takes_only_the_new_poses_motion(sample) -> None:
    # walk (flagged) crossfading into run (not flagged): only run's share moves the character
    def run(flags):
        pl = ActionPlayer(sample, flags=flags, mode="crossfade")
        pl.play(140, blend=0)
        for _ in range(5):
            pl.update(DT)
        start = pl.position
        pl.play(144, blend=0.3)
        pl.update(DT)                # a new pose's first shown tick moves nothing (P 1072)
        pl.update(DT)
        return pl.position - start
    d_all, d_run = run(None), run(ActionFlags(ignore_move={140}))
    assert 0.0 < np.linalg.norm(d_run) < np.linalg.norm(d_all)
