"""Batched animation jobs over flat float32 arrays (after ozz-animation's job model).

Pipeline for one tick, C characters, N nodes (parents first: ``parents[i] < i``)::

    clip bank (K,N,4)/(K,N,3) --sample--> local poses (C,N,4)/(C,N,3)
        [L layers of local poses --blend--> local pose]
    local pose --local_to_model--> world rot (C,N,4), pos (C,N,3), [mat (C,N,4,4)]
    (no blend layers: clip bank --sample_to_model--> world rot, pos, in one fused job)
    world mats[bones] @ inverse bind --skinning_matrices--> (C,B,4,4) --skin--> (C,V,3)

Every job is a plain function that checks shapes, dtypes and value ranges of its
inputs and nothing else, raising :class:`JobError`.  Each accepts preallocated
``out_*`` arrays, so a steady-state tick can run without allocating; and each works on
a single character too: drop the leading C axis from every per-character argument
(scalar key indices / alpha) and the results lose it as well.

Two backends compute the same results: ``"numba"`` (compiled kernels in
:mod:`._kernels`, the default when numba is importable) and ``"numpy"`` (pure numpy,
used automatically otherwise; force it with ``METEOR_ANIM_BACKEND=numpy`` or
:func:`use_backend`).

Each job lives in a module of its own (:mod:`.sample`, :mod:`.locate`, :mod:`.blend`,
:mod:`.local_to_model`, :mod:`.sample_to_model`, :mod:`.skin`), with the shared input
checks in :mod:`._checks` and the backend choice in :mod:`._backend`; this module
gathers them under the name they have always had.
"""
from __future__ import annotations

from ._backend import available_backends, get_backend, kernels_loaded, load_kernels, set_backend, use_backend
from ._checks import JobError
from .blend import blend
from .local_to_model import ModelPose, local_to_model
from .locate import locate
from .sample import sample
from .sample_to_model import sample_to_model
from .skin import SkinWeights, inverse_bind_matrices, prepare_weights, skin, skinning_matrices

__all__ = ["JobError", "ModelPose", "sample", "locate", "blend", "local_to_model", "sample_to_model", "skin",
           "skinning_matrices", "inverse_bind_matrices", "get_backend", "set_backend", "use_backend",
           "available_backends", "kernels_loaded", "load_kernels", "SkinWeights", "prepare_weights"]
