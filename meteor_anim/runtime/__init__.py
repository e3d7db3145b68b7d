"""Batched animation jobs (sample, blend, local_to_model, sample_to_model, skin) and quaternion math.

Everything here works on flat float32 arrays with a leading character axis; see
:mod:`meteor_anim.runtime.jobs` for the pipeline (one module per job) and ``docs/runtime.md`` for shapes,
conventions and measured speeds.
"""
from __future__ import annotations

from . import quat
from ._backend import available_backends, get_backend, kernels_loaded, load_kernels, set_backend, use_backend
from ._checks import JobError
from .blend import blend
from .local_to_model import ModelPose, local_to_model
from .locate import locate
from .sample import sample
from .sample_to_model import sample_to_model
from .skin import SkinWeights, inverse_bind_matrices, prepare_weights, skin, skinning_matrices

__all__ = ["quat", "JobError", "ModelPose", "sample", "locate", "blend", "local_to_model", "sample_to_model", "skin",
           "skinning_matrices", "inverse_bind_matrices", "get_backend", "set_backend", "use_backend",
           "available_backends", "kernels_loaded", "load_kernels", "SkinWeights", "prepare_weights"]
