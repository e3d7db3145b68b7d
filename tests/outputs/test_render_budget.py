"""The renderer's buffers and the memory budget (issue 27): ``render --size 4096
--supersample 8`` (both in range) asked for 32768x32768 buffers, ~50 GB, and under a memory
cap died with a MemoryError traceback; now one line naming the options, before drawing."""
from __future__ import annotations

import subprocess
import sys
import tracemalloc
from pathlib import Path

import pytest

from meteor_anim import _budget
from meteor_anim.cli.main import main
from meteor_anim.outputs import preview
from meteor_anim.outputs.preview import PreviewOptions, render_memory


def test_huge_render_is_one_line_under_a_memory_cap(sample_folder: Path, tmp_path: Path) -> None:
    out = tmp_path / "x.png"
    code = ("import resource, sys\nresource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))\n"
            "from meteor_anim.cli.main import main\nsys.exit(main(sys.argv[1:]))\n")
    r = subprocess.run([sys.executable, "-c", code, "render", str(sample_folder), "-c", "0", "--size", "4096",
                        "--supersample", "8", "-o", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr[-2000:]
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert "32768x32768" in r.stderr and "--size or --supersample" in r.stderr and "--memory" in r.stderr
    assert not out.exists()


def test_the_budget_option_moves_the_limit(sample_folder: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "x.png"
    argv = ["render", str(sample_folder), "-c", "0", "--size", "256", "--supersample", "5", "--no-texture",
            "-o", str(out)]
    assert main(["--memory", "64M", *argv]) == 2
    assert "over the memory budget of 64.0 MiB" in capsys.readouterr().err
    assert main(argv) == 0 and out.exists()
    assert _budget.memory_budget() >= 64 << 20         # the option applied to that command only


def test_frames_count_in_the_estimate(sample_character) -> None:
    opt = PreviewOptions(size=512, supersample=3)
    assert render_memory(opt, 100) > render_memory(opt, 1) + 100 * 512 * 512 * 4
    _budget.set_budget(256 << 20)
    try:
        with pytest.raises(_budget.BudgetError, match="--frames"):
            preview.render_frames(sample_character, 0, [0.0] * 400, options=opt)
    finally:
        _budget.set_budget(None)


def test_threads_are_lowered_to_fit_the_budget() -> None:
    opt = PreviewOptions(size=512, supersample=3)
    _budget.set_budget(render_memory(opt, 10, 2) + 1)
    try:
        assert preview._threads_within_budget(opt, 10, 4) == 2
    finally:
        _budget.set_budget(None)
    assert preview._threads_within_budget(opt, 10, 4) == 4


def test_estimate_covers_what_a_render_allocates(sample_character) -> None:
    """The traced peak of a still is within the estimate (and not far below it)."""
    opt = PreviewOptions(size=256, supersample=3)
    preview.render(sample_character, options=opt, rest=True)       # compile the kernels first
    tracemalloc.start()
    try:
        preview.render(sample_character, options=opt, rest=True)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    est = render_memory(opt)
    assert 0.3 * est < peak <= est, (peak, est)
