"""The action table's IgnoreGravity and IgnoreXZVelocity flags through the WorldMover, on the
generated sample character (the crowd's ``flags`` choose the table)."""
from __future__ import annotations

import numpy as np
import pytest

from meteor_anim.model.action_flags import ActionFlags
from meteor_anim.motion.driver import WorldMover
from meteor_anim.play import Crowd

from .helpers import world

IDLE, WALK = 0, 140
DT = 1.0 / 30.0


def _in_air(ch, flags, pose: int, height: float = 150.0):
    m = WorldMover(world(), 1)
    cr = Crowd(ch, 1, mover=m, flags=flags)
    m.bind(cr)
    cr.place([0.0, 0.0, height])
    cr.update(DT)
    return cr, m


def test_ignore_gravity_holds_the_height_while_the_pose_plays(sample_character) -> None:
    flags = ActionFlags(ignore_gravity={WALK})
    heights, crowds = {}, {}
    for name, fl in (("flagged", flags), ("unflagged", None)):
        cr, m = _in_air(sample_character, fl, WALK)
        m.bodies[0].velocity[2] = -200.0              # falling when the pose starts
        cr.play(WALK, blend=0)
        z0 = cr.position[0, 2]
        for _ in range(10):
            cr.update(DT)
        heights[name] = z0 - cr.position[0, 2]
        crowds[name] = cr
        if name == "flagged":
            assert m.bodies[0].velocity[2] == 0.0
    assert heights["flagged"] == pytest.approx(0.0, abs=1e-9)
    assert heights["unflagged"] > 20.0
    # back in an unflagged pose, gravity pulls again
    cr = crowds["flagged"]
    cr.play(IDLE, blend=0)
    z1 = cr.position[0, 2]
    for _ in range(5):
        cr.update(DT)
    assert cr.position[0, 2] < z1


def test_ignore_xz_velocity_scales_horizontal_speed_once_at_start(sample_character) -> None:
    flags = ActionFlags(ignore_xz_velocity={WALK}, ignore_gravity={WALK})
    cr, m = _in_air(sample_character, flags, WALK)
    b = m.bodies[0]
    b.velocity[:] = [100.0, -50.0, 0.0]
    cr.play(WALK, blend=0)
    cr.update(DT)
    assert b.velocity[:2] == pytest.approx([30.0, -15.0])     # free air: no friction
    cr.update(DT)
    assert b.velocity[:2] == pytest.approx([30.0, -15.0])     # once, not every tick
    cr2, m2 = _in_air(sample_character, None, WALK)
    m2.bodies[0].velocity[:] = [100.0, -50.0, 0.0]
    cr2.play(WALK, blend=0)
    cr2.update(DT)
    assert m2.bodies[0].velocity[:2] == pytest.approx([100.0, -50.0])
    assert np.isfinite(cr.position).all()
