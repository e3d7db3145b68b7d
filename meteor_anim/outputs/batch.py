"""Export one character or every character of a game folder.

- Files are ``OUT/p{N}.glb`` (``.gltf``, ``.bvh`` + ``.bvh.json``), each written to a
  temporary file and renamed into place, so a reader never sees half a file.
- Nothing is overwritten without ``force``: existing targets are refused up front (one
  :class:`OutputError`), and again at rename time in case another process wrote one.
- With ``skip_existing`` a character whose files exist and are complete
  (:func:`meteor_anim.outputs.files.incomplete`) is skipped (``ExportResult.skipped``) and an
  incomplete one is written again, so an interrupted ``--all`` resumes where it stopped.
- ``gltf`` with ``separate``: ``p{N}.gltf`` + ``p{N}.bin`` + textures; ``bvh`` with
  ``split``: ``p{N}-pose{ID}.bvh`` (+ sidecar) per pose (:mod:`.files`).
- A folder is exported by a process pool (``jobs``, default ``min(cpu, 4)``); a broken
  character is reported in one line and the others carry on.  Ctrl-C stops the workers;
  their temporary files are removed, so only complete files remain.
"""
from __future__ import annotations

import os
import signal
import sys
import threading
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

from .._atomic import check_output_dir, output_dir
from ..errors import MeteorError, OutputError
from ..model.folder import GameFolder
from ..model.weapon import choose_weapon
from ..play.weapons import hold
from .bvh import export_bvh, sidecar_path
from .files import bin_path, export_gltf_separate, incomplete, split_bvh_glob, split_bvh_path
from .gltf import export_gltf
from .options import FORMATS, ExportOptions
from .prepare import prepare_export

__all__ = ["ExportResult", "BatchResult", "output_paths", "export_character", "export_folder",
           "check_outputs", "default_jobs"]

PathLike = Union[str, "os.PathLike[str]"]


@dataclass
class ExportResult:
    """What one character's export did (picklable: it crosses the process pool)."""

    number: int
    ok: bool
    paths: List[str] = field(default_factory=list)
    animations: int = 0
    bytes: int = 0
    seconds: float = 0.0
    warnings: List[str] = field(default_factory=list)
    error: Optional[str] = None
    stats: Dict[str, Any] = field(default_factory=dict)
    skipped: bool = False                                  # every file existed and was complete
    kept: List[str] = field(default_factory=list)          # complete files left as they were

    def to_dict(self) -> Dict[str, Any]:
        return asdict(self)


@dataclass
class BatchResult:
    results: List[ExportResult]
    seconds: float = 0.0
    interrupted: bool = False

    @property
    def failures(self) -> List[ExportResult]:
        return [r for r in self.results if not r.ok]

    @property
    def ok(self) -> bool:
        return not self.failures and not self.interrupted

    def to_dict(self) -> Dict[str, Any]:
        return {"ok": self.ok, "seconds": round(self.seconds, 3), "interrupted": self.interrupted,
                "exported": [r.number for r in self.results if r.ok and not r.skipped],
                "skipped": [r.number for r in self.results if r.skipped],
                "failed": [{"number": r.number, "error": r.error} for r in self.failures],
                "results": [r.to_dict() for r in self.results]}


def default_jobs() -> int:
    return max(1, min(os.cpu_count() or 1, 4))


def output_paths(out_dir: PathLike, number: int, fmt: str, options: Optional[ExportOptions] = None) -> List[Path]:
    """The files an export of character ``number`` writes that are known before the
    character is read (the main file first): with ``options.separate`` the ``.bin`` too (the
    textures are named by the .gltf), with ``options.split`` none (one pair per pose)."""
    out = Path(out_dir)
    main = out / f"p{int(number)}{FORMATS[fmt]}"
    if fmt == "bvh":
        return [] if options is not None and options.split else [main, sidecar_path(main)]
    if options is not None and options.separate:
        return [main, bin_path(main)]
    return [main]


