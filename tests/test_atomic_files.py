"""Writing a pair of files (a .bvh and its .bvh.json): both new or both old (issue 15,
item 12), and the output-folder rule (checked before the work, created after it)."""
from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest

from meteor_anim import _atomic
from meteor_anim.errors import OutputError


def _pair(tmp_path: Path):
    a, b = tmp_path / "p0.bvh.json", tmp_path / "p0.bvh"
    a.write_bytes(b"old json")
    b.write_bytes(b"old bvh")
    return a, b


def _leftovers(tmp_path: Path):
    return sorted(p.name for p in tmp_path.iterdir() if p.name.endswith((".tmp", ".old")))


def test_pair_written_together(tmp_path: Path) -> None:
    a, b = _pair(tmp_path)
    _atomic.atomic_write_files([(a, b"new json"), (b, b"new bvh")])
    assert a.read_bytes() == b"new json" and b.read_bytes() == b"new bvh" and not _leftovers(tmp_path)


@pytest.mark.parametrize("fail_at", [1, 2])
def test_disk_full_on_either_file_keeps_both_old(tmp_path: Path, monkeypatch, fail_at: int) -> None:
    a, b = _pair(tmp_path)
    real = os.fsync
    calls = [0]

    def fsync(fd: int) -> None:
        calls[0] += 1
        if calls[0] == fail_at:
            raise OSError(errno.ENOSPC, "No space left on device")
        real(fd)
    monkeypatch.setattr(os, "fsync", fsync)
    with pytest.raises(OutputError, match="No space left") as ei:
        _atomic.atomic_write_files([(a, b"new json"), (b, b"new bvh")])
    assert ei.value.errno == errno.ENOSPC
    assert a.read_bytes() == b"old json" and b.read_bytes() == b"old bvh" and not _leftovers(tmp_path)


def test_failed_second_rename_undoes_the_first(tmp_path: Path, monkeypatch) -> None:
    a, b = _pair(tmp_path)
    real = os.replace

    def replace(src, dst) -> None:
        if Path(dst) == b:
            raise OSError(errno.EIO, "Input/output error")
        real(src, dst)
    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(OutputError):
        _atomic.atomic_write_files([(a, b"new json"), (b, b"new bvh")])
    monkeypatch.setattr(os, "replace", real)
    assert a.read_bytes() == b"old json" and b.read_bytes() == b"old bvh" and not _leftovers(tmp_path)


def test_new_pair_failing_leaves_neither(tmp_path: Path, monkeypatch) -> None:
    a, b = tmp_path / "n.bvh.json", tmp_path / "n.bvh"
    real = os.replace

    def replace(src, dst) -> None:
        if Path(dst) == b:
            raise OSError(errno.EIO, "Input/output error")
        real(src, dst)
    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(OutputError):
        _atomic.atomic_write_files([(a, b"j"), (b, b"b")])
    assert not a.exists() and not b.exists() and not _leftovers(tmp_path)


def test_no_overwrite_refuses_and_changes_nothing(tmp_path: Path) -> None:
    a, b = _pair(tmp_path)
    b.unlink()
    with pytest.raises(OutputError, match="exists"):
        _atomic.atomic_write_files([(b, b"new bvh"), (a, b"new json")], overwrite=False)
    assert not b.exists() and a.read_bytes() == b"old json"


def test_bvh_force_export_on_a_full_disk_keeps_the_old_pair(sample_folder: Path, tmp_path: Path,
                                                            monkeypatch) -> None:
    from meteor_anim.outputs.batch import export_character
    from meteor_anim.outputs.options import ExportOptions
    opts = ExportOptions(format="bvh", poses=[0], force=True)
    r = export_character(sample_folder, 0, tmp_path, opts)
    old = {p: Path(p).read_bytes() for p in r.paths}
    real = os.fsync
    calls = [0]

    def fsync(fd: int) -> None:
        calls[0] += 1
        if calls[0] == 2:           # the second file of the pair
            raise OSError(errno.ENOSPC, "No space left on device")
        real(fd)
    monkeypatch.setattr(os, "fsync", fsync)
    with pytest.raises(OutputError):
        export_character(sample_folder, 0, tmp_path, ExportOptions(format="bvh", poses=[0, 1], force=True))
    monkeypatch.setattr(os, "fsync", real)
    assert {p: Path(p).read_bytes() for p in r.paths} == old
    assert not _leftovers(tmp_path)


def test_output_dir_checked_not_created(tmp_path: Path) -> None:
    target = tmp_path / "a" / "b"
    assert _atomic.check_output_dir(target) == target
    assert not (tmp_path / "a").exists() and not list(tmp_path.iterdir())
    f = tmp_path / "f"
    f.write_text("x")
    with pytest.raises(OutputError, match="not a folder"):
        _atomic.check_output_dir(f / "out")
    _atomic.make_output_dir(target)
    assert target.is_dir()
