"""Issue 15, format level: FIFOs refused before they are opened, non-finite .amb values
named by record and field, .skc reader and writer agreeing on blanks, .skc peak memory."""
from __future__ import annotations

import dataclasses
import os
import re
import threading
import time
import tracemalloc
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, List

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meteor_anim import formats
from meteor_anim.errors import FormatError
from meteor_anim.formats import amb, skc
from meteor_anim.synthetic import build_sample


@contextmanager
def fifo_never_opened(path: Path) -> Iterator[List[bool]]:
    """Make ``path`` a FIFO and watch it: a reader that opens it (and would block) is
    released by a writer opening its end, and recorded.  Yields the record."""
    os.mkfifo(path)
    opened: List[bool] = []
    stop = threading.Event()

    def watch() -> None:
        while not stop.is_set():
            try:
                fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)   # ENXIO while nobody reads
            except OSError:
                time.sleep(0.01)
                continue
            opened.append(True)
            os.close(fd)     # the reader sees end of file and carries on
    t = threading.Thread(target=watch, daemon=True)
    t.start()
    try:
        yield opened
    finally:
        stop.set()
        t.join(5)


@pytest.mark.parametrize("name", ["x.bnc", "x.skc", "x.amb", "x.pos"])
def test_fifo_is_refused_before_open(tmp_path: Path, name: str) -> None:
    p = tmp_path / name
    with fifo_never_opened(p) as opened:
        with pytest.raises(FormatError, match="FIFO") as ei:
            formats.read(p)
        assert ei.value.path == str(p)
        with pytest.raises(FormatError, match="FIFO"):
            formats.read_bytes(p, 1 << 20)
        if name.endswith(".amb"):
            with pytest.raises(FormatError, match="FIFO"):
                amb.open_mmap(p)
    assert not opened, "a FIFO was opened (the open would block without a writer)"


def test_fifo_in_a_folder_is_reported_not_waited_for(tmp_path: Path, sample_folder: Path, capsys) -> None:
    """`info FOLDER` and `export` with a p0.amb FIFO: a one-line error naming it, no hang."""
    import shutil
    from meteor_anim.cli.main import main
    folder = tmp_path / "game"
    shutil.copytree(sample_folder, folder)
    (folder / "p0.amb").unlink()
    with fifo_never_opened(folder / "p0.amb") as opened:
        assert main(["info", str(folder), "--json"]) in (0, 1, 2)
        out = capsys.readouterr().out
        assert "p0.amb: is a FIFO" in out
        assert main(["export", str(folder), "-c", "0", "-o", str(tmp_path / "out"), "-q"]) != 0
        err = capsys.readouterr().err
        assert "p0.amb: is a FIFO" in err
    assert not opened


def test_open_regular_names_devices(tmp_path: Path) -> None:
    link = tmp_path / "zero.pos"
    link.symlink_to("/dev/zero")
    with pytest.raises(FormatError, match="character device"):
        formats.read(link)
    with pytest.raises(FormatError, match="folder"):
        formats.open_regular(tmp_path)
    with pytest.raises(FormatError, match="not found"):
        formats.open_regular(tmp_path / "absent.bnc")


# ------------------------------------------------------------------------- .amb values

def _sample_amb() -> amb.AmbFile:
    return build_sample().amb


@pytest.mark.parametrize("field,where,label", [
    ("root_position", (3, 0), "root_position.x"),
    ("rotations", (5, 7, 0), "rotations[bone 7].w"),
    ("dummies.position", (4, 2, 1), "dummies[2].position.y"),
    ("dummies.rotation", (6, 5, 3), "dummies[5].rotation.z"),
])
@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), 3e38])
def test_check_values_names_record_and_field(tmp_path: Path, field: str, where: tuple, label: str,
                                             value: float) -> None:
    a = _sample_amb()
    rec = a.records.copy()
    if field.startswith("dummies."):
        rec["dummies"][field.split(".")[1]][where] = value
    else:
        rec[field][where] = value
    p = tmp_path / "p0.amb"
    formats.write(amb.AmbFile(a.num_bones, a.num_dummies, a.fps, rec), p)
    back = formats.read(p)
    assert back.path == str(p)
    with pytest.raises(FormatError) as ei:
        amb.check_values(back)
    msg = str(ei.value)
    assert msg.startswith(f"{p} @ byte {ei.value.offset}: record {where[0]} (frame ") and label in msg, msg
    # the offset is the float's own bytes in the file
    raw = p.read_bytes()[ei.value.offset:ei.value.offset + 4]
    got = np.frombuffer(raw, "<f4")[0]
    assert (np.isnan(got) and np.isnan(value)) or got == np.float32(value)
    # limited to other records: clean
    others = np.setdiff1d(np.arange(back.num_frames), [where[0]])
    amb.check_values(back, indices=others)
    with pytest.raises(FormatError):
        amb.check_values(back, indices=np.array([where[0]]))


