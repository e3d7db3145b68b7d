"""`meteor-anim info` on the weapon/object files: the JSON keys issue 23 spells out."""
from __future__ import annotations

import json
from pathlib import Path

from meteor_anim.cli.main import main
from tests.conftest import _need


def _info(capsys, path: Path) -> dict:
    assert main(["info", str(path), "--json"]) == 0
    return json.loads(capsys.readouterr()[0])


def test_info_gmc_json(capsys, data_dir: Path):
    d = _info(capsys, _need(data_dir / "weapons" / "w7_15.GMC"))
    assert d["format"] == "gmc" and d["textures"] == ["W7_15_18.bmp"]
    assert d["objects"] == ["Line02", "hgat"] and d["dummies"] == ["d_wpnRS", "d_wpnRE"]
    assert (d["vertices"], d["faces"]) == (87, 136) and d["hidden"] == ["hgat"]
    assert d["shaders"][0]["mode"] == "NORMAL"


def test_info_gmb_and_des_json(capsys, data_dir: Path):
    d = _info(capsys, _need(data_dir / "objects" / "BBox01.gmb"))
    assert d["format"] == "gmb" and len(d["objects"]) == 14 and d["dummies"] == []
    assert (d["vertices"], d["faces"]) == (56, 28)
    e = _info(capsys, data_dir / "weapons" / "W10_0l.des")
    assert e["objects"] == ["W10_0l", "LatBox"] and e["dummies"] == ["d_wpnLE", "d_wpnLS"]
    assert e["vertices"] is None and e["hidden"] == ["LatBox"]


def test_info_bad_gmb_is_one_line_exit_2(capsys, tmp_path: Path):
    p = tmp_path / "bad.gmb"
    p.write_bytes(b"GMDL V1.00\xff\xff\xff\x7f")
    assert main(["info", str(p)]) == 2
    err = capsys.readouterr()[1].strip()
    assert "bad.gmb @ byte 10" in err and "\n" not in err


def test_info_folder_lists_weapons_and_objects(capsys, data_dir: Path):
    _need(data_dir / "weapons")
    d = _info(capsys, data_dir)
    assert len(d["weapons"]) == 23 and "w7_15" in d["weapons"]
    assert d["objects"] == ["BBox01", "bridge01", "Chair01", "Desk02"]


def test_info_counts_dummies_by_the_declared_objects(capsys, data_dir: Path):
    """w10_4l.GMC declares 2 objects and holds 1: the .des's second item is still a mesh slot."""
    d = _info(capsys, _need(data_dir / "weapons" / "w10_4l.GMC"))
    assert d["objects"] == ["wpnHB01"] and d["dummies"] == ["d_wpnLE", "d_wpnLS"]
    assert d["declared"]["objects"] == 2 and d["hidden"] == ["LatBox"]
