"""Batched animation jobs (sample, blend, local_to_model, sample_to_model, skin) and quaternion math.

Everything here works on flat float32 arrays with a leading character axis; see
:mod:`meteor_anim.runtime.jobs` for the pipeline and ``docs/runtime.md`` for shapes,
conventions and measured speeds.
"""
from __future__ import annotations

from . import quat
from .jobs import (JobError, ModelPose, available_backends, blend, get_backend, inverse_bind_matrices,
                   local_to_model, locate, sample, sample_to_model, set_backend, skin, skinning_matrices, use_backend)

__all__ = ["quat", "JobError", "ModelPose", "sample", "locate", "blend", "local_to_model", "sample_to_model", "skin",
           "skinning_matrices", "inverse_bind_matrices", "get_backend", "set_backend", "use_backend",
           "available_backends"]
