"""Every example script runs to completion on the real data (they are the samples users copy)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted(p for p in (Path(__file__).resolve().parents[1] / "examples").glob("*.py")
                  if not p.name.startswith("_"))


#: arguments for examples that would otherwise run until Ctrl-C
ARGS = {"view_character": ["", "0", "0", "1.5"]}


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(script: Path, data_dir: Path, tmp_path: Path):
    env = {**os.environ, "METEOR_DATA": str(data_dir)}
    r = subprocess.run([sys.executable, str(script), *ARGS.get(script.stem, [])], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip(), "an example should print what it did"
