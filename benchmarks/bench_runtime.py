"""Runtime benchmark: batched sample + local_to_model, skinning, per-tick allocations.

    python benchmarks/bench_runtime.py          # a small table
    python benchmarks/bench_runtime.py --json   # one JSON line (keys below)

Keys: ``sample_fk_ms`` (1,000 characters x 36 nodes, sample + local_to_model with out=
arrays, best tick), ``sample_fk_fused_ms`` (the same tick as one fused ``sample_to_model``
call; ``sample_fk_fused_previous_ms`` the job before issue 16's lane transposes, that of
revision :data:`FUSED_BASELINE`, timed on the same arrays in a child process that imports
that revision (``benchmarks/baseline.py``; ``--baseline REV`` picks another), and
``sample_fk_fused_vs_previous`` the ratio), ``sample_fk_matrices_ms`` (the fused call also
producing (C,N,4,4) model matrices, ``sample_fk_matrices_vs_previous`` against the same revision;
``sample_fk_matrices_vs_separate`` its ratio to sample + local_to_model(out_mat=), timed
interleaved), ``sample_fk_speedup`` (the same 1,000 characters through the single-character path,
one sample + local_to_model call pair each, over the *faster* of the two batched ticks;
``sample_fk_speedup_separate`` / ``_fused`` are the two ratios, and ``sample_fk_speedup_of``
names the one taken), ``skin_mverts_per_s``
(the P0 mesh, positions + normals, 256 poses, weights prepared once as the mesh does),
``skin_k4_mverts_per_s`` (the same size, 4 influences everywhere; ``skin_group_mverts_per_s``
the same for 1, 2, 3 and 4 influences everywhere), ``skin_output_write_ms`` (only filling the
two (C,V,3) outputs: the memory floor), ``skin_layout`` (how the kernel works),
``skin_vs_numpy`` (over the package's numpy path, ``skin_numpy_backend_ms``),
``skin_alloc_bytes`` (tracemalloc peak of one warm skin call with out= arrays), ``skin_vs_previous`` /
``skin_k4_vs_previous`` (over the ``skin`` job before issue 16, revision :data:`SKIN_BASELINE`,
prepared weights, the same arrays, timed in a child process like the fused job's baseline;
with ``--baseline REV`` that revision), ``skin_vs_einsum`` (over a plain
``np.einsum`` implementation of the same skinning), ``tick_alloc_bytes`` (tracemalloc peak
of one warm batched tick of separate jobs; ``fused_tick_alloc_bytes`` the same for the
fused job), ``crowd_tick_ms`` / ``crowd_tick_weapon_ms`` / ``crowd_tick_weapon_ratio`` (the
``Crowd`` tick of 1,000 sample characters without and with a weapon's holder matrices and
trail points, interleaved; issue 23's goal <= 1.1x), plus the raw timings behind them.  The ``.pos``/``.skc`` parse rates and their
ratios to the parsers before issue 16 (``pos_parse_mb_per_s``, ...) come from
``bench_formats.parse_rates``.

Start-up (each a fresh interpreter, CPU time of the child, best of several; warm numba
cache): ``cli_startup_ms`` (``python -m meteor_anim info P0.pos``), ``cli_startup_eager_ms``
(the same command after importing numba, the kernels and the model, player and export
packages up front: how every command started before start-up was made lazy) and
``cli_startup_speedup`` their
ratio; ``numba_import_ms`` (importing the kernels), ``first_call_cached_ms`` (import and
the first call of sample_to_model, local_to_model and skin from the cache) and, without
``--quick``, ``first_call_cold_ms`` (the same with an empty cache directory: the JIT).

Everything runs on one core: numba and BLAS threads are pinned to 1 before import.
Real data (``METEOR_DATA``, default ``../shared/meteor-data``) is used when it loads:
P0's skeleton, every frame of ``p0.amb`` as the clip bank, ``p0.skc`` as the mesh;
otherwise synthetic arrays of the same sizes stand in (reported as ``"data"``).
"""
from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, Callable, Dict, Optional, Tuple  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))      # baseline, bench_formats

from meteor_anim.runtime import jobs, quat  # noqa: E402

