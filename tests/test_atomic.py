"""Faults during writes: kills, read-only folders, full disks, concurrent writers.

Tests run as root, so ``chmod`` cannot make a folder read-only.  The real faults used
here are: a private mount namespace with a tiny or read-only tmpfs (``unshare -m``,
skipped where mounting is not allowed), sysfs (which refuses new files even to root),
a path whose parent is a file, ``/dev/full`` (the kernel's always-full device) and a
child process killed with SIGKILL.  Monkeypatched faults cover each step of the write
(the data write, fsync, the rename) on every machine.
"""
from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path
from typing import List

import numpy as np
import pytest

import meteor_anim
from meteor_anim import _atomic
from meteor_anim.formats import amb, bnc
from meteor_anim._atomic import atomic_write_bytes
from meteor_anim.errors import OutputError

ROOT = Path(__file__).resolve().parents[2]


def skeleton(tag: float = 0.0) -> bnc.BncFile:
    """A small made-up skeleton; ``tag`` makes distinct contents."""
    return bnc.BncFile.build(["root", "arm"], ["d_base"], [2, 0, -1],
                             [[0, 0, tag], [1, 0, 0], [0, 0, 0]],
                             [[1, 0, 0, 0], [1, 0, 0, 0], [1, 0, 0, 0]])


def animation(frames: int, value: float) -> amb.AmbFile:
    """A made-up animation of ``frames`` frames whose every float is ``value``."""
    b, d = 30, 6
    return amb.AmbFile.from_arrays(
        fps=30, frame_numbers=np.arange(frames), root_positions=np.full((frames, 3), value),
        rotations=np.full((frames, b, 4), value), dummy_parents=["NULL"] * d,
        dummy_positions=np.full((frames, d, 3), value), dummy_rotations=np.full((frames, d, 4), value))


def leftovers(folder: Path) -> List[str]:
    return sorted(p.name for p in folder.iterdir())


# ----------------------------------------------------------------------------- basics

def test_write_then_read_back(tmp_path: Path) -> None:
    p = meteor_anim.write(skeleton(1.5), tmp_path / "s.bnc")
    assert meteor_anim.read(p) == skeleton(1.5)
    assert leftovers(tmp_path) == ["s.bnc"]


def test_new_file_mode_follows_the_umask_not_mkstemp(tmp_path: Path) -> None:
    """mkstemp makes 0600 files; an export must be readable like any file the user makes."""
    old = os.umask(0o022)
    try:
        atomic_write_bytes(tmp_path / "a.bnc", b"x")
        assert stat.S_IMODE((tmp_path / "a.bnc").stat().st_mode) == 0o644
    finally:
        os.umask(old)


def test_overwrite_keeps_the_existing_mode(tmp_path: Path) -> None:
    p = tmp_path / "a.bnc"
    p.write_bytes(b"old")
    p.chmod(0o640)
    atomic_write_bytes(p, b"new")
    assert p.read_bytes() == b"new" and stat.S_IMODE(p.stat().st_mode) == 0o640


def test_long_name_temporary_fits(tmp_path: Path) -> None:
    name = "n" * 250 + ".bnc"
    atomic_write_bytes(tmp_path / name, b"x")
    assert leftovers(tmp_path) == [name]


# ----------------------------------------------------------------------------- overwrite=False

def test_overwrite_false_never_clobbers(tmp_path: Path) -> None:
    p = tmp_path / "s.bnc"
    p.write_bytes(b"precious")
    with pytest.raises(OutputError, match="exists") as ei:
        meteor_anim.write(skeleton(), p, overwrite=False)
    assert ei.value.errno == errno.EEXIST
    assert p.read_bytes() == b"precious" and leftovers(tmp_path) == ["s.bnc"]


def test_overwrite_false_with_a_dangling_symlink(tmp_path: Path) -> None:
    """A symlink to nowhere is still a name in use: not replaced."""
    p = tmp_path / "s.bnc"
    p.symlink_to(tmp_path / "nowhere")
    with pytest.raises(OutputError, match="exists"):
        atomic_write_bytes(p, b"x", overwrite=False)
    assert p.is_symlink()


