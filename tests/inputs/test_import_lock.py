"""Two ``import-anim --append-to`` at once on the same files (issue 27): both exited 0, the
table held one of the two poses and the ``.amb`` 65 of the 130 new frames.  Now the second
waits for the first one's lock and reads what it wrote."""
from __future__ import annotations

import shutil
import threading
import time
from pathlib import Path

import pytest

from meteor_anim import _atomic, formats
from meteor_anim.formats import amb as amb_mod
from meteor_anim.inputs import importer


def _slow_import(monkeypatch, seconds: float = 0.4) -> None:
    """Widen the window between reading the base and writing the result (the race)."""
    real = importer.import_animation

    def slow(*a, **k):
        out = real(*a, **k)
        time.sleep(seconds)
        return out
    monkeypatch.setattr(importer, "import_animation", slow)


def test_concurrent_appends_keep_both(p0_bnc: Path, p0_amb: Path, p0_exports: dict, tmp_path: Path,
                                      monkeypatch) -> None:
    amb, pos = tmp_path / "p0.amb", tmp_path / "P0.pos"
    shutil.copyfile(p0_amb, amb)
    shutil.copyfile(p0_bnc.with_name("P0.pos"), pos)
    old = amb_mod.parse(amb.read_bytes())
    old_ids = {p.id for p in formats.read(pos).poses}
    _slow_import(monkeypatch)
    results, errors = {}, []

    def run(pose_id: int) -> None:
        try:
            results[pose_id] = importer.import_files(p0_bnc, p0_exports["bvh"], amb, pos=pos, pose_id=pose_id,
                                                     append_to=amb, force=True)
        except Exception as e:    # noqa: BLE001  (reported below)
            errors.append(e)
    threads = [threading.Thread(target=run, args=(n,)) for n in (9001, 9002)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert not errors, errors
    new = amb_mod.parse(amb.read_bytes())
    frames = results[9001]["frames"]
    assert new.num_frames == old.num_frames + 2 * frames             # 130 new frames, not 65
    table = formats.read(pos)
    assert {p.id for p in table.poses} == old_ids | {9001, 9002}      # both poses
    a, b = table.get(9001), table.get(9002)
    assert {a.start, b.start} == {old.last_frame + 1, old.last_frame + 1 + frames}   # no overlap
    assert new.last_frame == old.last_frame + 2 * frames
    assert not _atomic.lock_path(amb).exists() and not _atomic.lock_path(pos).exists()


def test_lock_waits_and_times_out(tmp_path: Path, monkeypatch) -> None:
    target = tmp_path / "p0.amb"
    monkeypatch.setattr(_atomic, "LOCK_TIMEOUT", 0.3)
    with _atomic.locked([target]):
        assert _atomic.lock_path(target).exists()
        t0 = time.monotonic()
        with pytest.raises(_atomic.OutputError, match="another writer holds"):
            with _atomic.locked([target], timeout=0.3):
                pass
        assert time.monotonic() - t0 >= 0.3
    assert not _atomic.lock_path(target).exists()
    with _atomic.locked([target, None, target]):     # a repeated path is locked once
        pass


def test_lock_in_a_missing_folder_is_no_error(tmp_path: Path) -> None:
    with _atomic.locked([tmp_path / "no" / "such.amb"]):
        pass
