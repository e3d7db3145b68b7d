"""Scene objects as worlds (issue 23): `simulate --world BBox01.gmb` (and .gmc) collides with
the object's meshes, in native space."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import meteor_anim
from meteor_anim.cli.main import main
from meteor_anim.errors import FormatError
from meteor_anim.formats import gmc
from meteor_anim.motion.world import World
from tests.conftest import _need


@pytest.fixture(scope="module")
def bbox(data_dir: Path) -> Path:
    return _need(data_dir / "objects" / "BBox01.gmb")


def test_gmb_and_gmc_worlds_hold_the_objects_triangles(bbox: Path, tmp_path: Path):
    w = World.load(bbox)
    g = meteor_anim.read(bbox)
    assert w.triangle_count == g.num_faces == 28
    assert np.allclose(w.hi, [13.2722, 13.2722, 26.4368], atol=1e-3)
    c = gmc.GmcFile(g.textures, g.shaders, g.objects, {"dummies": 0})
    meteor_anim.write(c, tmp_path / "BBox01.gmc")
    shutil.copy(bbox.with_suffix(".des"), tmp_path / "BBox01.des")
    w2 = World.load(tmp_path / "BBox01.gmc")
    assert w2.triangle_count == 28 and np.allclose(w2.lo, w.lo) and np.allclose(w2.hi, w.hi)


def test_simulate_lands_on_the_object(bbox: Path, sample_folder: Path, tmp_path: Path, capsys):
    script = tmp_path / "drop.json"
    script.write_text(json.dumps({"dt": 1 / 30, "duration": 1.5, "start": {"position": [0, 0, 40]},
                                  "commands": [{"t": 0, "play": 0}]}))
    assert main(["simulate", str(sample_folder), "-c", "0", "--script", str(script), "--world", str(bbox),
                 "--json"]) == 0
    ticks = json.loads(capsys.readouterr()[0])["ticks"]
    assert ticks[-1]["on_ground"] and ticks[-1]["position"][2] == pytest.approx(26.4368, abs=0.02)


def test_a_model_without_its_des_is_a_format_error(bbox: Path, tmp_path: Path):
    shutil.copy(bbox, tmp_path / "lonely.gmb")
    with pytest.raises(Exception, match="no .des"):
        World.load(tmp_path / "lonely.gmb")
    with pytest.raises(FormatError, match="own space"):
        World.load(bbox, up="y")