def check_outputs(out_dir: PathLike, numbers: Sequence[int], fmt: str, force: bool,
                  options: Optional[ExportOptions] = None) -> None:
    """Refuse up front when a target exists and ``force`` (or ``options.skip_existing``) is
    off (one line, no work done)."""
    if force or (options is not None and options.skip_existing):
        return
    existing = [p for n in numbers for p in output_paths(out_dir, n, fmt, options) if p.exists()]
    if options is not None and options.split:
        existing += [p for n in numbers for p in sorted(Path(out_dir).glob(split_bvh_glob(n)))]
    if existing:
        more = f" (and {len(existing) - 1} more)" if len(existing) > 1 else ""
        raise OutputError(f"{existing[0]}: exists{more}; use --force to overwrite, or --skip-existing to keep "
                          "complete files")




def export_character(folder: Union[PathLike, GameFolder], number: int, out_dir: PathLike, options: Optional[ExportOptions] = None,
                     progress: Optional[Callable[[int, int], None]] = None) -> ExportResult:
    """Export character ``number`` of ``folder`` (a path or a GameFolder) into ``out_dir``.

    Raises MeteorError (FormatError, MissingDataError, OutputError, ...) when it cannot;
    :func:`export_folder` turns those into failed results.  ``progress(done, total)`` is
    called as poses are prepared, when the file is built and when it is written.
    """
    opts = options or ExportOptions()
    t0 = time.perf_counter()
    out = check_output_dir(out_dir)        # writable (or creatable) before any work
    paths = output_paths(out, number, opts.format, opts)
    overwrite = opts.force
    redo: List[str] = []
    if opts.skip_existing and paths:
        found = [(p, incomplete(p)) for p in paths if p.exists()]
        if len(found) == len(paths) and not any(why for _, why in found):
            return ExportResult(number=number, ok=True, skipped=True, paths=[str(p) for p in paths],
                                kept=[str(p) for p in paths], seconds=time.perf_counter() - t0)
        redo = [f"{p}: {why or 'exists, but not with the rest of its files'}; written again" for p, why in found]
        overwrite = overwrite or bool(found)
    check_outputs(out, [number], opts.format, opts.force, opts)
    done = [0]
    total = [2]   # each pose, then building the file, then writing it

    def selected(count: int) -> None:
        total[0] += count

    def step(k: int = 1) -> None:
        done[0] += k
        if progress is not None:
            progress(done[0], total[0])

    prep = prepare_export(folder, number, opts, with_mesh=opts.format != "bvh", on_selected=selected,
                          progress=step)
    ch, clips, warnings = prep.character, prep.clips, prep.warnings
    weapon = choose_weapon(ch.folder, number, opts.weapon)     # before any write: a bad name is exit 2
    if weapon is not None:
        warnings = warnings + weapon.notes
    described = None if weapon is None else weapon.describe()
    held = None if weapon is None else hold(ch.skeleton, weapon)
    scale = opts.resolved_scale
    kept: List[str] = []
    with output_dir(out):                  # only now: the inputs were read and are usable; a failed
        if opts.split:                     # write (a full disk) leaves no empty folder behind
            stats, paths, kept, redo_split = _export_split(ch, clips, out, opts, step, weapon=described)
            redo += redo_split
            if not paths and kept:
                return ExportResult(number=number, ok=True, skipped=True, paths=kept, kept=kept,
                                    seconds=time.perf_counter() - t0, warnings=warnings)
        elif opts.format == "bvh":
            stats = export_bvh(ch, clips, paths[0], scale=scale, root_motion=opts.root_motion,
                               overwrite=overwrite, on_built=step, weapon=described)
        elif opts.separate:
            stats = export_gltf_separate(ch, clips, paths[0], scale=scale, root_motion=opts.root_motion,
                                         overwrite=overwrite, on_built=step, alpha=opts.alpha, weapon=held)
            paths = [Path(p) for p in stats.pop("files")]
        else:
            stats = export_gltf(ch, clips, paths[0], scale=scale, root_motion=opts.root_motion,
                                binary=opts.format == "glb", overwrite=overwrite, on_built=step,
                                alpha=opts.alpha, weapon=held)
    step()
    warnings = list(dict.fromkeys(warnings + redo + list(stats.pop("warnings", []))))
    return ExportResult(number=number, ok=True, paths=[str(p) for p in paths], animations=len(clips),
                        bytes=int(stats.pop("bytes", 0)), seconds=time.perf_counter() - t0, warnings=warnings,
                        stats={k: v for k, v in stats.items() if k not in ("path", "sidecar")}, kept=kept)


