"""Weapons and scene objects as models: found by name in any case, .gmc before .gmb,
pairs as one item, helpers kept but not drawn, dummies floored as the remake does; the
weapon table's facts hold together."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

import meteor_anim
from meteor_anim.errors import MeteorError
from meteor_anim.formats import gmb
from meteor_anim.model.folder import GameFolder
from meteor_anim.model.weapon import floor4, load_model, load_weapon
from meteor_anim.model import weapon_table as wt
from tests.conftest import _need


@pytest.fixture(scope="module")
def game(data_dir) -> GameFolder:
    _need(data_dir / "weapons")
    return GameFolder(data_dir)


def test_folder_finds_every_weapon_and_object(game):
    assert len(game.weapons()) == 23 and game.objects() == ["BBox01", "bridge01", "Chair01", "Desk02"]
    assert game.model("W7_15").gmc is not None and game.model("w7_15.gmb").des is not None


@pytest.mark.parametrize("spec", ["w7_15", "W7_15", "w7_15.gmc"])
def test_load_by_name_any_case(game, spec):
    w = load_weapon(game, spec)
    assert w.left is None and w.right is not None and w.right.name == "w7_15"
    m = w.right
    assert [p.name for p in m.parts] == ["Line02", "hgat"] and [p.visible for p in m.parts] == [True, False]
    assert [p.name for p in m.drawn] == ["Line02"] and m.parts[1].hit_box
    start, end = m.trail("R")
    assert start.name == "d_wpnRS" and np.allclose(end.position, [3.676, -31.95, 0.0], atol=1e-4)
    assert w.item is not None and w.item.id == 376 and w.item.type == 7   # Weapon.xlsx row 94


def test_pairs_are_one_weapon(game):
    for spec in ("w8_0", "W8_0l", "w8_0R", 181, "item:181"):
        w = load_weapon(game, spec)
        assert w.right.name.lower() == "w8_0r" and w.left.name.lower() == "w8_0l"
        assert w.left.trail("L") is not None and w.right.trail("R") is not None
    b = load_weapon(game, 541, pose=2)     # 乾坤A, weapon pose B: the l/r forms
    assert (b.left.name, b.right.name) == ("W9_0l", "W9_0r")
    assert load_weapon(game, 541).right.name == "W9_0b" and load_weapon(game, "W9_0a").right.name == "W9_0a"


def test_dummies_are_floored_to_4_decimals_in_float32():
    v = np.array([0.00015, -0.00015, 3.676, -31.95], np.float32)
    assert floor4(v).tolist() == pytest.approx([0.0001, -0.0002, 3.676, -31.95], abs=1e-6)


def test_unknown_weapon_names_close_ones(game):
    with pytest.raises(MeteorError, match=r"close: w7_15, w7_0"):
        load_weapon(game, "w7_1")


def test_gmc_is_preferred_and_des_is_needed(game, tmp_path: Path):
    src = game.model("w7_15")
    shutil.copy(src.gmc, tmp_path / "W7_15.GMC")
    shutil.copy(src.des, tmp_path / "w7_15.DES")
    g = meteor_anim.read(src.gmc)
    one = [g.objects[0]]
    meteor_anim.write(gmb.GmbFile.new(g.textures, g.shaders, one, 2), tmp_path / "w7_15.gmb")
    m = load_model(tmp_path, "W7_15")
    assert m.mesh_path.suffix == ".GMC" and m.parts[1].num_vertices == 8
    (tmp_path / "W7_15.GMC").unlink()
    m = load_model(tmp_path, "w7_15")
    # the .gmb declares 1 object: the .des's second item is then a dummy (matched by count)
    assert m.mesh_path.suffix == ".gmb" and len(m.parts) == 1 and m.dummies[0].name == "hgat"
    (tmp_path / "w7_15.DES").unlink()
    with pytest.raises(MeteorError, match="no .des"):
        load_model(tmp_path, "w7_15")


def test_missing_texture_is_a_note_not_an_error(game, tmp_path: Path):
    src = game.model("w0_0")
    for p in (src.gmb, src.des):
        shutil.copy(p, tmp_path / p.name)
    m = load_model(tmp_path, "w0_0")
    assert m.materials[0].texture_path is None and any("not found" in n for n in m.notes)


def test_scene_object_parts(game):
    m = load_model(game, "bbox01")
    assert len(m.parts) == 14 and not m.dummies and m.num_vertices == 56


def test_weapon_table_facts_hold_together():
    assert len(wt.WEAPONS) == 165
    for it in wt.WEAPONS.values():
        assert it.type in wt.WEAPON_TYPES and it.poses
        for name in it.all_models:   # the file prefix is the weapon type
            assert wt.model_type(name) == it.type, (it.id, name)
    assert set(wt.TYPE_POSES) == set(wt.WEAPON_TYPES)
    assert wt.own_weapon(0) is None and wt.own_weapon(1).right == "W1_5"
    assert all(i in wt.WEAPONS for i, _ in wt.CHARACTER_WEAPONS.values())
    assert wt.item_for_model("w9_0L") == (wt.WEAPONS[541], 2)
