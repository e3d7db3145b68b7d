"""Mutation fuzzing of the ``simulate`` script reader (``meteor_anim.play.script``), in the
style of :mod:`fuzz.engine`, whose text mutators and CPU alarm it reuses.  Seeds are scripts
written here (the issue's example and small variations), so no game data is involved.

Property (:func:`check_script_bytes`):

* the reader returns a Script or raises :class:`~meteor_anim.play.script.ScriptError` with a
  one-line message; no other exception; at most ``engine.TIME_LIMIT`` s of CPU;
* a script it accepts (of at most :data:`RUN_TICKS` ticks) runs through ``simulate`` on the
  generated sample character (the command's own path, character motion included) raising
  nothing but MeteorError, and the output holds only finite numbers (strict JSON).
"""
from __future__ import annotations

import json
import random
import time
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

from fuzz import engine

#: accepted scripts longer than this are read but not simulated (keeps the loop fast)
RUN_TICKS = 120

SEEDS: List[Dict[str, Any]] = [
    {"dt": 0.0333, "duration": 3.0, "start": {"position": [0, 0, 0], "facing_deg": 0},
     "commands": [{"t": 0, "play": 140, "blend": 0.1, "mode": "freeze"}, {"t": 0.5, "queue": 295},
                  {"t": 1.5, "face_deg": 90}]},
    {"dt": 0.05, "duration": 2.0, "commands": [{"t": 0, "play": 295, "mode": "inertialize", "blend": 0.2},
                                               {"t": 0.6, "queue": 296, "mode": "crossfade"},
                                               {"t": 1.2, "play": 144}]},
    {"dt": 0.1, "duration": 1.0, "start": {"position": [10.5, -3, 0], "facing_deg": -45},
     "commands": [{"t": 0, "play": 151}, {"t": 0.2, "jump": 368.8}, {"t": 0.4, "target": [50, 0, 0]},
                  {"t": 0.8, "target": None}]},
    {"dt": 1.0, "duration": 0},
]

_CHAR: Dict[str, Any] = {}


def seeds() -> List[engine.Seed]:
    return [engine.Seed(f"script{i}.json", json.dumps(d, indent=1).encode()) for i, d in enumerate(SEEDS)]


def _character() -> Any:
    ch = _CHAR.get("sample")
    if ch is None:
        import tempfile
        from meteor_anim.model.character import load_character
        from meteor_anim.synthetic import make_sample_folder
        ch = _CHAR["sample"] = load_character(make_sample_folder(tempfile.mkdtemp(prefix="meteor-fuzz-script-")), 0,
                                              with_mesh=False)
    return ch


def _read(data: bytes) -> object:
    from meteor_anim.errors import MeteorError
    from meteor_anim.play.script import ScriptError, parse_script
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise engine.FormatError("not UTF-8", "fuzz.json") from None
    try:
        script = parse_script(text, "fuzz.json")
    except ScriptError as e:
        if "\n" in str(e):
            raise AssertionError(f"a script error of more than one line: {str(e)[:200]!r}") from None
        raise engine.FormatError(str(e), "fuzz.json") from None
    if script.num_ticks > RUN_TICKS:
        return script
    try:
        from meteor_anim.motion.simulate import simulate
    except ImportError:   # before character motion: the player's own runner
        from meteor_anim.play.simulate import simulate  # type: ignore[no-redef]
    try:
        out = simulate(_character(), script)
    except MeteorError:
        return script
    json.dumps(out, allow_nan=False)       # ValueError (a failure) on NaN or infinity
    return script


def check_script_bytes(data: bytes) -> engine.Outcome:
    status, result, exc, cpu, _ = engine._run(_read, data, False)
    if status == "hang":
        return engine.Outcome("fail", "slow", "slow@script", f"{exc} for {len(data)} bytes", cpu)
    if status == "exception":
        return engine.Outcome("fail", "exception", engine._signature(exc),  # type: ignore[arg-type]
                              f"{type(exc).__name__}: {str(exc)[:300]}", cpu)
    if cpu > engine.TIME_LIMIT:
        return engine.Outcome("fail", "slow", "slow@script", f"{cpu:.2f} s CPU for {len(data)} bytes", cpu)
    return engine.Outcome(status, cpu=cpu)


@dataclass
class ScriptStats:
    mutants: int = 0
    accepted: int = 0
    rejected: int = 0
    failures: Dict[str, str] = field(default_factory=dict)


def fuzz_script(seconds: float, rng_seed: int = 0, max_mutants: Optional[int] = None) -> ScriptStats:
    """Mutate the seed scripts for ``seconds`` of wall time (fixed RNG seed)."""
    rng = random.Random(rng_seed)
    pool = seeds()
    _character()                                   # built once, outside the per-input CPU limit
    for seed in pool:                              # compile the kernels once (numba JIT on a cold
        try:                                       # cache), outside the per-input CPU limit too
            _read(seed.data)
        except Exception:                          # judged below, under the limit
            pass
    st = ScriptStats()
    t_end = time.monotonic() + seconds
    queue = list(pool)
    while queue or (time.monotonic() < t_end and (max_mutants is None or st.mutants < max_mutants)):
        if queue:
            seed, ops = queue.pop(0), []
        else:
            seed = rng.choice(pool)
            ops, _names = engine.make_mutant(rng, seed, "script")
        data, _ = engine.apply_ops(seed.data, ops)
        out = check_script_bytes(data)
        st.mutants += 1
        if out.status == "ok":
            st.accepted += 1
        elif out.status == "rejected":
            if not ops:
                st.failures[f"seed-rejected@{seed.name}"] = "an unmutated seed script does not read"
            st.rejected += 1
        else:
            st.failures.setdefault(out.signature, f"{out.detail} [seed {seed.name}, ops {ops}]"[:600])
    return st


def main() -> int:
    import argparse
    ap = argparse.ArgumentParser(description="fuzz the simulate script reader")
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    st = fuzz_script(a.seconds, a.seed)
    print(f"script: {st.mutants} mutants, {st.accepted} accepted, {st.rejected} rejected, "
          f"{len(st.failures)} distinct failures")
    for k, v in st.failures.items():
        print(f"  FAIL {k}: {v}")
    return 1 if st.failures else 0


if __name__ == "__main__":
    import sys
    sys.exit(main())
