"""Files people edit (``--format gltf --separate``, ``--format bvh --split``) and the
completeness check behind ``export --skip-existing`` (issue 26)."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from meteor_anim.cli.main import main
from meteor_anim.outputs import ExportOptions
from meteor_anim.outputs.batch import export_character, export_folder
from meteor_anim.outputs.files import incomplete

from .helpers import Bvh, GltfFile, read_glb, validate

ROOT = Path(__file__).resolve().parents[2]


# ---------------------------------------------------------------------------------------
# --separate
# ---------------------------------------------------------------------------------------
def test_separate_gltf_is_valid_and_holds_what_the_glb_holds(data_dir: Path, tmp_path: Path):
    ids = [0, 1, 20]
    glb = Path(export_character(data_dir, 0, tmp_path / "glb", ExportOptions(poses=ids)).paths[0])
    r = export_character(data_dir, 0, tmp_path / "sep", ExportOptions(format="gltf", separate=True, poses=ids))
    names = [Path(p).name for p in r.paths]
    assert names[:2] == ["p0.gltf", "p0.bin"] and len(names) > 2       # + one file per texture
    doc = json.loads((tmp_path / "sep" / "p0.gltf").read_text(encoding="utf-8"))
    assert "data:" not in json.dumps(doc)                               # nothing base64 inside
    assert doc["buffers"][0]["uri"] == "p0.bin"
    assert (tmp_path / "sep" / "p0.bin").stat().st_size == doc["buffers"][0]["byteLength"]
    rep = validate([tmp_path / "sep" / "p0.gltf"], external=True)[0]
    assert rep["issues"]["numErrors"] == 0 and rep["issues"]["numWarnings"] == 0, rep["issues"]["messages"][:5]
    assert {x["uri"] for x in rep["info"]["resources"]} == set(names[1:])   # the validator read every file
    # every accessor and every image has the GLB's bytes; the .bin holds no texture bytes
    a, b = GltfFile(glb, loader="json"), GltfFile(tmp_path / "sep" / "p0.gltf", loader="json")
    assert len(a.gltf.accessors) == len(b.gltf.accessors)
    for i in range(len(a.gltf.accessors)):
        assert np.array_equal(a.accessor(i), b.accessor(i)), i
    gdoc, blob = read_glb(glb.read_bytes())
    for im, name in zip(gdoc["images"], names[2:]):
        v = gdoc["bufferViews"][im["bufferView"]]
        assert (tmp_path / "sep" / name).read_bytes() == blob[v.get("byteOffset", 0):v.get("byteOffset", 0) + v["byteLength"]]
    assert len(b.blob) == len(blob) - sum(gdoc["bufferViews"][im["bufferView"]]["byteLength"] for im in gdoc["images"]) \
        - _padding_of_images(gdoc)


def _padding_of_images(doc: dict) -> int:
    """The alignment bytes that followed each image's view in the GLB's BIN chunk."""
    views = doc["bufferViews"]
    total = 0
    for im in doc["images"]:
        v = im["bufferView"]
        end = views[v].get("byteOffset", 0) + views[v]["byteLength"]
        total += -end % 4
    return total


def test_separate_and_split_need_their_format(sample_folder: Path, tmp_path: Path, capsys):
    assert main(["export", str(sample_folder), "-c", "0", "-o", str(tmp_path), "--separate"]) == 2
    assert "--separate needs --format=gltf" in capsys.readouterr().err
    assert main(["export", str(sample_folder), "-c", "0", "-o", str(tmp_path), "--split", "--format", "glb"]) == 2
    assert "--split needs --format=bvh" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------
# --split
# ---------------------------------------------------------------------------------------
def test_split_bvh_is_the_one_file_cut_per_pose(sample_folder: Path, tmp_path: Path):
    one = export_character(sample_folder, 0, tmp_path / "one", ExportOptions(format="bvh"))
    whole = Bvh(Path(one.paths[0]).read_text())
    side = json.loads(Path(one.paths[1]).read_text(encoding="utf-8"))
    r = export_character(sample_folder, 0, tmp_path / "split", ExportOptions(format="bvh", split=True))
    assert r.animations == len(side["clips"]) and len(r.paths) == 2 * len(side["clips"])
    for clip in side["clips"]:
        path = tmp_path / "split" / f"p0-pose{clip['id']}.bvh"
        part = Bvh(path.read_text())
        own = json.loads(Path(str(path) + ".json").read_text(encoding="utf-8"))
        assert own["bvh"] == path.name and [c["id"] for c in own["clips"]] == [clip["id"]]
        assert part.frames == clip["frames"] and part.names == whole.names
        for k in (0, part.frames // 2, part.frames - 1):
            assert np.allclose(part.world_positions(k), whole.world_positions(clip["first_frame"] + k), atol=1e-5)


# ---------------------------------------------------------------------------------------
# complete or not
# ---------------------------------------------------------------------------------------
def test_incomplete_names_what_is_wrong(sample_folder: Path, tmp_path: Path):
    glb = Path(export_character(sample_folder, 0, tmp_path / "a", ExportOptions(poses=[0])).paths[0])
    bvh, side = map(Path, export_character(sample_folder, 0, tmp_path / "b", ExportOptions(format="bvh", poses=[0])).paths)
    sep = export_character(sample_folder, 0, tmp_path / "c", ExportOptions(format="gltf", separate=True, poses=[0]))
    for p in (glb, bvh, side, Path(sep.paths[0])):
        assert incomplete(p) is None, p
    cut = tmp_path / "cut.glb"
    cut.write_bytes(glb.read_bytes()[:-100])
    assert "header says" in (incomplete(cut) or "")
    lines = bvh.read_text().splitlines(keepends=True)
    (tmp_path / "cut.bvh").write_text("".join(lines[:-3]))
    assert "motion lines" in (incomplete(tmp_path / "cut.bvh") or "")
    (tmp_path / "cut.bvh.json").write_text(side.read_text()[:-5])
    assert "unreadable" in (incomplete(tmp_path / "cut.bvh.json") or "")
    Path(sep.paths[1]).unlink()
    assert "p0.bin is missing" == incomplete(sep.paths[0])
    assert incomplete(tmp_path / "nothing.glb") == "missing"


# ---------------------------------------------------------------------------------------
# --skip-existing
# ---------------------------------------------------------------------------------------
def _folder_of(sample_folder: Path, dst: Path, count: int) -> Path:
    shutil.copytree(sample_folder, dst)
    for n in range(1, count):
        for src in ("P0.bnc", "p0.skc", "p0.amb", "P0.pos"):
            shutil.copy(dst / src, dst / src.replace("0", str(n)))
    return dst


def test_skip_existing_keeps_complete_files_and_redoes_the_rest(sample_folder: Path, tmp_path: Path, capsys):
    game = _folder_of(sample_folder, tmp_path / "g", 4)
    out = tmp_path / "out"
    assert main(["export", str(game), "-c", "0", "-o", str(out), "-q"]) == 0
    # the Quick start's order: the second command refuses without the option ...
    assert main(["export", str(game), "--all", "-o", str(out), "--jobs", "2", "-q"]) == 2
    assert "--skip-existing" in capsys.readouterr().err
    # ... a file cut short (from elsewhere) and a complete one
    assert main(["export", str(game), "-c", "1", "-o", str(out), "-q"]) == 0
    data = (out / "p1.glb").read_bytes()
    (out / "p1.glb").write_bytes(data[:len(data) // 2])
    before = (out / "p0.glb").stat().st_mtime_ns
    capsys.readouterr()
    assert main(["export", str(game), "--all", "-o", str(out), "--jobs", "2", "--skip-existing", "--json"]) == 0
    cap = capsys.readouterr()
    summary = json.loads(cap.out)
    assert summary["skipped"] == [0] and summary["exported"] == [1, 2, 3]
    warned = [w for r in summary["results"] for w in r["warnings"] if "written again" in w]
    assert len(warned) == 1 and "p1.glb: " in warned[0] and "header says" in warned[0]
    assert (out / "p0.glb").stat().st_mtime_ns == before
    assert all(incomplete(out / f"p{n}.glb") is None for n in range(4))
    assert main(["export", str(game), "--all", "-o", str(out), "--skip-existing"]) == 0
    text = capsys.readouterr().out
    assert "0 exported, 4 skipped (p0, p1, p2, p3), 0 failed" in text and "p2: skipped: p2.glb exists" in text
    assert main(["export", str(game), "-c", "0", "-o", str(out), "--skip-existing", "--force"]) == 2
    assert "--skip-existing cannot be used with --force" in capsys.readouterr().err


def test_skip_existing_with_split_keeps_complete_pairs(sample_folder: Path, tmp_path: Path):
    opts = ExportOptions(format="bvh", split=True, poses=[0, 1, 140])
    first = export_character(sample_folder, 0, tmp_path, opts)
    (tmp_path / "p0-pose1.bvh.json").unlink()
    with pytest.raises(Exception, match="--skip-existing"):
        export_character(sample_folder, 0, tmp_path, opts)
    again = export_character(sample_folder, 0, tmp_path, ExportOptions(format="bvh", split=True, poses=[0, 1, 140],
                                                                      skip_existing=True))
    assert not again.skipped and [Path(p).name for p in again.paths] == ["p0-pose1.bvh", "p0-pose1.bvh.json"]
    assert sorted(Path(p).name for p in again.kept) == sorted(Path(p).name for p in first.paths
                                                              if "pose1." not in p)
    last = export_character(sample_folder, 0, tmp_path, ExportOptions(format="bvh", split=True, poses=[0, 1, 140],
                                                                     skip_existing=True))
    assert last.skipped and len(last.kept) == 6


_EXPORT = [sys.executable, "-m", "meteor_anim", "export"]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="process groups and SIGINT as a terminal sends it")
def test_an_interrupted_all_resumes_with_skip_existing(sample_folder: Path, tmp_path: Path):
    """Ctrl-C (SIGINT to the whole process group, as a terminal sends it) in the middle of
    ``--all``: the finished characters' files are complete, no temporary file is left, and
    ``--skip-existing`` exports only the others."""
    game = _folder_of(sample_folder, tmp_path / "g", 12)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(_EXPORT + [str(game), "--all", "-o", str(out), "--jobs", "2", "-q"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and len(list(out.glob("p*.glb"))) < 2:
        time.sleep(0.02)
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    done = sorted(int(p.stem[1:]) for p in out.glob("p*.glb"))
    assert all(incomplete(out / f"p{n}.glb") is None for n in done)
    assert not list(out.glob(".*.tmp"))
    if proc.returncode == 130:
        assert b"interrupted" in err and len(done) < 12
    r = subprocess.run(_EXPORT + [str(game), "--all", "-o", str(out), "--jobs", "2", "-q", "--skip-existing", "--json"],
                       env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    summary = json.loads(r.stdout)
    assert summary["skipped"] == done and sorted(summary["exported"] + done) == list(range(12))
    assert all(incomplete(out / f"p{n}.glb") is None for n in range(12))
