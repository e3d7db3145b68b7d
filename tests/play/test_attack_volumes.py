"""simulate --json: the attack volumes live in each tick (issue 23)."""
from __future__ import annotations

import json

import numpy as np

from meteor_anim.model import load_character
from meteor_anim.model.weapon import load_weapon
from meteor_anim.motion.simulate import simulate
from meteor_anim.play.script import parse_script


def _script(**extra) -> object:
    return parse_script(json.dumps({"dt": 1 / 30, "duration": 1.2, "commands": [{"t": 0, "play": 295}],
                                    **extra}))


def test_volumes_are_live_exactly_in_the_attack_window(sample_folder):
    ch = load_character(sample_folder, 0)
    out = simulate(ch, _script(), weapon=load_weapon(sample_folder, "w0_90"))
    t0, t1 = ch.timing(ch.pose(295)).attacks[0].t0, ch.timing(ch.pose(295)).attacks[0].t1
    live = [t for t in out["ticks"] if t["attack_volumes"]]
    assert live and all(t0 - 1 / 30 - 1e-6 <= t["t"] <= t1 + 1 / 30 + 1e-6 for t in live)
    names = {v["name"] for t in live for v in t["attack_volumes"]}
    assert names == {"bau_R_Hand", "bau_R_Forearm"}            # the sample's Attack names no "weapon"
    for v in live[0]["attack_volumes"]:
        assert all(a < b for a, b in zip(v["min"], v["max"]))   # boxes from the mesh, not points


def test_an_attack_naming_weapon_strikes_with_the_weapons_hit_box(sample_folder):
    from meteor_anim.play import Crowd
    from meteor_anim.play.attack_volumes import AttackVolumes
    ch = load_character(sample_folder, 0)
    ch.pose(295).attacks[0].bones.append("weapon")             # as the game's weapon attacks do
    w = load_weapon(sample_folder, "w0_90")
    out = simulate(ch, _script(start={"position": [10, 20, 0], "facing_deg": 90}), weapon=w)
    tick = next(t for t in out["ticks"] if t["attack_volumes"])
    assert [v["name"] for v in tick["attack_volumes"] if v["kind"] == "weapon"] == ["w0_90/atBox"]
    # the box holds the blade: the trail start (inside atBox) placed in the world the same way
    crowd = Crowd(ch, 1)
    crowd.set_weapon(w)
    crowd.play(295)
    while crowd.attack[0] < 0:
        crowd.update(1 / 30)
    vol = AttackVolumes(ch, crowd.weapon.held)
    pos, face = np.array([10.0, 20.0, 0.0]), 90.0
    box = next(v for v in vol.live(ch.pose(295).attacks[0].bones, crowd.world_mat[0], crowd.weapon_mat[0],
                                   pos, face) if v["kind"] == "weapon")
    seg = crowd.weapon_trail[0, 0, 0].astype(np.float64)
    a = np.radians(face)
    world = np.array([np.cos(a) * seg[0] - np.sin(a) * seg[1], np.sin(a) * seg[0] + np.cos(a) * seg[1], seg[2]]) + pos
    assert np.all(np.asarray(box["min"]) - 1e-3 <= world) and np.all(world <= np.asarray(box["max"]) + 1e-3)


def test_no_weapon_no_weapon_boxes(sample_folder):
    ch = load_character(sample_folder, 0)
    ch.pose(295).attacks[0].bones.append("weapon")
    out = simulate(ch, _script())
    kinds = {v["kind"] for t in out["ticks"] for v in t["attack_volumes"]}
    assert kinds == {"bone"}
