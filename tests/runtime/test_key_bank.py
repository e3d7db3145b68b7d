"""The packed key bank: the fused job gives the same bits from it as from the plain arrays."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from meteor_anim.runtime import jobs, quat
from meteor_anim.runtime.jobs import JobError

BACKENDS = jobs.available_backends()


def _bank(rng: np.random.Generator, k: int, n: int):
    rot = quat.normalize(rng.normal(size=(k, n, 4))).astype(np.float32)
    rot[rng.random((k, n)) < 0.3] *= -1                       # keys in both hemispheres
    trans = rng.normal(scale=30, size=(k, n, 3)).astype(np.float32)
    parents = np.array([-1] + [int(rng.integers(-1 if rng.random() < 0.1 else 0, i)) for i in range(1, n)], np.int32)
    return parents, rot, trans


def test_prepare_bank_packs_rows_and_keeps_read_only_copies():
    rng = np.random.default_rng(0)
    _, rot, trans = _bank(rng, 6, 5)
    kb = jobs.prepare_bank(rot, trans)
    assert kb.packed.shape == (6, 5, 8) and kb.num_keys == 6 and kb.num_nodes == 5
    assert np.array_equal(kb.packed[..., :4], rot) and np.array_equal(kb.packed[..., 4:7], trans)
    assert not kb.packed[..., 7].any()
    rot[0, 0, 0] = 9.0                                         # the caller's arrays stay the caller's
    assert kb.rotations[0, 0, 0] != 9.0
    for a in kb:
        assert not a.flags.writeable and a.flags.c_contiguous
    with pytest.raises(JobError, match="translations"):
        jobs.prepare_bank(rot, trans[:, :2])
    with pytest.raises(JobError, match="float32"):
        jobs.prepare_bank(rot.astype(np.float64), trans)


@settings(max_examples=25, deadline=None)
@given(st.sampled_from(BACKENDS), st.integers(1, 70), st.integers(1, 40), st.booleans(), st.booleans(),
       st.integers(0, 2**32 - 1))
def test_fused_job_same_bits_from_packed_and_plain_banks(backend, c, n, roots, strided, seed):
    """Every output (world pose, local pose, matrices), strided outputs, partial blocks."""
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 12))
    parents, rot, trans = _bank(rng, k, n)
    ka, kb = rng.integers(0, k, c), rng.integers(0, k, c)
    al = rng.random(c).astype(np.float32)
    al[: c // 3] = rng.choice([0.0, 0.5, 1.0], c // 3)
    rr = quat.normalize(rng.normal(size=(c, 4))).astype(np.float32) if roots else None
    rt = rng.normal(size=(c, 3)).astype(np.float32) if roots else None
    bank = jobs.prepare_bank(rot, trans)

    def outs():
        if not strided:
            return {}
        big = {"out_rot": np.full((c, n, 8), np.nan, np.float32), "out_pos": np.full((c, n, 6), np.nan, np.float32),
               "out_local_rot": np.full((c, n, 8), np.nan, np.float32),
               "out_local_trans": np.full((c, n, 6), np.nan, np.float32),
               "out_mat": np.full((c, n, 4, 8), np.nan, np.float32)}
        return {"out_rot": big["out_rot"][..., ::2], "out_pos": big["out_pos"][..., ::2],
                "out_local_rot": big["out_local_rot"][..., ::2], "out_local_trans": big["out_local_trans"][..., ::2],
                "out_mat": big["out_mat"][..., ::2]}

    with jobs.use_backend(backend):
        o1, o2 = outs(), outs()
        lr1, lt1 = (o1.get("out_local_rot", np.empty((c, n, 4), np.float32)),
                    o1.get("out_local_trans", np.empty((c, n, 3), np.float32)))
        lr2, lt2 = (o2.get("out_local_rot", np.empty((c, n, 4), np.float32)),
                    o2.get("out_local_trans", np.empty((c, n, 3), np.float32)))
        kw = dict(root_rot=rr, root_trans=rt, want_matrices=True)
        plain = jobs.sample_to_model(parents, rot, trans, ka, kb, al, **kw, **{**o1, "out_local_rot": lr1,
                                                                               "out_local_trans": lt1})
        packed = jobs.sample_to_model(parents, bank, None, ka, kb, al, **kw, **{**o2, "out_local_rot": lr2,
                                                                                "out_local_trans": lt2})
        no_local = jobs.sample_to_model(parents, bank, None, ka, kb, al, root_rot=rr, root_trans=rt)
        ref_l = jobs.sample(rot, trans, ka, kb, al)
    for a, b in ((plain.rot, packed.rot), (plain.pos, packed.pos), (plain.mat, packed.mat), (lr1, lr2), (lt1, lt2),
                 (no_local.rot, packed.rot), (no_local.pos, packed.pos)):
        assert np.array_equal(a, b)
    assert np.isfinite(packed.mat).all() and np.isfinite(packed.pos).all()
    if backend == "numba" or c == 1:
        assert np.array_equal(lr2, ref_l[0]) or np.abs(lr2 - ref_l[0]).max() <= 3e-7
    if strided:                                                  # the views were written, not replaced
        assert packed.rot is o2["out_rot"] and np.isfinite(o2["out_rot"]).all()


def test_key_bank_is_checked():
    rng = np.random.default_rng(3)
    parents, rot, trans = _bank(rng, 4, 6)
    bank = jobs.prepare_bank(rot, trans)
    with pytest.raises(JobError, match="translations must be None"):
        jobs.sample_to_model(parents, bank, trans, [0], [1], [0.5])
    with pytest.raises(JobError, match="key"):
        jobs.sample_to_model(parents, bank, None, [0], [4], [0.5])
    with pytest.raises(JobError, match="parents"):
        jobs.sample_to_model(parents[:5], bank, None, [0], [1], [0.5])