def _export_split(ch: Any, clips: Sequence[Any], out: Path, opts: ExportOptions,
                  step: Callable[[], None], weapon: Optional[Dict[str, Any]] = None
                  ) -> Tuple[Dict[str, Any], List[Path], List[str], List[str]]:
    """``--split``: one BVH + sidecar per clip.  Returns (stats, written paths, kept paths,
    notes on files written again).  Existing pairs are refused up front without ``force``,
    kept when complete with ``skip_existing``."""
    todo, kept, redo, existing = [], [], [], []
    for c in clips:
        pair = [split_bvh_path(out, ch.number, c.pose.id)]
        pair.append(sidecar_path(pair[0]))
        found = [(p, incomplete(p)) for p in pair if p.exists()]
        if opts.skip_existing and len(found) == 2 and not any(why for _, why in found):
            kept += [str(p) for p in pair]
            continue
        if found and not (opts.force or opts.skip_existing):
            existing += [p for p, _ in found]
        redo += [f"{p}: {why or 'exists without its pair'}; written again" for p, why in found]
        todo.append((c, pair, bool(found)))
    if existing:
        more = f" (and {len(existing) - 1} more)" if len(existing) > 1 else ""
        raise OutputError(f"{existing[0]}: exists{more}; use --force to overwrite, or --skip-existing to keep "
                          "complete files")
    stats: Dict[str, Any] = {"bytes": 0, "frames": 0, "files": 0, "warnings": []}
    written: List[Path] = []
    for c, pair, over in todo:
        st = export_bvh(ch, [c], pair[0], scale=opts.resolved_scale, root_motion=opts.root_motion,
                        overwrite=opts.force or over, weapon=weapon)
        stats["bytes"] += int(st["bytes"])
        stats["frames"] += int(st["frames"])
        stats["files"] += 2
        written += pair
    step()
    return stats, written, kept, redo


def _one_line(e: BaseException) -> str:
    """A failure as one line: our own errors say what is wrong; anything else is a bug,
    named with its type and where it happened."""
    msg = " ".join(str(e).split()) or type(e).__name__
    if isinstance(e, MeteorError):
        return msg
    tb = traceback.extract_tb(e.__traceback__)
    where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
    return f"{type(e).__name__}: {msg}{where}"


#: set in a worker once Ctrl-C reached it: the tasks still queued for it then return at once
_STOPPING = False
#: whether the worker is inside an export (only then does Ctrl-C raise)
_IN_TASK = False


def _safe_export(folder: Union[PathLike, GameFolder], number: int, out_dir: str, options: ExportOptions) -> ExportResult:
    global _IN_TASK
    t0 = time.perf_counter()
    if _STOPPING:
        return ExportResult(number=number, ok=False, error="interrupted")
    _IN_TASK = True
    try:
        return export_character(folder, number, out_dir, options)
    except Exception as e:  # carry on past a broken character: report it in one line
        return ExportResult(number=number, ok=False, seconds=time.perf_counter() - t0, error=_one_line(e))
    finally:
        _IN_TASK = False


def _on_sigint(signum: int, frame: Any) -> None:
    """Worker Ctrl-C: the first one aborts the export in progress (its temporary file is
    removed on the way out); any later one, or one between tasks, only sets the flag, so
    neither a cleanup nor the pool's own loop is interrupted."""
    global _STOPPING
    first = not _STOPPING
    _STOPPING = True
    if first and _IN_TASK:
        raise KeyboardInterrupt


#: How often a worker checks that the process that started it is still there.
WATCHDOG_SECONDS = 0.5