# ------------------------------------------------------------------------- .skc blanks

_SKC = skc.serialize(build_sample().skc)


@settings(max_examples=60, deadline=None)
@given(where=st.sampled_from([b"Option", b"Texture", b"Skin"]),
       before=st.booleans(),
       junk=st.binary(min_size=1, max_size=3).filter(lambda b: not set(b) & set(b"\n\r#{}")))
def test_skc_value_the_reader_accepts_is_written_back(where: bytes, before: bool, junk: bytes) -> None:
    """Whatever blank-ish bytes surround a name or value, if the reader accepts the file
    the writer writes it and the writer's bytes read back to the same value."""
    m = re.search(re.escape(where) + rb"[ \t]+(\S+)", _SKC)
    assert m is not None
    i = m.start(1) if before else m.end(1)
    data = _SKC[:i] + junk + _SKC[i:]
    try:
        f = skc.parse(data)
    except FormatError:
        return
    out = skc.serialize(f)        # a ValueError here is the bug of issue 15, item 6
    g = skc.parse(out)
    assert [(m.texture, m.option) for s in g.skins for m in s.materials] == \
        [(m.texture, m.option) for s in f.skins for m in s.materials]
    assert [s.name for s in g.skins] == [s.name for s in f.skins]


@pytest.mark.parametrize("junk", [b"\x1e", b"\x1c", b"\x85", b"\xa0", b"\x1e\x1f"])
def test_skc_separator_after_option_round_trips(junk: bytes) -> None:
    data = _SKC.replace(b"Option    NONE", b"Option    NONE" + junk, 1)
    assert data != _SKC
    f = skc.parse(data)
    assert f.skins[0].materials[0].option == "NONE" + junk.decode("latin-1")
    assert skc.parse(skc.serialize(f)) == f


def _big_skc(repeat: int) -> bytes:
    f = build_sample().skc
    s = f.skins[0]
    n = len(s.vertices)

    def tile(x: np.ndarray) -> np.ndarray:
        return np.concatenate([x] * repeat)
    s2 = dataclasses.replace(
        s, vertices=tile(s.vertices), uvs=tile(s.uvs), influence_counts=tile(s.influence_counts),
        influence_bones=tile(s.influence_bones), influence_weights=tile(s.influence_weights),
        triangles=np.concatenate([s.triangles + i * n for i in range(repeat)]),
        triangle_materials=tile(s.triangle_materials), vertex_lines=None)
    return skc.serialize(dataclasses.replace(f, skins=[s2] + list(f.skins[1:])))


def test_skc_peak_memory_within_the_stated_bound() -> None:
    """10x the file + 4 MiB (docs/robustness.md); a 1.3 MB mesh peaked at ~15x before."""
    data = _big_skc(30)
    assert len(data) > 1_200_000
    tracemalloc.start()
    try:
        f = skc.parse(data)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert f.skins[0].num_vertices > 10_000
    assert peak <= 10 * len(data) + (4 << 20), f"peak {peak / len(data):.1f}x of {len(data)} bytes"


def test_scene_and_mesh_fifo_are_refused(tmp_path: Path) -> None:
    """The world files of `simulate --world` go through the same regular-file check."""
    from meteor_anim.motion.scene import read_mesh, read_scene
    for name, reader in (("w.json", read_scene), ("w.obj", read_mesh)):
        p = tmp_path / name
        with fifo_never_opened(p) as opened:
            with pytest.raises(FormatError, match="FIFO"):
                reader(p)
        assert not opened


def test_viewer_content_key_does_not_block_on_a_fifo(tmp_path: Path, sample_folder: Path) -> None:
    import shutil
    from meteor_anim.outputs.viewer.models import Catalogue
    folder = tmp_path / "g"
    shutil.copytree(sample_folder, folder)
    (folder / "p0.amb").unlink()
    with fifo_never_opened(folder / "p0.amb") as opened:
        from meteor_anim.model.folder import GameFolder
        cache = Catalogue(GameFolder(folder))
        with pytest.raises(FormatError, match="FIFO"):
            cache.content_key(0, None)
    assert not opened