CHARACTERS = 1000
#: the revision before issue 16's lane transposes of the fused job (its baseline)
FUSED_BASELINE = "55a78e5"
#: the revision before issue 16's tiled skinning kernel (its baseline)
SKIN_BASELINE = "0c47118~1"
#: the child that times a baseline revision's jobs on arrays from an .npz (ARGS: npz, repeat,
#: job); it writes its results to ARGS["out"] for the comparison
_OLD_JOBS = """
import os
for v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[v] = "1"
import time
import numpy as np
from meteor_anim.runtime import jobs
jobs.set_backend("numba")          # at once, as the parent's warm-up has made it
a = dict(np.load(ARGS["npz"]))
def best(fn, n):
    fn()
    b = float("inf")
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        b = min(b, time.perf_counter() - t0)
    return b
res = {}
if ARGS["job"] == "fused":
    fr, fp, fm = np.empty_like(a["fr"]), np.empty_like(a["fp"]), np.empty_like(a["fm"])
    args = (a["parents"], a["rot"], a["trans"], a["ka"], a["kb"], a["alpha"])
    res["fused"] = best(lambda: jobs.sample_to_model(*args, out_rot=fr, out_pos=fp), ARGS["repeat"])
    res["matrices"] = best(lambda: jobs.sample_to_model(*args, out_rot=fr, out_pos=fp, out_mat=fm), ARGS["repeat"])
    np.savez(ARGS["out"], fr=fr, fp=fp)
else:
    q_p, q_n = np.empty_like(a["o_p"]), np.empty_like(a["o_n"])
    for name, idx, w in (("previous", a["idx"], a["w"]), ("previous_k4", a["idx4"], a["w4"])):
        sw = jobs.prepare_weights(idx, w, a["mats"].shape[1])
        res[name] = best(lambda: jobs.skin(a["pos"], a["nrm"], sw, None, a["mats"], out_pos=q_p, out_nrm=q_n),
                         ARGS["repeat"])
        if name == "previous":
            np.savez(ARGS["out"], q_p=q_p, q_n=q_n)
emit(res)
"""


def time_baseline(rev: str, job: str, repeat: int, **arrays: np.ndarray) -> Tuple[Dict[str, float], Dict[str, np.ndarray]]:
    """Best seconds of revision ``rev``'s ``job`` ("fused" or "skin") on these arrays, and
    its outputs (see :data:`_OLD_JOBS`)."""
    import tempfile

    import baseline
    with tempfile.TemporaryDirectory(prefix="meteor-bench-") as tmp:
        npz, out = str(Path(tmp) / "in.npz"), str(Path(tmp) / "out.npz")
        np.savez(npz, **arrays)
        t = baseline.run(rev, _OLD_JOBS, {"npz": npz, "out": out, "repeat": repeat, "job": job})
        return t, dict(np.load(out))
SKIN_POSES = 256
ROOT = Path(__file__).resolve().parents[1]
TARGETS = {"cli_startup_ms": ("<=", 250.0), "sample_fk_ms": ("<=", 3.0), "sample_fk_speedup": (">=", 20.0),
           "skin_mverts_per_s": (">=", 400.0), "skin_k4_mverts_per_s": (">=", 240.0),
           "sample_fk_fused_ms": ("<=", 0.18), "sample_fk_matrices_ms": ("<=", 0.3),
           "crowd_tick_weapon_ratio": ("<=", 1.1)}


# --------------------------------------------------------------------------------------
# inputs
# --------------------------------------------------------------------------------------
def _data_dir() -> Path:
    default = Path(__file__).resolve().parents[1] / ".." / "shared" / "meteor-data"
    return Path(os.environ.get("METEOR_DATA", default)).resolve()


def real_inputs() -> Optional[Dict[str, Any]]:
    """P0: skeleton parents, a bank of every p0.amb frame, the p0.skc mesh; None if unavailable."""
    try:
        from meteor_anim.model import load_character
        from meteor_anim.model.clip import frame_pose
        ch = load_character(_data_dir(), 0)
        amb = ch.sources.get(1)
        if amb is None or ch.mesh is None:
            return None
        sk = ch.skeleton
        rot, trans = frame_pose(sk, amb, np.arange(amb.num_frames))
        m = ch.mesh
        return {"data": "P0.bnc + p0.amb + p0.skc", "parents": np.asarray(sk.parents, np.int32),
                "rot": np.ascontiguousarray(rot, np.float32), "trans": np.ascontiguousarray(trans, np.float32),
                "inv_bind": sk.inverse_bind_matrices(), "positions": m.positions.astype(np.float32),
                "normals": m.normals.astype(np.float32), "joints": m.joints, "weights": m.weights}
    except Exception as e:  # any failure: fall back to synthetic data, and say why
        print(f"(real data unavailable: {type(e).__name__}: {e}; using synthetic arrays)", file=sys.stderr)
        return None


