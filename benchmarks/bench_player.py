"""Action player benchmark: one batched crowd tick against the same characters one by one.

    python benchmarks/bench_player.py          # a small table
    python benchmarks/bench_player.py --json   # one JSON line (keys below)

A ``Crowd`` of 1,000 characters, each playing a different pose (every playable pose of the
character in turn), with transitions in all three blend modes, queued moves, chaining
(links, idle), loop exits and root motion; each tick the commands for that tick (a batch of
``play`` and ``queue`` calls) plus ``update(1/30)``, down to model-space matrices.

Keys: ``crowd_tick_ms`` (best tick; target <= 5), ``crowd_tick_median_ms``,
``single_tick_ms`` (the same 1,000 characters as 1,000 ``ActionPlayer`` objects, the same
commands, one tick for all of them), ``crowd_vs_single`` (single over crowd, best against
best; target >= 20), ``single_us_per_character``, ``transitions_per_tick`` (pose starts per
crowd tick, on average), ``floor_sample_fk_ms`` (the runtime's sample + local-to-model with
matrices for the same characters, measured in the same run: what the player adds to it is
``crowd_over_floor``; on a busy machine both rise together), and what ran: ``data``, ``backend``, ``poses``, ``nodes``.

Everything runs on one core (numba and BLAS threads pinned to 1 before import), timed as
CPU time of this thread.  With ``METEOR_DATA`` (default ``../shared/meteor-data``) the real
P0 plays, with a synthetic ``character.amb`` so its 480 playable poses can play; otherwise
the generated sample character (13 poses).
"""
from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, Callable, Dict, List, Tuple  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from meteor_anim.model.character import Character, load_character  # noqa: E402
from meteor_anim.play import ActionPlayer, Crowd, PoseTable  # noqa: E402
from meteor_anim.runtime import jobs  # noqa: E402

CHARACTERS = 1000
DT = 1.0 / 30.0
MODES = ("freeze", "crossfade", "inertialize")
TARGETS = {"crowd_tick_ms": ("<=", 5.0), "crowd_vs_single": (">=", 20.0)}
CLOCK = time.thread_time if hasattr(time, "thread_time") else time.perf_counter


def _character(tmp: str) -> Tuple[Character, str]:
    data = Path(os.environ.get("METEOR_DATA", Path(__file__).resolve().parents[1] / ".." / "shared" /
                               "meteor-data")).resolve()
    if (data / "characters").is_dir():
        try:
            from meteor_anim.synthetic import make_game_folder
            folder = make_game_folder(data, Path(tmp) / "game", characters=(0,))
            return load_character(folder, 0, with_mesh=False), "P0 + synthetic character.amb"
        except Exception as e:   # any failure: fall back to the sample, and say why
            print(f"(real data unavailable: {type(e).__name__}: {e}; using the sample)", file=sys.stderr)
    from meteor_anim.synthetic import make_sample_folder
    return load_character(make_sample_folder(Path(tmp) / "sample"), 0, with_mesh=False), "generated sample"


def plan(table: PoseTable, ticks: int, seed: int = 7) -> List[List[Tuple[str, np.ndarray, np.ndarray, str]]]:
    """Per tick, the commands: (action, chars, pose ids, mode).  Tick 0 starts everyone on a
    different pose; later ticks re-start 1% of the crowd and queue a move for another 1%."""
    rng = np.random.default_rng(seed)
    ids = table.pose_ids
    first = [("play", np.arange(CHARACTERS), ids[np.arange(CHARACTERS) % len(ids)], "freeze")]
    out = [first]
    for k in range(1, ticks):
        chars = rng.choice(CHARACTERS, 20, replace=False)
        out.append([("play", np.sort(chars[:10]), rng.choice(ids, 10), MODES[k % 3]),
                    ("queue", np.sort(chars[10:]), rng.choice(ids, 10), MODES[(k + 1) % 3])])
    return out


