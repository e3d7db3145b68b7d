"""GameFolder: recursive, case-insensitive indexing and what-is-missing reports."""
from __future__ import annotations

from pathlib import Path

import pytest

from meteor_anim.errors import MeteorError
from meteor_anim.model.folder import GameFolder


def test_real_folder_is_indexed(data_dir: Path):
    gf = GameFolder(data_dir)
    assert sorted(gf.characters) == [0, 1]
    c0 = gf.character(0)
    assert c0.bnc.name == "P0.bnc" and c0.pos.name == "P0.pos" and c0.amb.name == "p0.amb"
    assert set(c0.skc) == {"full", "800", "300"}
    assert c0.skc_for(None).name == "p0.skc" and c0.skc_for("300").name == "p0_300.skc"
    assert gf.shared_amb is None
    assert "character.amb (shared frames, source 0)" in gf.missing(0)


def test_textures_match_any_case(data_dir: Path):
    gf = GameFolder(data_dir)
    assert gf.texture("nm001f01.jpg").name == "nm001f01.JPG"
    assert gf.texture("NM001B01.TGA").name == "nm001b01.tga"
    assert gf.texture("NULL") is None
    assert gf.texture("nm001f01.bmp").name == "nm001f01.JPG"  # same base name, other extension


def test_odd_game_layout(tmp_path: Path):
    (tmp_path / "Data" / "Model").mkdir(parents=True)
    for name in ["P3.BNC", "p3.Skc", "P3_800.SKC", "p3.POS", "p9.amb", "p11.bnc", "p11.pos", "CHARACTER.AMB"]:
        (tmp_path / "Data" / "Model" / name).write_bytes(b"")
    gf = GameFolder(tmp_path)
    assert sorted(gf.characters) == [3, 9, 11]
    assert gf.character(3).skc_for("800").name == "P3_800.SKC"
    assert gf.shared_amb.name == "CHARACTER.AMB"
    c11 = gf.character(11)
    assert c11.amb.name == "p9.amb" and c11.amb_from == 9  # the remake's alias
    assert any("p3.amb" in m for m in gf.missing(3))


def test_unknown_character_and_not_a_folder(tmp_path: Path):
    gf = GameFolder(tmp_path)
    with pytest.raises(MeteorError, match="no files for character 5"):
        gf.character(5)
    with pytest.raises(MeteorError, match="nope: no such file or folder"):
        GameFolder(tmp_path / "nope")
    (tmp_path / "file").write_text("x")
    with pytest.raises(MeteorError, match="file: is a file, not a folder"):
        GameFolder(tmp_path / "file")