def _die_with_parent(parent: int) -> None:
    """A worker must not outlive the export that started it (killed with SIGKILL, by the
    OOM killer, ...): on Linux the kernel sends it SIGTERM when the parent dies
    (``PR_SET_PDEATHSIG``); everywhere a daemon thread also watches the parent's pid and
    ends the worker when it changes (the worker is then re-parented)."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGTERM, 0, 0, 0)      # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:          # the parent died before the line above
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(WATCHDOG_SECONDS)
            if os.getppid() != parent:
                os._exit(1)
    threading.Thread(target=watch, name="meteor-anim-parent-watchdog", daemon=True).start()


def _worker_init(parent: Optional[int] = None) -> None:
    # The pool's worker loop survives a KeyboardInterrupt raised in a task and would go
    # on with the next one; the flag makes every task still queued a no-op instead.
    signal.signal(signal.SIGINT, _on_sigint)
    # the CLI's SIGTERM/SIGHUP handler (unwind, then exit) is the parent's: a forked worker dies at once
    for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None:
            signal.signal(sig, signal.SIG_DFL)
    if parent is not None:
        _die_with_parent(parent)


def _remove_temporaries(out_dir: Path, numbers: Sequence[int], fmt: str) -> None:
    """Temporary files of our targets left by a worker killed mid-write (every name an
    export of character N writes starts with ``p{N}`` then ``.``, ``-`` or ``_``)."""
    for n in numbers:
        for pattern in (f".p{int(n)}.*.tmp", f".p{int(n)}-*.tmp", f".p{int(n)}_*.tmp"):
            for tmp in out_dir.glob(pattern):
                try:
                    tmp.unlink()
                except OSError:
                    pass


def export_folder(folder: Union[PathLike, GameFolder], out_dir: PathLike, options: Optional[ExportOptions] = None, *,
                  numbers: Optional[Sequence[int]] = None, jobs: Optional[int] = None,
                  progress: Optional[Callable[[ExportResult], None]] = None) -> BatchResult:
    """Export every character of ``folder`` (or ``numbers``) into ``out_dir``.

    Broken characters become failed results (``BatchResult.failures``) and the others are
    still exported.  Raises OutputError before any work when a target exists and
    ``options.force`` is off.  ``progress(result)`` is called as each character finishes.
    """
    opts = options or ExportOptions()
    t0 = time.perf_counter()
    gf = folder if isinstance(folder, GameFolder) else GameFolder(folder)   # one scan for every character
    nums = sorted(gf.characters) if numbers is None else sorted(set(int(n) for n in numbers))
    if not nums:
        raise MeteorError(f"{gf.path}: no character files found")
    out = check_output_dir(out_dir)        # an unwritable folder fails once, before any work
    check_outputs(out, nums, opts.format, opts.force, opts)
    jobs = default_jobs() if jobs is None else max(1, int(jobs))
    results: List[ExportResult] = []

    def finish(r: ExportResult) -> None:
        results.append(r)
        if progress is not None:
            progress(r)

    if jobs == 1 or len(nums) == 1:
        try:
            for n in nums:
                finish(_safe_export(gf, n, str(out), opts))
        except KeyboardInterrupt:
            _remove_temporaries(out, nums, opts.format)
            raise
        return BatchResult(sorted(results, key=lambda r: r.number), time.perf_counter() - t0)

    import multiprocessing as mp

    from ..runtime import jobs as _jobs
    _jobs.load_kernels()  # before forking: the workers inherit numba imported, not pay it each
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    pool = ProcessPoolExecutor(max_workers=min(jobs, len(nums)), mp_context=ctx, initializer=_worker_init,
                               initargs=(os.getpid(),))
    pending: Dict[Future, int] = {}
    try:
        for n in nums:
            pending[pool.submit(_safe_export, gf, n, str(out), opts)] = n   # the index, not a rescan
        while pending:
            done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
            for f in done:
                n = pending.pop(f)
                try:
                    finish(f.result())
                except Exception as e:  # a worker died (killed, out of memory)
                    finish(ExportResult(number=n, ok=False, error=f"worker failed: {_one_line(e)}"))
    except KeyboardInterrupt:
        _stop_pool(pool)
        _remove_temporaries(out, nums, opts.format)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    return BatchResult(sorted(results, key=lambda r: r.number), time.perf_counter() - t0)


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Interrupt the workers we started (by pid): each aborts its current export and skips
    what is queued for it; then shut the pool down and make sure they are gone."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    for p in procs:
        if p.is_alive():
            try:
                os.kill(p.pid, signal.SIGINT)
            except OSError:
                pass
    pool.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + 10.0
    for p in procs:
        p.join(max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.terminate()
            p.join(1.0)
