"""Lazy numba: a command that poses little never imports it; big work or an explicit
choice loads it; the numpy path used meanwhile gives the kernels' results."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from meteor_anim.runtime import jobs
from tests.conftest import real_file

ROOT = Path(__file__).resolve().parents[2]

_PROBE = r"""
import json, sys
import numpy as np
from meteor_anim.runtime import _backend, jobs
rng = np.random.default_rng(0)
q = rng.normal(size=(4, 36, 4)).astype(np.float32); q /= np.linalg.norm(q, axis=-1, keepdims=True)
t = rng.normal(size=(4, 36, 3)).astype(np.float32)
par = np.arange(-1, 35, dtype=np.int32)
small = jobs.sample_to_model(par, q, t, 0, 1, 0.25)
after_small = "numba" in sys.modules
big_c = _backend.BIG_WORK // 36 + 1
ka = np.zeros(big_c, np.int64)
jobs.sample_to_model(par, q, t, ka, ka + 1, np.full(big_c, 0.25, np.float32))
print(json.dumps({"after_small": after_small, "after_big": "numba" in sys.modules,
                  "backend": jobs.get_backend(), "rot": small.rot.tolist()}))
"""


def _run(code: str, **env: str) -> subprocess.CompletedProcess:
    e = {k: v for k, v in os.environ.items() if k != "METEOR_ANIM_BACKEND"}
    e.update(PYTHONPATH=str(ROOT), **env)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=e, cwd=ROOT,
                          check=True)


def test_cli_info_does_not_import_numba():
    pos = real_file("P0.pos")
    code = ("import sys; from meteor_anim.cli.main import main; rc = main(['info', %r]); "
            "print('NUMBA', 'numba' in sys.modules, rc)" % str(pos))
    out = _run(code).stdout
    assert "NUMBA False 0" in out


def test_cli_info_of_a_pos_file_does_not_import_numpy():
    """Building the parser (every command's options) and reading one .pos file need neither
    numpy nor the model: the package roots re-export lazily (half of the start-up before)."""
    pos = real_file("P0.pos")
    code = ("import sys; from meteor_anim.cli.main import main; rc = main(['info', %r]); "
            "print('HEAVY', sorted(m for m in ('numpy', 'meteor_anim.model.character', 'meteor_anim.play.crowd') "
            "if m in sys.modules), rc)" % str(pos))
    out = _run(code).stdout
    assert "HEAVY [] 0" in out


@pytest.mark.skipif("numba" not in jobs.available_backends(), reason="numba not installed")
def test_small_work_runs_numpy_until_big_work_loads_the_kernels():
    r = json.loads(_run(_PROBE).stdout.strip().splitlines()[-1])
    assert r["after_small"] is False and r["after_big"] is True and r["backend"] == "numba"
    # the numpy answer of the small call agrees with the kernels
    rng = np.random.default_rng(0)
    q = rng.normal(size=(4, 36, 4)).astype(np.float32)
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    t = rng.normal(size=(4, 36, 3)).astype(np.float32)
    with jobs.use_backend("numba"):
        ref = jobs.sample_to_model(np.arange(-1, 35, dtype=np.int32), q, t, 0, 1, 0.25)
    np.testing.assert_allclose(np.array(r["rot"], np.float32), ref.rot, atol=2e-6)


_COUNT_PROBE = r"""
import json, math, sys
import numpy as np
from meteor_anim.runtime import _backend, jobs
par = np.array([-1, 0, 1, 2, 2, 4, 0], np.int32)      # depths 0 1 2 3 3 4 1: 5 levels
q = np.zeros((1, 7, 4), np.float32); q[..., 0] = 1
t = np.ones((1, 7, 3), np.float32)
calls = 0
while "numba" not in sys.modules and calls < 100000:
    jobs.local_to_model(par, q, t)
    calls += 1
per_call = _backend.NUMPY_S_PER_CALL + 7 * _backend.NUMPY_S_PER_ELEMENT + 5 * _backend.NUMPY_S_PER_LEVEL
print(json.dumps({"calls": calls, "expected": math.ceil(_backend.LOAD_BUDGET_S / per_call) + 1}))
"""


@pytest.mark.skipif("numba" not in jobs.available_backends(), reason="numba not installed")
def test_small_forward_kinematics_is_charged_per_level():
    """The numpy forward kinematics costs a step per skeleton level whatever the batch
    (~55 us each: 650 us for one P0 character), so a loop of one-character calls loads
    numba after the budget's worth of *those* costs, not of 30 us calls (before: 50x
    later, ~20 s of numpy for a script posing one character per call)."""
    r = json.loads(_run(_COUNT_PROBE).stdout.strip().splitlines()[-1])
    assert r["calls"] == r["expected"]


@pytest.mark.skipif("numba" not in jobs.available_backends(), reason="numba not installed")
def test_explicit_numba_loads_at_once():
    code = "import sys; from meteor_anim.runtime import jobs; print('NUMBA', 'numba' in sys.modules)"
    assert "NUMBA True" in _run(code, METEOR_ANIM_BACKEND="numba").stdout
    assert "NUMBA False" in _run(code, METEOR_ANIM_BACKEND="numpy").stdout
    code = "import sys; from meteor_anim.runtime import jobs; jobs.set_backend('numba'); print('NUMBA', jobs.kernels_loaded())"
    assert "NUMBA True" in _run(code).stdout


_SWITCH = r"""
import json, sys
import numpy as np
from meteor_anim.runtime import jobs
rng = np.random.default_rng(0)
q = rng.normal(size=(4, 36, 4)).astype(np.float32); q /= np.linalg.norm(q, axis=-1, keepdims=True)
t = rng.normal(size=(4, 36, 3)).astype(np.float32)
par = np.arange(-1, 35, dtype=np.int32)
ka = np.zeros(8, np.int64)
switch = None
for i in range(20000):
    jobs.sample_to_model(par, q, t, ka, ka + 1, np.full(8, 0.25, np.float32))
    if jobs.kernels_loaded():
        switch = i
        break
print(json.dumps({"switch": switch}))
"""


def test_the_switch_to_numba_comes_at_the_same_call_in_every_run() -> None:
    """The rent-or-buy budget is counted from the work, not clocked: a loaded machine
    must not move the call at which results change from numpy's to numba's rounding."""
    runs = []
    for _ in range(2):
        r = _run(_SWITCH)
        assert r.returncode == 0, r.stderr[-2000:]
        runs.append(json.loads(r.stdout.strip().splitlines()[-1])["switch"])
    assert runs[0] is not None and runs[0] > 0, runs
    assert runs[0] == runs[1], runs
