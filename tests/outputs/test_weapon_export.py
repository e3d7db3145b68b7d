"""`export --weapon`: the weapon's meshes as rigid nodes under the hand nodes, placed
where the runtime places them, valid in the Khronos validator; the BVH sidecar names it."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from meteor_anim.cli.main import main
from meteor_anim.model import load_character
from meteor_anim.model.weapon import load_weapon
from meteor_anim.play.character import sample_world
from meteor_anim.play.weapons import hold
from meteor_anim.spaces import DEFAULT_GLTF_SCALE
from tests.outputs.helpers import GltfFile, animation_world, validate


def _export(tmp: Path, folder: Path, *extra) -> Path:
    assert main(["export", str(folder), "-c", "0", "-o", str(tmp), "-q", *map(str, extra)]) == 0
    return tmp


def test_sample_weapon_is_in_the_hand_in_every_animation(sample_folder: Path, tmp_path: Path):
    out = _export(tmp_path, sample_folder, "--weapon", "w0_90")
    f = GltfFile(out / "p0.glb")
    names = [n.name for n in f.gltf.nodes]
    hand = names.index("d_wpnR")
    holder = names.index("weapon_R")
    assert holder in f.gltf.nodes[hand].children
    kids = [names[c] for c in f.gltf.nodes[holder].children]
    assert kids == ["w0_90/wpnSample", "w0_90/atBox", "w0_90/d_wpnRS", "w0_90/d_wpnRE"]
    blade, box = (f.gltf.nodes[names.index(k)] for k in kids[:2])
    assert blade.mesh is not None and box.mesh is None and box.extras["hit_box"] and not box.extras["visible"]
    assert f.gltf.extras["meteor_anim"]["weapon"]["models"] == ["w0_90"]
    ch = load_character(sample_folder, 0)
    held = hold(ch.skeleton, load_weapon(sample_folder, "w0_90"))
    n = ch.skeleton.num_nodes
    anims = [a.name for a in f.gltf.animations]
    a = anims.index(next(x for x in anims if x.startswith("295 ")))
    for t in (0.0, 0.3, 0.6):
        world = animation_world(f, a, t)
        _, pos = sample_world(ch, pose=295, time=t, space="gltf", weapon=held)
        for k, name in enumerate(held.names):
            node = names.index(name.replace("weapon_R/", "w0_90/")) if "/" in name else holder
            assert np.allclose(world[node][:3, 3], pos[n + k], atol=2e-4), (name, t)


def test_validator_accepts_weapon_exports(sample_folder: Path, data_dir: Path, tmp_path: Path):
    paths = [_export(tmp_path / "s", sample_folder, "--weapon", "w0_90") / "p0.glb"]
    if (data_dir / "weapons").is_dir():
        paths.append(_export(tmp_path / "r", data_dir, "--weapon", "w8_0") / "p0.glb")
        assert main(["export", str(data_dir), "-c", "1", "-o", str(tmp_path / "d"), "-q"]) == 0   # own: W1_5
        paths.append(tmp_path / "d" / "p1.glb")
    for r in validate(paths):
        issues = r.get("issues", r)
        assert issues["numErrors"] == 0, issues.get("messages")
    p1 = GltfFile(paths[-1], loader="json")
    assert p1.gltf.extras["meteor_anim"]["weapon"]["models"] == ["w1_5"] if len(paths) == 3 else True


def test_bvh_sidecar_names_the_weapon_and_none_means_none(sample_folder: Path, tmp_path: Path):
    out = _export(tmp_path / "b", sample_folder, "--weapon", "w0_90", "--format", "bvh", "--poses", "0")
    side = json.loads((out / "p0.bvh.json").read_text("utf-8"))
    assert side["weapon"]["models"] == ["w0_90"] and side["weapon"]["hands"] == {"R": "w0_90"}
    out = _export(tmp_path / "n", sample_folder, "--weapon", "none", "--poses", "0")
    f = GltfFile(out / "p0.glb", loader="json")
    assert "weapon_R" not in [n.name for n in f.gltf.nodes] and f.gltf.extras["meteor_anim"]["weapon"] is None


@pytest.mark.parametrize("bad,code", [("w9_999", 2), ("no such!", 2)])
def test_bad_weapon_is_one_line_exit_2(sample_folder: Path, tmp_path: Path, capsys, bad, code):
    try:
        rc = main(["export", str(sample_folder), "-c", "0", "-o", str(tmp_path), "--weapon", bad])
    except SystemExit as e:        # a malformed name stops at parse time
        rc = e.code
    assert rc == code
    err = capsys.readouterr()[1].strip()
    assert "\n" not in err and ("w9_999" in err or "--weapon" in err)
    assert not (tmp_path / "p0.glb").exists()


def test_all_exports_each_character_with_its_own_weapon(data_dir: Path, tmp_path: Path):
    if not (data_dir / "weapons").is_dir():
        pytest.skip("no weapons/ in the data folder")
    from meteor_anim.outputs import ExportOptions
    from meteor_anim.outputs.batch import export_folder
    batch = export_folder(data_dir, tmp_path, ExportOptions(poses=[0]), jobs=1)
    own = {r.number: r.stats.get("weapon") for r in batch.results}
    assert own[0] is None and own[1] == "匕-焰莲"           # P0 has none in the remake's tables; P1 W1_5
    f = GltfFile(tmp_path / "p1.glb", loader="json")
    assert f.gltf.extras["meteor_anim"]["weapon"]["models"] == ["w1_5"]


def test_separate_gltf_and_split_bvh_carry_the_weapon(sample_folder: Path, tmp_path: Path):
    out = _export(tmp_path / "g", sample_folder, "--weapon", "w0_90", "--format", "gltf", "--separate",
                  "--poses", "0")
    doc = json.loads((out / "p0.gltf").read_text("utf-8"))
    assert "weapon_R" in [n["name"] for n in doc["nodes"]] and doc["extras"]["meteor_anim"]["weapon"]["models"] == ["w0_90"]
    out = _export(tmp_path / "b", sample_folder, "--weapon", "w0_90", "--format", "bvh", "--split",
                  "--poses", "0,140")
    sides = sorted(out.glob("*.bvh.json"))
    assert len(sides) == 2 and all(json.loads(p.read_text("utf-8"))["weapon"]["models"] == ["w0_90"] for p in sides)
