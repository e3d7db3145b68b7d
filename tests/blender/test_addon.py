"""The add-on in Blender 4.2 run as a Python module (the ``bpy`` package, ``pip install
-e '.[blender]'``): the zip built by ``meteor-anim blender-addon`` installed the way a user
does (``extensions.package_install_files``), with numba and Pillow absent as in Blender's
Python, then P0 and P1 imported, moves and the mesh exported back (``_scenarios.py``, one
Blender process for all of it, ~5 s)."""
from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from meteor_anim.blender.build import build_addon

HERE = Path(__file__).resolve().parent


def _bpy_problem() -> str:
    """Why Blender's bpy module cannot run here ('' when it can): not installed, or its
    system libraries missing (it is imported in a child process, ~0.7 s)."""
    if importlib.util.find_spec("bpy") is None:
        return "bpy (Blender as a Python module) is not installed: pip install -e '.[blender]' (Python 3.11)"
    r = subprocess.run([sys.executable, "-c", "import bpy"], capture_output=True, text=True, timeout=120)
    return "" if r.returncode == 0 else f"bpy does not import: {(r.stderr.strip().splitlines() or ['?'])[-1]}"


BPY_PROBLEM = _bpy_problem()
pytestmark = pytest.mark.skipif(bool(BPY_PROBLEM), reason=BPY_PROBLEM or "bpy runs")


@pytest.fixture(scope="module")
def blender(data_dir: Path, tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("blender")
    zip_path = tmp / "meteor_blade.zip"
    build_addon(zip_path)
    work = tmp / "work"
    work.mkdir()
    from meteor_anim.cli.main import main
    assert main(["export", str(data_dir), "-c", "1", "--poses", "0", "-o", str(tmp / "glb"), "-q"]) == 0
    (tmp / "glb" / "p1.glb").rename(work / "p1_pose0.glb")
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp / "user"))
    r = subprocess.run([sys.executable, str(HERE / "_scenarios.py"), str(zip_path), str(data_dir), str(work)],
                       capture_output=True, text=True, timeout=600, env=env)
    line = next((ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")), None)
    assert line is not None, (r.returncode, r.stdout[-2000:], r.stderr[-2000:])
    out = json.loads(line[7:])
    assert "crash" not in out, out["crash"]
    out["work"] = str(work)
    out["log"] = r.stdout
    return out


def test_the_zip_installs_and_runs_without_numba_or_pillow(blender):
    assert blender["installed"] == ["FINISHED"]
    assert blender["library_from_zip"]           # the vendored copy, not this checkout
    assert blender["backend"] == "numpy"
    assert not blender["numba_imported"] and not blender["pil_imported"]


@pytest.mark.parametrize("n", [0, 1])
def test_import_matches_the_library_bone_for_bone(blender, n):
    r = blender[f"p{n}"]
    assert r["fps"] == 30 and r["bones"] == 36
    assert r["actions"] == r["nla_tracks"] >= 9
    assert r["checked"] >= 20
    assert r["worst_m"] < 1e-4, r["worst_m"]      # world positions against play.character.sample_world
    assert r["meshes"] == 1 and r["images"] == 2
    assert "20 異常狀態" in r["names"]                # <id> <name>, the Chinese name readable
    props = r["pose_props"]
    assert props["Start"] <= props["End"]


def test_import_marks_loops_and_cutouts(blender):
    marks = blender["p1"]["markers"]
    assert "loop start" in marks["140"] and "loop end" in marks["140"]
    assert blender["p0"]["cutout"]                 # p0's ALPHA materials: alpha > 0.5


def test_import_reports_unplayable_poses(blender):
    assert "poses are not playable" in blender["log"] and "need character.amb, not found" in blender["log"]


@pytest.mark.parametrize("pid", ["0", "140"])
def test_an_action_goes_back_as_the_same_frames(blender, pid):
    e = blender["export"][pid]
    assert e["frames"] == e["orig_frames"]
    assert e["rot"] < 1e-4 and e["root"] < 1e-4 and e["dummy"] < 1e-4
    assert e["segments"]
    assert e["loop"] == e["loop_shifted"]          # the table moved onto the new frame numbers


def test_a_24_fps_scene_is_resampled_with_a_warning(blender):
    r = blender["fps24"]
    assert "the scene is at 24 fps" in r["log"] and "resampled to 30 fps" in r["log"]
    assert r["frames"] == r["orig_frames"] == 91   # none dropped
    assert r["rot"] < 1e-4


def test_bad_input_is_one_line_and_writes_nothing(blender):
    bad = blender["bad"]
    assert "no characters found" in bad["no_characters"]
    assert "no p1.bnc skeleton" in bad["no_skeleton"]
    assert "another skeleton" in bad["other_skeleton"]
    assert "bones missing from the armature" in bad["bones_missing"]
    assert all("\n" not in v for k, v in bad.items() if isinstance(v, str))
    assert bad["unchanged"]


def test_the_mesh_goes_back_as_the_same_skc(blender):
    m = blender["mesh"]
    assert m["skins"] == [1, 1] and m["vertices"][0] == m["vertices"][1]
    assert m["pos"] <= 1e-5 and m["uv"] <= 1e-5
    assert m["triangles"] and m["tri_materials"] and m["bones"] and m["weights"] <= 1e-5 + 1e-12
    assert m["materials"] and m["header"] and m["name"]
    from meteor_anim.cli.main import main
    assert main(["info", str(Path(blender["work"]) / "p0_back.skc")]) == 0


def test_a_glb_through_blender_at_24_fps_keeps_every_frame(blender, chars_dir, tmp_path, capsys):
    """The issue's 90 -> 89: pose 0 of P1 (65 frames, 64/30 s) through Blender's glTF importer
    and exporter in a 24 fps scene ends at 51/24 s = 2.125 s, between two 30 fps frames; it
    came back as 64 frames in silence, now as 65 with a warning."""
    from meteor_anim.cli.main import main
    assert blender["gltf24_range"][1] == pytest.approx(64 / 30 * 24, abs=1e-3)
    glb = Path(blender["work"]) / "blender24.glb"
    assert main(["import-anim", str(chars_dir / "P1.bnc"), str(glb), "-o", str(tmp_path / "x.amb")]) == 0
    out, err = capsys.readouterr()
    assert "65 frames at 30 fps" in out
    assert "falls between two frames at 30 fps (its keys are 24 per second)" in err


def test_an_edited_mesh_keeps_the_games_influences(blender):
    m = blender["mesh_edited"]
    assert m["max_influences"] == 5 and abs(m["sum"] - 1) < 1e-9
    assert "more than 5 influences" in m["log"] and "renormalised" in m["log"]


def test_exporting_into_an_existing_amb_appends(blender):
    a = blender["append"]
    assert a["kept"] and a["frames"] == a["before"] + 91      # pose 140's 91 frames after the 66 there
    assert a["poses"] == [600, 601]                           # the table gains the pose (one past the highest)