def synthetic_inputs(rng: np.random.Generator, nodes: int = 36, keys: int = 650, verts: int = 1290,
                     k: int = 4) -> Dict[str, Any]:
    """A random tree, a smooth random-walk bank, a random mesh with ``k`` influences per vertex."""
    parents = np.array([-1] + [int(rng.integers(max(0, i - 5), i)) for i in range(1, nodes)], np.int32)
    steps = quat.from_axis_angle(rng.normal(size=(keys, nodes, 3)), rng.normal(scale=0.05, size=(keys, nodes)))
    rot = np.empty((keys, nodes, 4))
    rot[0] = quat.normalize(rng.normal(size=(nodes, 4)))
    for i in range(1, keys):
        rot[i] = quat.normalize(quat.mul(rot[i - 1], steps[i]))
    trans = np.broadcast_to(rng.normal(scale=3, size=(nodes, 3)), (keys, nodes, 3)).copy()
    rest = jobs.local_to_model(parents, rot[0].astype(np.float32), trans[0].astype(np.float32), want_matrices=True)
    w = rng.random((verts, k)).astype(np.float32)
    nrm = rng.normal(size=(verts, 3)).astype(np.float32)
    return {"data": "synthetic", "parents": parents, "rot": rot.astype(np.float32), "trans": trans.astype(np.float32),
            "inv_bind": jobs.inverse_bind_matrices(rest.mat), "positions": rng.normal(scale=10, size=(verts, 3))
            .astype(np.float32), "normals": nrm / np.linalg.norm(nrm, axis=1, keepdims=True),
            "joints": rng.integers(0, nodes, (verts, k)).astype(np.int32), "weights": w / w.sum(1, keepdims=True)}


# --------------------------------------------------------------------------------------
# timing helpers
# --------------------------------------------------------------------------------------
# CPU time of this thread: the code under test is single-threaded, so on an idle machine
# this equals wall time, and on a busy one other processes do not inflate it
CLOCK = time.thread_time if hasattr(time, "thread_time") else time.perf_counter


def best_of(fn: Callable[[], Any], repeat: int, min_time: float = 0.0) -> Tuple[float, float]:
    """(best, median) time of ``fn`` in seconds over ``repeat`` runs (at least ``min_time`` in total)."""
    times = []
    start = CLOCK()
    while len(times) < repeat or CLOCK() - start < min_time:
        t0 = CLOCK()
        fn()
        times.append(CLOCK() - t0)
    return min(times), float(np.median(times))


def einsum_skin(pos, nrm, idx, w, mats):
    """The plain numpy way: blend matrices per vertex with einsum, then apply them."""
    blended = np.einsum("vk,cvkij->cvij", w, mats[:, idx, :3, :])
    p = np.einsum("cvij,vj->cvi", blended[..., :3], pos) + blended[..., 3]
    n = np.einsum("cvij,vj->cvi", blended[..., :3], nrm)
    return p, n / np.linalg.norm(n, axis=-1, keepdims=True)