def test_overwrite_false_loses_the_race_cleanly(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Another process creates the name while we write: we must not replace its file."""
    p = tmp_path / "s.bnc"
    real_fsync = os.fsync

    def fsync_then_someone_else_writes(fd: int) -> None:
        real_fsync(fd)
        if not p.exists():
            p.write_bytes(b"the other writer")

    monkeypatch.setattr(_atomic.os, "fsync", fsync_then_someone_else_writes)
    with pytest.raises(OutputError, match="exists"):
        atomic_write_bytes(p, b"mine", overwrite=False)
    assert p.read_bytes() == b"the other writer" and leftovers(tmp_path) == ["s.bnc"]


def test_overwrite_false_many_threads_exactly_one_wins(tmp_path: Path) -> None:
    p = tmp_path / "race.bnc"
    contents = [f"writer {i}\n".encode() * 2000 for i in range(16)]
    results: List[object] = [None] * len(contents)
    start = threading.Barrier(len(contents))

    def work(i: int) -> None:
        start.wait()
        try:
            atomic_write_bytes(p, contents[i], overwrite=False)
            results[i] = "ok"
        except OutputError as e:
            results[i] = e

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(contents))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    winners = [i for i, r in enumerate(results) if r == "ok"]
    assert len(winners) == 1, results
    assert all(isinstance(r, OutputError) and "exists" in str(r) for r in results if r != "ok")
    assert p.read_bytes() == contents[winners[0]]
    assert leftovers(tmp_path) == ["race.bnc"]


# ----------------------------------------------------------------------------- killed mid-way

@pytest.mark.parametrize("step", ["write", "fsync", "replace"])
def test_failure_at_each_step_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                             step: str) -> None:
    """An OSError at any step: OutputError, no file under the final name, no temporary."""
    p = tmp_path / "a.amb"

    def boom(*a, **k):
        raise OSError(errno.EIO, "Input/output error")

    if step == "write":
        real_fdopen = os.fdopen

        def fdopen(fd, *a, **k):
            f = real_fdopen(fd, *a, **k)

            class HalfWriter:
                def __enter__(self):
                    return self

                def __exit__(self, *exc):
                    f.close()
                    return False

                def write(self, data):
                    f.write(data[:len(data) // 2])
                    f.flush()
                    raise OSError(errno.EIO, "Input/output error")

                def __getattr__(self, name):
                    return getattr(f, name)
            return HalfWriter()
        monkeypatch.setattr(_atomic.os, "fdopen", fdopen)
    else:
        monkeypatch.setattr(_atomic.os, step, boom)
    with pytest.raises(OutputError, match="Input/output error") as ei:
        meteor_anim.write(animation(50, 1.0), p)
    assert ei.value.errno == errno.EIO
    assert leftovers(tmp_path) == []


def test_failure_keeps_the_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    p = tmp_path / "a.bnc"
    meteor_anim.write(skeleton(1.0), p)
    before = p.read_bytes()
    monkeypatch.setattr(_atomic.os, "replace", lambda *a: (_ for _ in ()).throw(OSError(errno.EIO, "boom")))
    with pytest.raises(OutputError):
        meteor_anim.write(skeleton(2.0), p)
    assert p.read_bytes() == before and leftovers(tmp_path) == ["a.bnc"]


def test_ctrl_c_mid_write_removes_the_temporary(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """KeyboardInterrupt is not turned into OutputError, and still cleans up."""
    def interrupted(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(_atomic.os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_bytes(tmp_path / "a.bnc", b"x" * 100000)
    assert leftovers(tmp_path) == []


_KILL_CHILD = textwrap.dedent("""
    import os, sys, time
    sys.path.insert(0, sys.argv[3])
    from meteor_anim import _atomic
    real_fdopen = os.fdopen

    def slow_fdopen(fd, *a, **k):
        f = real_fdopen(fd, *a, **k)
        class Slow:
            def __enter__(self): return self
            def __exit__(self, *e): f.close()
            def write(self, data):
                mv = memoryview(data)
                for i in range(0, len(mv), 1 << 16):   # a slow disk: 64 KB at a time
                    f.write(mv[i:i + (1 << 16)]); f.flush()
                    if i == 0:
                        print("writing", flush=True)
                    time.sleep(0.002)
            def __getattr__(self, n): return getattr(f, n)
        return Slow()

    _atomic.os.fdopen = slow_fdopen
    _atomic.atomic_write_bytes(sys.argv[1], b"N" * int(sys.argv[2]))
    print("done", flush=True)
""")


@pytest.mark.parametrize("existing", [False, True])
def test_sigkill_during_a_large_write(tmp_path: Path, existing: bool) -> None:
    """A real process killed with SIGKILL halfway through writing 32 MB: the final name
    holds nothing (or the old file, intact); only a ``.NAME.*.tmp`` may remain."""
    out = tmp_path / "big.amb"
    if existing:
        out.write_bytes(b"OLD" * 1000)
    size = 32 << 20
    child = subprocess.Popen([sys.executable, "-c", _KILL_CHILD, str(out), str(size), str(ROOT)],
                             stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "writing"
        tmp = None
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            tmps = [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
            if tmps and 0 < tmps[0].stat().st_size < size:
                tmp = tmps[0]
                break
            time.sleep(0.001)
        assert tmp is not None, "never saw the temporary file mid-write"
        child.send_signal(signal.SIGKILL)
        child.wait(10)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == -signal.SIGKILL
    assert tmp.stat().st_size < size                       # it really was cut off halfway
    if existing:
        assert out.read_bytes() == b"OLD" * 1000
    else:
        assert not out.exists()
    assert [p.name for p in tmp_path.iterdir() if p != out] == [tmp.name]
    assert tmp.name.startswith(".big.amb.") and tmp.name.endswith(".tmp")


# ----------------------------------------------------------------------------- read-only, full

def test_parent_is_a_file(tmp_path: Path) -> None:
    (tmp_path / "file").write_bytes(b"")
    with pytest.raises(OutputError, match="cannot write: Not a directory") as ei:
        meteor_anim.write(skeleton(), tmp_path / "file" / "s.bnc")
    assert ei.value.errno == errno.ENOTDIR and leftovers(tmp_path) == ["file"]


def test_missing_folder(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="No such file or directory"):
        meteor_anim.write(skeleton(), tmp_path / "nope" / "s.bnc")


def test_destination_is_a_folder(tmp_path: Path) -> None:
    (tmp_path / "s.bnc").mkdir()
    with pytest.raises(OutputError, match="Is a directory"):
        meteor_anim.write(skeleton(), tmp_path / "s.bnc")
    assert leftovers(tmp_path) == ["s.bnc"] and (tmp_path / "s.bnc").is_dir()


def test_sysfs_refuses_even_root() -> None:
    """sysfs is a real folder in which nobody, root included, may create a file."""
    if not Path("/sys/kernel").is_dir():
        pytest.skip("no sysfs here")
    target = Path("/sys/kernel/meteor-anim-test.bnc")
    with pytest.raises(OutputError, match="cannot write") as ei:
        meteor_anim.write(skeleton(), target)
    assert ei.value.errno in (errno.EACCES, errno.EPERM, errno.EROFS)
    assert not target.exists()


def test_read_only_folder_simulated(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def erofs(*a, **k):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(_atomic.tempfile, "mkstemp", erofs)
    with pytest.raises(OutputError, match="Read-only file system") as ei:
        meteor_anim.write(skeleton(), tmp_path / "s.bnc")
    assert ei.value.errno == errno.EROFS and leftovers(tmp_path) == []


def test_full_disk_simulated_with_dev_full(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The temporary file's descriptor is swapped for /dev/full, so the kernel itself
    answers ENOSPC to the real write/flush."""
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full")
    real_mkstemp = _atomic.tempfile.mkstemp

    def mkstemp_on_full_device(*a, **k):
        fd, name = real_mkstemp(*a, **k)
        os.close(fd)
        return os.open("/dev/full", os.O_WRONLY), name

    monkeypatch.setattr(_atomic.tempfile, "mkstemp", mkstemp_on_full_device)
    monkeypatch.setattr(_atomic.os, "fchmod", lambda fd, mode: None)  # a device, not our file
    with pytest.raises(OutputError, match="No space left on device") as ei:
        meteor_anim.write(animation(20, 0.5), tmp_path / "a.amb")
    assert ei.value.errno == errno.ENOSPC and leftovers(tmp_path) == []


_MOUNT_CHILD = textwrap.dedent("""
    import json, os, sys
    sys.path.insert(0, sys.argv[2])
    import numpy as np
    import meteor_anim
    from meteor_anim.formats import amb
    from meteor_anim.errors import OutputError
    d = sys.argv[1]
    mode = sys.argv[3]
    res = {}
    def anim(n, v):
        return amb.AmbFile.from_arrays(
            fps=30, frame_numbers=np.arange(n), root_positions=np.full((n, 3), v),
            rotations=np.full((n, 30, 4), v), dummy_parents=["NULL"] * 6,
            dummy_positions=np.full((n, 6, 3), v), dummy_rotations=np.full((n, 6, 4), v))
    if mode == "full":
        meteor_anim.write(anim(10, 1.0), os.path.join(d, "small.amb"))   # fits
        res["small_ok"] = meteor_anim.read(os.path.join(d, "small.amb")) == anim(10, 1.0)
        for name in ("small.amb", "big.amb"):                        # 10 000 frames: 7 MB
            try:
                meteor_anim.write(anim(10000, 2.0), os.path.join(d, name))
                res[name] = "written"
            except OutputError as e:
                res[name] = [str(e), e.errno]
        res["small_intact"] = meteor_anim.read(os.path.join(d, "small.amb")) == anim(10, 1.0)
    else:
        try:
            meteor_anim.write(anim(10, 1.0), os.path.join(d, "x.amb"))
            res["x"] = "written"
        except OutputError as e:
            res["x"] = [str(e), e.errno]
    res["files"] = sorted(os.listdir(d))
    print(json.dumps(res))
""")


def _in_private_mount(tmp_path: Path, options: str, mode: str) -> dict:
    """Run the child in a new mount namespace over a tmpfs mounted with ``options``
    (nothing leaks to the machine; skipped where unshare/mount are not allowed)."""
    if shutil.which("unshare") is None or shutil.which("mount") is None:
        pytest.skip("unshare/mount not available")
    d = tmp_path / "mnt"
    d.mkdir()
    script = tmp_path / "child.py"
    script.write_text(_MOUNT_CHILD)
    cmd = ["unshare", "-m", "--propagation", "private", "sh", "-c",
           f'mount -t tmpfs -o {options} tmpfs "$1" || exit 77; exec "$2" "$3" "$1" "$4" "$5"',
           "sh", str(d), sys.executable, str(script), str(ROOT), mode]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if r.returncode == 77 or (r.returncode != 0 and "unshare" in r.stderr):
        pytest.skip(f"cannot mount a private tmpfs here: {r.stderr.strip()[:200]}")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_full_disk_real_tmpfs(tmp_path: Path) -> None:
    """A 1 MB tmpfs: the 7 MB write fails with ENOSPC as OutputError, the small file it
    would have replaced is intact, and no temporary is left filling the disk."""
    res = _in_private_mount(tmp_path, "size=1m", "full")
    assert res["small_ok"] and res["small_intact"]
    for name in ("small.amb", "big.amb"):
        msg, err = res[name]
        assert err == errno.ENOSPC and "No space left on device" in msg and name in msg
    assert res["files"] == ["small.amb"]


def test_read_only_folder_real_mount(tmp_path: Path) -> None:
    res = _in_private_mount(tmp_path, "ro,size=1m", "ro")
    msg, err = res["x"]
    assert err == errno.EROFS and "Read-only file system" in msg
    assert res["files"] == []


# ----------------------------------------------------------------------------- concurrency

def test_concurrent_threads_different_and_same_names(tmp_path: Path) -> None:
    """8 threads each write 3 own files and all fight over 1 shared name, with 2 MB
    animations: every file ends complete and valid, the shared one equal to one writer's."""
    n = 8
    anims = [animation(3000, float(i)) for i in range(n)]
    blobs = [amb.serialize(a) for a in anims]
    errors: List[BaseException] = []
    start = threading.Barrier(n)

    def work(i: int) -> None:
        try:
            start.wait()
            for k in range(3):
                meteor_anim.write(anims[i], tmp_path / f"own_{i}_{k}.amb")
                meteor_anim.write(anims[i], tmp_path / "shared.amb")
        except BaseException as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for i in range(n):
        for k in range(3):
            assert (tmp_path / f"own_{i}_{k}.amb").read_bytes() == blobs[i]
    assert (tmp_path / "shared.amb").read_bytes() in blobs
    assert meteor_anim.read(tmp_path / "shared.amb") in anims
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


_WRITER = textwrap.dedent("""
    import sys
    sys.path.insert(0, sys.argv[3])
    import numpy as np
    import meteor_anim
    from meteor_anim.formats import amb
    i, folder = int(sys.argv[1]), sys.argv[2]
    a = amb.AmbFile.from_arrays(
        fps=30, frame_numbers=np.arange(2000), root_positions=np.full((2000, 3), float(i)),
        rotations=np.full((2000, 30, 4), float(i)), dummy_parents=["NULL"] * 6,
        dummy_positions=np.full((2000, 6, 3), float(i)), dummy_rotations=np.full((2000, 6, 4), float(i)))
    for k in range(4):
        meteor_anim.write(a, f"{folder}/own_{i}.amb")
        meteor_anim.write(a, f"{folder}/shared.amb")
""")


def test_concurrent_processes_same_folder(tmp_path: Path) -> None:
    n = 4
    procs = [subprocess.Popen([sys.executable, "-c", _WRITER, str(i), str(tmp_path), str(ROOT)])
             for i in range(n)]
    assert [p.wait(120) for p in procs] == [0] * n
    values = set()
    for i in range(n):
        a = meteor_anim.read(tmp_path / f"own_{i}.amb")
        assert a.num_frames == 2000 and np.all(a.rotations == float(i))
    shared = meteor_anim.read(tmp_path / "shared.amb")
    assert shared.num_frames == 2000
    values = set(np.unique(shared.rotations).tolist())
    assert len(values) == 1 and values.pop() in {float(i) for i in range(n)}  # one writer's, whole
    assert sorted(leftovers(tmp_path)) == sorted([f"own_{i}.amb" for i in range(n)] + ["shared.amb"])
