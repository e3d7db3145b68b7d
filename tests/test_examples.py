"""Every example script runs to completion (they are the samples users copy), both on the
generated sample character (no game data needed) and on the real data when present."""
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


def _run(script: Path, env: dict, cwd: Path) -> subprocess.CompletedProcess:
    r = subprocess.run([sys.executable, str(script), *ARGS.get(script.stem, [])], cwd=cwd, env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip(), "an example should print what it did"
    return r


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs_without_game_data(script: Path, tmp_path: Path):
    env = {k: v for k, v in os.environ.items() if k not in ("METEOR_DATA", "METEOR_REQUIRE_DATA")}
    r = _run(script, env, tmp_path)
    assert "METEOR_DATA" not in r.stderr
    # the generated sample lives in a temporary folder that is gone afterwards
    assert not any(p.name.startswith("meteor-sample-") for p in tmp_path.iterdir())


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs_on_game_data(script: Path, data_dir: Path, tmp_path: Path):
    _run(script, {**os.environ, "METEOR_DATA": str(data_dir)}, tmp_path)
