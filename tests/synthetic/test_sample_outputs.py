"""The sample character goes through every exporter cleanly (what the demo relies on)."""
from __future__ import annotations

from pathlib import Path

import pytest

from meteor_anim.outputs import ExportOptions
from meteor_anim.outputs.batch import export_character
from meteor_anim.synthetic import POSES, make_sample_folder

from ..outputs.helpers import validate


@pytest.fixture(scope="module")
def sample_dir(tmp_path_factory) -> Path:
    return make_sample_folder(tmp_path_factory.mktemp("sample"))


def test_sample_glb_passes_the_khronos_validator(sample_dir: Path, tmp_path: Path):
    r = export_character(sample_dir, 0, tmp_path, ExportOptions(format="glb", root_motion="keep"))
    assert r.animations == len(POSES) and not r.warnings
    rep = validate([Path(r.paths[0])])[0]
    assert rep["issues"]["numErrors"] == 0 and rep["issues"]["numWarnings"] == 0, rep["issues"]["messages"]
    assert rep["info"]["hasSkins"] and rep["info"]["hasTextures"] and rep["info"]["animationCount"] == len(POSES)


def test_sample_bvh_holds_every_pose(sample_dir: Path, tmp_path: Path):
    import json
    r = export_character(sample_dir, 0, tmp_path, ExportOptions(format="bvh"))
    side = json.loads(Path(r.paths[1]).read_text(encoding="utf-8"))
    assert sorted(c["id"] for c in side["clips"]) == sorted(p.id for p in POSES)
    assert side["fps"] == 30 and side["frames"] > len(POSES)