def run(ticks: int = 150, single_ticks: int = 12) -> Dict[str, Any]:
    tmp = tempfile.mkdtemp(prefix="bench-player-")
    try:
        ch, data = _character(tmp)
        table = PoseTable.build(ch)
        cmds = plan(table, ticks)
        crowd = Crowd(ch, CHARACTERS, table=table)

        def crowd_tick(k: int) -> int:
            for action, chars, poses, mode in cmds[k]:
                getattr(crowd, action)(poses, chars, 0.1, mode)
            ev = crowd.update(DT)
            return int((ev["kind"] == 4).sum())          # pose_started rows

        times, starts = [], 0
        for k in range(ticks):
            t0 = CLOCK()
            starts += crowd_tick(k)
            times.append(CLOCK() - t0)
        crowd_times = np.array(times[10:])               # after the start-up ticks

        # the floor under it, measured now: the runtime's sample + local-to-model (with
        # matrices) for the same characters, keys and bank, nothing else
        c, par = CHARACTERS, np.ascontiguousarray(ch.skeleton.parents)
        lr, lt = np.empty_like(crowd.local_rot), np.empty_like(crowd.local_trans)
        wr, wp, wm = np.empty_like(lr), np.empty_like(lt), np.empty_like(crowd.world_mat)
        ka, kb, al = crowd._ka.copy(), crowd._kb.copy(), crowd._alpha.copy()

        def floor_tick() -> None:
            jobs.sample(table.rotations, table.translations, ka, kb, al, out_rot=lr, out_trans=lt)
            jobs.local_to_model(par, lr, lt, want_matrices=True, out_rot=wr, out_pos=wp, out_mat=wm)

        floor = []
        for _ in range(100):
            t0 = CLOCK()
            floor_tick()
            floor.append(CLOCK() - t0)
        floor_best = min(floor[5:])
        assert c == len(ka)

        players = [ActionPlayer(ch, table=table) for _ in range(CHARACTERS)]

        def single_tick(k: int) -> None:
            for action, chars, poses, mode in cmds[k]:
                for c, p in zip(chars, poses):
                    getattr(players[int(c)], action)(int(p), 0.1, mode)
            for pl in players:
                pl.update(DT)

        single = []
        for k in range(single_ticks):
            t0 = CLOCK()
            single_tick(k)
            single.append(CLOCK() - t0)
        single_best = min(single[2:])                    # tick 0 starts everyone: not a steady tick
        best = float(crowd_times.min())
        return {"data": data, "backend": jobs.get_backend(), "clock": CLOCK.__name__,
                "numba_threads": int(os.environ["NUMBA_NUM_THREADS"]), "characters": CHARACTERS,
                "poses": table.num_poses, "nodes": table.num_nodes, "ticks": ticks,
                "crowd_tick_ms": best * 1e3, "crowd_tick_median_ms": float(np.median(crowd_times)) * 1e3,
                "single_tick_ms": single_best * 1e3, "single_us_per_character": single_best / CHARACTERS * 1e6,
                "crowd_vs_single": single_best / best, "transitions_per_tick": starts / ticks,
                "floor_sample_fk_ms": floor_best * 1e3, "crowd_over_floor": best / floor_best,
                "blending_at_end": int(crowd.blending.sum())}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _check(out: Dict[str, Any]) -> List[str]:
    bad = []
    for key, (op, target) in TARGETS.items():
        ok = out[key] <= target if op == "<=" else out[key] >= target
        if not ok:
            bad.append(f"{key} = {out[key]:.3f} misses its target {op} {target}")
    return bad


def main(argv: Any = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    ap.add_argument("--quick", action="store_true", help="fewer ticks (a smoke run)")
    args = ap.parse_args(argv)
    out = run(ticks=40 if args.quick else 150, single_ticks=4 if args.quick else 12)
    out["targets"] = {k: f"{op} {v}" for k, (op, v) in TARGETS.items()}
    out["misses"] = _check(out)
    if args.json:
        print(json.dumps(out))
    else:
        show: Callable[[Any], str] = lambda v: f"{v:.3f}" if isinstance(v, float) else str(v)   # noqa: E731
        for k, v in out.items():
            print(f"{k:26} {show(v)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