# --------------------------------------------------------------------------------------
# the benchmark
# --------------------------------------------------------------------------------------
def run(repeat: int = 200, quick: bool = False, baseline_rev: Optional[str] = None) -> Dict[str, Any]:
    rng = np.random.default_rng(1234)
    inp = real_inputs() or synthetic_inputs(rng)
    parents, rot, trans = inp["parents"], inp["rot"], inp["trans"]
    k, n = rot.shape[:2]
    c = CHARACTERS
    ka = rng.integers(0, k - 1, c)
    kb = ka + 1
    alpha = rng.random(c).astype(np.float32)
    lr, lt = np.empty((c, n, 4), np.float32), np.empty((c, n, 3), np.float32)
    wr, wp = np.empty((c, n, 4), np.float32), np.empty((c, n, 3), np.float32)
    fr, fp = np.empty((c, n, 4), np.float32), np.empty((c, n, 3), np.float32)

    def tick() -> None:
        jobs.sample(rot, trans, ka, kb, alpha, out_rot=lr, out_trans=lt)
        jobs.local_to_model(parents, lr, lt, out_rot=wr, out_pos=wp)

    def fused_tick() -> None:  # the same tick as one job (local poses stay inside the kernel)
        jobs.sample_to_model(parents, rot, trans, ka, kb, alpha, out_rot=fr, out_pos=fp)

    fm, sm4 = np.empty((c, n, 4, 4), np.float32), np.empty((c, n, 4, 4), np.float32)

    def fused_mat_tick() -> None:  # the fused tick producing 4x4 model matrices too
        jobs.sample_to_model(parents, rot, trans, ka, kb, alpha, out_rot=fr, out_pos=fp, out_mat=fm)

    def separate_mat_tick() -> None:  # the baseline: separate jobs, matrices from local_to_model
        jobs.sample(rot, trans, ka, kb, alpha, out_rot=lr, out_trans=lt)
        jobs.local_to_model(parents, lr, lt, out_rot=wr, out_pos=wp, out_mat=sm4)

    ka_l, kb_l, al_l = ka.tolist(), kb.tolist(), alpha.tolist()

    def single_path(lo: int = 0, hi: int = c) -> None:  # the same work, one character per call
        for i in range(lo, hi):
            r1, t1 = jobs.sample(rot, trans, ka_l[i], kb_l[i], al_l[i])
            jobs.local_to_model(parents, r1, t1)

    out: Dict[str, Any] = {"data": inp["data"], "backend": jobs.get_backend(), "clock": CLOCK.__name__,
                           "numba_threads": int(os.environ["NUMBA_NUM_THREADS"]),
                           "characters": c, "nodes": int(n), "bank_keys": int(k)}
    tick()
    fused_tick()
    single_path()                                     # warm-up: compile, fill scratch
    out["fused_max_abs_diff"] = float(max(np.abs(fr - wr).max(), np.abs(fp - wp).max()))
    out["sample_ms"] = best_of(lambda: jobs.sample(rot, trans, ka, kb, alpha, out_rot=lr, out_trans=lt),
                               repeat)[0] * 1e3
    out["fk_ms"] = best_of(lambda: jobs.local_to_model(parents, lr, lt, out_rot=wr, out_pos=wp), repeat)[0] * 1e3
    best, med = best_of(tick, repeat)
    out["sample_fk_ms"] = best * 1e3
    out["sample_fk_median_ms"] = med * 1e3
    best_fused, med_fused = best_of(fused_tick, repeat)
    out["sample_fk_fused_ms"] = best_fused * 1e3
    out["sample_fk_fused_median_ms"] = med_fused * 1e3
    # the job before issue 16, from its revision, on the same arrays (a child process)
    fused_rev = baseline_rev or FUSED_BASELINE
    old_t, old_out = time_baseline(fused_rev, "fused", repeat, parents=parents, rot=rot, trans=trans, ka=ka, kb=kb,
                                   alpha=alpha, fr=fr, fp=fp, fm=fm)
    out["fused_baseline"] = fused_rev
    out["fused_previous_max_abs_diff"] = float(max(np.abs(old_out["fr"] - wr).max(), np.abs(old_out["fp"] - wp).max()))
    out["sample_fk_fused_previous_ms"] = old_t["fused"] * 1e3
    out["sample_fk_fused_vs_previous"] = out["sample_fk_fused_previous_ms"] / out["sample_fk_fused_ms"]
    fused_mat_tick()
    separate_mat_tick()
    out["matrices_max_abs_diff"] = float(np.abs(fm - sm4).max())
    mt: Dict[str, list] = {}
    for _ in range(max(5, repeat // 4)):       # interleaved with its baseline
        mt.setdefault("fused", []).append(best_of(fused_mat_tick, 1)[0])
        mt.setdefault("separate", []).append(best_of(separate_mat_tick, 1)[0])
    out["sample_fk_matrices_ms"] = min(mt["fused"]) * 1e3
    out["sample_fk_matrices_separate_ms"] = min(mt["separate"]) * 1e3
    out["sample_fk_matrices_vs_separate"] = min(mt["separate"]) / min(mt["fused"])
    out["sample_fk_matrices_previous_ms"] = old_t["matrices"] * 1e3
    out["sample_fk_matrices_vs_previous"] = out["sample_fk_matrices_previous_ms"] / out["sample_fk_matrices_ms"]
    # the single path in 10 slices of 100 characters, each timed like the tick (best of
    # several runs), so both sides of the ratio are measured the same way
    step = c // 10
    t_single = sum(best_of(lambda lo=lo: single_path(lo, min(c, lo + step)), 3 if quick else 15)[0]
                   for lo in range(0, c, step))
    out["single_path_ms"] = t_single * 1e3
    out["single_path_us_per_character"] = t_single / c * 1e6
    out["sample_fk_speedup_separate"] = t_single / best
    out["sample_fk_speedup_fused"] = t_single / best_fused
    # the batched tick a caller would use is the faster one; the single path is the same
    out["sample_fk_speedup_of"] = "fused" if best_fused < best else "separate"
    out["sample_fk_speedup"] = t_single / min(best, best_fused)

    # allocations of one warm tick (only small Python objects: no array is created)
    tracemalloc.start()
    try:
        tick()
        tracemalloc.reset_peak()
        before = tracemalloc.get_traced_memory()[0]
        tick()
        out["tick_alloc_bytes"] = tracemalloc.get_traced_memory()[1] - before
        fused_tick()
        tracemalloc.reset_peak()
        before = tracemalloc.get_traced_memory()[0]
        fused_tick()
        out["fused_tick_alloc_bytes"] = tracemalloc.get_traced_memory()[1] - before
    finally:
        tracemalloc.stop()

    if "numpy" in jobs.available_backends() and jobs.get_backend() != "numpy":
        with jobs.use_backend("numpy"):
            tick()
            out["numpy_backend_sample_fk_ms"] = best_of(tick, 5)[0] * 1e3
            fused_tick()
            out["numpy_backend_sample_fk_fused_ms"] = best_of(fused_tick, 5)[0] * 1e3

    # skinning: 256 sampled poses of the real skeleton
    s = SKIN_POSES
    pa = rng.integers(0, k - 1, s)
    r_s, t_s = jobs.sample(rot, trans, pa, pa + 1, rng.random(s).astype(np.float32))
    world = jobs.local_to_model(parents, r_s, t_s, want_matrices=True)
    mats = jobs.skinning_matrices(world.mat, inp["inv_bind"])
    pos, nrm, idx, w = inp["positions"], inp["normals"], inp["joints"], inp["weights"]
    v = pos.shape[0]
    o_p, o_n = np.empty((s, v, 3), np.float32), np.empty((s, v, 3), np.float32)
    q_p, q_n = np.empty((s, v, 3), np.float32), np.empty((s, v, 3), np.float32)
    sw = jobs.prepare_weights(idx, w, mats.shape[1])   # once, as the mesh does when it is built
    # the same mesh size with 4 influences everywhere
    syn = synthetic_inputs(np.random.default_rng(5), nodes=n, keys=2, verts=v, k=4)
    sw4 = jobs.prepare_weights(syn["joints"], syn["weights"], mats.shape[1])
    # the same mesh size with 1, 2 or 3 influences everywhere: the rate of each group
    swk = {kk: jobs.prepare_weights(syn["joints"][:, :kk], syn["weights"][:, :kk], mats.shape[1]) for kk in (1, 2, 3)}
    cases: Dict[str, Callable[[], Any]] = {
        "skin": lambda: jobs.skin(pos, nrm, sw, None, mats, out_pos=o_p, out_nrm=o_n),
        "skin_k4": lambda: jobs.skin(pos, nrm, sw4, None, mats, out_pos=o_p, out_nrm=o_n),
        "skin_pos": lambda: jobs.skin(pos, None, sw, None, mats, out_pos=o_p),
        "skin_raw": lambda: jobs.skin(pos, nrm, idx, w, mats, out_pos=o_p, out_nrm=o_n),
        # the floor of the output writes alone: 2 x (C,V,3) float32 filled, nothing computed
        "write": lambda: (o_p.fill(0), o_n.fill(0)),
    }
    for kk, swx in swk.items():
        cases[f"skin_k{kk}"] = lambda swx=swx: jobs.skin(pos, nrm, swx, None, mats, out_pos=o_p, out_nrm=o_n)
    for fn in cases.values():
        fn()
    old_skin: Dict[str, float] = {}
    if jobs.get_backend() == "numba":   # the job before issue 16, from its revision, same inputs
        skin_rev = baseline_rev or SKIN_BASELINE
        old_skin, old_o = time_baseline(skin_rev, "skin", max(10, repeat // 4), pos=pos, nrm=nrm, idx=idx, w=w,
                                        idx4=syn["joints"], w4=syn["weights"], mats=mats, o_p=o_p, o_n=o_n)
        cases["skin"]()
        out["skin_baseline"] = skin_rev
        out["skin_max_abs_diff_vs_previous"] = float(max(np.abs(o_p - old_o["q_p"]).max(),
                                                         np.abs(o_n - old_o["q_n"]).max()))
    times: Dict[str, list] = {}
    # interleaved, so load drifts hit every case alike; many rounds, because the output
    # writes (7.9 MB a call) follow the memory bus, which other processes load in bursts
    for _ in range(max(10, repeat // 4)):
        for name, fn in cases.items():
            times.setdefault(name, []).append(best_of(fn, 1)[0])
    t = {name: min(ts) for name, ts in times.items()}
    t.update(old_skin)
    if "numpy" in jobs.available_backends() and jobs.get_backend() != "numpy":
        with jobs.use_backend("numpy"):                 # the package's own fallback, same inputs
            t["numpy"] = best_of(lambda: jobs.skin(pos, nrm, sw, None, mats, out_pos=q_p, out_nrm=q_n),
                                 1 if quick else 3)[0]
    cases["skin"]()
    if "numpy" in t:
        out["skin_max_abs_diff_vs_numpy"] = float(max(np.abs(o_p - q_p).max(), np.abs(o_n - q_n).max()))
    e_p, e_n = einsum_skin(pos, nrm, idx, w, mats)
    t_einsum = best_of(lambda: einsum_skin(pos, nrm, idx, w, mats), 1 if quick else 2)[0]
    out["skin_poses"] = s
    out["skin_vertices"] = int(v)
    out["skin_influences"] = int(idx.shape[1])
    out["skin_influence_groups"] = np.bincount((sw.weights > 0).sum(axis=1))[1:].tolist()   # vertices with 1, 2, ... influences
    out["skin_ms"] = t["skin"] * 1e3
    out["skin_mverts_per_s"] = s * v / t["skin"] / 1e6
    out["skin_positions_only_mverts_per_s"] = s * v / t["skin_pos"] / 1e6
    out["skin_raw_weights_mverts_per_s"] = s * v / t["skin_raw"] / 1e6
    out["skin_k4_mverts_per_s"] = s * v / t["skin_k4"] / 1e6
    out["skin_group_mverts_per_s"] = {str(kk): s * v / t[f"skin_k{kk}"] / 1e6 for kk in (1, 2, 3, 4)}
    out["skin_output_write_ms"] = t["write"] * 1e3
    tracemalloc.start()                     # a warm call with out= arrays allocates no array
    try:
        cases["skin"]()
        tracemalloc.reset_peak()
        before = tracemalloc.get_traced_memory()[0]
        cases["skin"]()
        out["skin_alloc_bytes"] = tracemalloc.get_traced_memory()[1] - before
    finally:
        tracemalloc.stop()
    out["skin_layout"] = ("SIMD over 16 poses; output tiles of 16 consecutive vertices grouped by influence "
                          "count; 16x16 register transpose, vector stores, next tile prefetched")
    if "numpy" in t:
        out["skin_numpy_backend_ms"] = t["numpy"] * 1e3
        out["skin_vs_numpy"] = t["numpy"] / t["skin"]
    if "previous" in t:
        out["skin_previous_mverts_per_s"] = s * v / t["previous"] / 1e6
        out["skin_k4_previous_mverts_per_s"] = s * v / t["previous_k4"] / 1e6
        out["skin_vs_previous"] = t["previous"] / t["skin"]
        out["skin_k4_vs_previous"] = t["previous_k4"] / t["skin_k4"]
    out["einsum_skin_ms"] = t_einsum * 1e3
    out["skin_vs_einsum"] = t_einsum / t["skin"]
    out["skin_max_abs_diff_vs_einsum"] = float(max(np.abs(o_p - e_p).max(), np.abs(o_n - e_n).max()))

    out.update(crowd_weapon(max(10, repeat // 4)))
    out.update(startup(3 if quick else 7, cold=not quick))
    from bench_formats import parse_rates     # pos/skc_parse_mb_per_s, *_previous_*, *_vs_previous
    parse = parse_rates(5 if quick else 15, *([baseline_rev] if baseline_rev else []))
    parse_met = parse.pop("parse_targets_met")
    out.update(parse)
    out["targets_met"] = {key: (out[key] <= lim if op == "<=" else out[key] >= lim)
                          for key, (op, lim) in TARGETS.items() if key in out}
    out["targets_met"].update(parse_met)
    return out


def crowd_weapon(rounds: int) -> Dict[str, Any]:
    """Issue 23: the Crowd tick of 1,000 generated sample characters with and without a
    weapon (its holders' model matrices and trail points computed in every tick), timed
    interleaved; ``crowd_tick_weapon_ratio`` = with / without (goal <= 1.1)."""
    import tempfile
    from meteor_anim.model import load_character
    from meteor_anim.model.weapon import load_weapon
    from meteor_anim.play import Crowd
    from meteor_anim.synthetic import SAMPLE_WEAPON, make_sample_folder
    with tempfile.TemporaryDirectory() as tmp:
        folder = make_sample_folder(tmp)
        ch = load_character(folder, 0)
        weapon = load_weapon(folder, SAMPLE_WEAPON)
    crowds = {"bare": Crowd(ch, CHARACTERS), "weapon": Crowd(ch, CHARACTERS)}
    crowds["weapon"].set_weapon(weapon)
    for cr in crowds.values():
        cr.play(295)
        for _ in range(3):
            cr.update(1 / 60)
    times: Dict[str, list] = {}
    for _ in range(rounds):
        for name, cr in crowds.items():
            times.setdefault(name, []).append(best_of(lambda cr=cr: cr.update(1 / 60), 1)[0])
    bare, armed = min(times["bare"]), min(times["weapon"])
    return {"crowd_tick_ms": bare * 1e3, "crowd_tick_weapon_ms": armed * 1e3,
            "crowd_tick_weapon_ratio": armed / bare}


# --------------------------------------------------------------------------------------
# start-up: fresh interpreters
# --------------------------------------------------------------------------------------
_FIRST_CALL = """
import numpy as np
from meteor_anim.runtime import jobs
{load}
p = np.array([-1, 0, 1], np.int32); r = np.tile(np.float32([1, 0, 0, 0]), (2, 3, 1)); t = np.zeros((2, 3, 3), np.float32)
k = np.zeros(16, np.int64); a = np.zeros(16, np.float32)
jobs.sample_to_model(p, r, t, k, k, a)
w = jobs.local_to_model(p, r, t, want_matrices=True)
jobs.skin(np.zeros((4, 3)), np.ones((4, 3)), np.zeros((4, 1), int), np.ones((4, 1)), w.mat)
"""


def child_cpu_s(args: list, env: Optional[Dict[str, str]] = None) -> float:
    """User + system CPU seconds of one child process (unaffected by other processes' load)."""
    import resource
    import subprocess
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL, env={**os.environ, **(env or {})}, cwd=ROOT)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def startup(repeat: int, cold: bool) -> Dict[str, Any]:
    """Start-up costs, each the best of ``repeat`` fresh interpreters, interleaved."""
    env = {"PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    env.pop("METEOR_ANIM_BACKEND", None)
    pos = _data_dir() / "characters" / "P0.pos"
    out: Dict[str, Any] = {}
    py = sys.executable
    runs: Dict[str, list] = {}
    cases: Dict[str, Tuple[list, Dict[str, str]]] = {
        "python_numpy_ms": ([py, "-c", "import numpy"], env),
        "numba_import_ms": ([py, "-c", "from meteor_anim.runtime import jobs; jobs.load_kernels()"], env),
        "first_call_cached_ms": ([py, "-c", _FIRST_CALL.format(load="jobs.set_backend('numba')")], env),
    }
    if pos.exists():
        cases["cli_startup_ms"] = ([py, "-m", "meteor_anim", "info", str(pos)], env)
        # the baseline: how `info` started before start-up was made lazy -- numba, its
        # kernels and the model/player/outputs packages all imported up front
        eager = ("import meteor_anim.model.character, meteor_anim.play.crowd, meteor_anim.outputs.prepare; "
                 "from meteor_anim.runtime import jobs; jobs.load_kernels(); "
                 "from meteor_anim.cli.main import main; main(['info', %r])" % str(pos))
        cases["cli_startup_eager_ms"] = ([py, "-c", eager], env)
    for name, (args, e) in cases.items():   # warm the caches (numba's, the OS's) once
        child_cpu_s(args, e)
    for _ in range(repeat):                 # interleaved, so load drifts hit every case alike
        for name, (args, e) in cases.items():
            runs.setdefault(name, []).append(child_cpu_s(args, e))
    for name, times in runs.items():
        out[name] = min(times) * 1e3
    if "cli_startup_ms" in out:
        out["cli_startup_speedup"] = out["cli_startup_eager_ms"] / out["cli_startup_ms"]
    if cold:
        import tempfile
        with tempfile.TemporaryDirectory() as d:
            out["first_call_cold_ms"] = child_cpu_s(
                [py, "-c", _FIRST_CALL.format(load="jobs.set_backend('numba')")], {**env, "NUMBA_CACHE_DIR": d}) * 1e3
    return out


def table(r: Dict[str, Any]) -> str:
    rows = [
        ("data", r["data"], ""), ("backend", f"{r['backend']} ({r['numba_threads']} thread)", ""),
        ("sample + local_to_model, 1000 x 36", f"{r['sample_fk_ms']:.3f} ms", "<= 3 ms"),
        ("  sample / local_to_model", f"{r['sample_ms']:.3f} / {r['fk_ms']:.3f} ms", ""),
        ("  fused sample_to_model", f"{r['sample_fk_fused_ms']:.3f} ms "
         f"({r['sample_fk_fused_vs_previous']:.2f}x the previous "
         f"kernel's {r['sample_fk_fused_previous_ms']:.3f})", "<= 0.18 ms"),
        ("  fused, with 4x4 matrices", f"{r['sample_fk_matrices_ms']:.3f} ms "
         f"({r['sample_fk_matrices_vs_separate']:.2f}x separate jobs, "
         f"{r['sample_fk_matrices_vs_previous']:.2f}x the previous kernel)", "<= 0.3 ms"),
        ("  single-character path x 1000", f"{r['single_path_ms']:.2f} ms", ""),
        ("  batched speedup (faster tick)", f"{r['sample_fk_speedup']:.1f}x ({r['sample_fk_speedup_of']})", ">= 20x"),
        ("    separate / fused", f"{r['sample_fk_speedup_separate']:.1f}x / {r['sample_fk_speedup_fused']:.1f}x", ""),
        ("  numpy backend", f"{r.get('numpy_backend_sample_fk_ms', float('nan')):.2f} ms", ""),
        ("  allocated per warm tick", f"{r['tick_alloc_bytes']} B (fused {r['fused_tick_alloc_bytes']} B)",
         "no arrays"),
        (f"skin {r['skin_vertices']} verts x {r['skin_poses']} poses (K={r['skin_influences']})",
         f"{r['skin_mverts_per_s']:.1f} M verts/s", ">= 400"),
        ("  positions only", f"{r['skin_positions_only_mverts_per_s']:.1f} M verts/s", ""),
        ("  same mesh, 4 influences", f"{r['skin_k4_mverts_per_s']:.1f} M verts/s", ">= 240"),
        ("  vs previous kernel (P0 / K=4)", f"{r.get('skin_vs_previous', float('nan')):.2f}x / "
         f"{r.get('skin_k4_vs_previous', float('nan')):.2f}x", ""),
        ("  vs np.einsum", f"{r['skin_vs_einsum']:.0f}x ({r['einsum_skin_ms']:.0f} ms)", ""),
        ("  vs the numpy backend", f"{r.get('skin_vs_numpy', float('nan')):.0f}x", ""),
        ("  1/2/3/4 influences everywhere", " / ".join(f"{x:.0f}" for x in r["skin_group_mverts_per_s"].values())
         + " M verts/s", ""),
        ("  only writing the outputs", f"{r['skin_output_write_ms']:.3f} ms (skin {r['skin_ms']:.3f} ms)", ""),
        ("Crowd tick, 1000 sample characters", f"{r['crowd_tick_ms']:.2f} ms; with a weapon "
         f"{r['crowd_tick_weapon_ms']:.2f} ms ({r['crowd_tick_weapon_ratio']:.3f}x)", "<= 1.1x"),
        ("cli info P0.pos (CPU)", f"{r.get('cli_startup_ms', float('nan')):.0f} ms", "<= 250 ms"),
        ("  all imported up front", f"{r.get('cli_startup_eager_ms', float('nan')):.0f} ms "
         f"({r.get('cli_startup_speedup', float('nan')):.1f}x)", ""),
        ("  numba + kernels import", f"{r['numba_import_ms']:.0f} ms (python + numpy {r['python_numpy_ms']:.0f})", ""),
        ("  first calls: cache / cold", f"{r['first_call_cached_ms']:.0f} / "
         f"{r.get('first_call_cold_ms', float('nan')):.0f} ms", ""),
    ]
    w = max(len(a) for a, _, _ in rows)
    return "\n".join(f"{a:<{w}}  {b:<24} {c}" for a, b, c in rows)


def main(argv: Optional[list] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    ap.add_argument("--repeat", type=int, default=200, help="timed runs per measurement (best is kept)")
    ap.add_argument("--quick", action="store_true", help="fewer repetitions (CI smoke run)")
    ap.add_argument("--baseline", metavar="REV", help="the revision to compare the fused job, skinning and the "
                    f"parsers with (default: {FUSED_BASELINE} for the fused job and parsers, {SKIN_BASELINE} for skin)")
    args = ap.parse_args(argv)
    r = run(repeat=20 if args.quick else args.repeat, quick=args.quick, baseline_rev=args.baseline)
    if args.json:
        print(json.dumps(r, sort_keys=True))
    else:
        print(table(r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
