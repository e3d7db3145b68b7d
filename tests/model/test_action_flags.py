"""The action-flag table records the remake's Action.json (commit fd705f38) faithfully."""
from __future__ import annotations

import pytest

from meteor_anim.errors import MeteorError
from meteor_anim.model.action_flags import (GAME_FLAGS, IGNORE_GRAVITY, IGNORE_MOVE, IGNORE_XZ_VELOCITY, NO_FLAGS,
                                            ActionFlags, resolve_flags)


def test_table_has_the_remakes_ids() -> None:
    # counts and spot ids read from Assets/Resources/Action.json of the remake
    assert (len(IGNORE_MOVE), len(IGNORE_GRAVITY), len(IGNORE_XZ_VELOCITY)) == (72, 39, 18)
    assert set(range(151, 164)) | {118, 180, 200, 557} <= IGNORE_MOVE
    assert not {100, 203, 213, 219, 330, 140, 144, 0} & IGNORE_MOVE
    assert {100, 202, 203, 204, 298, 563} <= IGNORE_GRAVITY and 151 not in IGNORE_GRAVITY
    assert set(range(526, 534)) | {227, 229, 465, 478} <= IGNORE_XZ_VELOCITY
    assert IGNORE_MOVE & IGNORE_GRAVITY & IGNORE_XZ_VELOCITY == {227, 478}
    assert GAME_FLAGS.xz_velocity_scale == 0.3


def test_resolve_and_validation() -> None:
    assert resolve_flags(None) is NO_FLAGS
    assert resolve_flags(GAME_FLAGS) is GAME_FLAGS
    assert ActionFlags(ignore_move=[5, 6]).ignore_move == frozenset({5, 6})
    with pytest.raises(MeteorError, match="xz_velocity_scale must be in"):
        ActionFlags(xz_velocity_scale=1.5)
    with pytest.raises(MeteorError, match="flags must be an ActionFlags"):
        resolve_flags({151})
