"""Animate and skin a batch of characters on a synthetic 3-bone arm, end to end.

    python examples/skin_batch.py

Pipeline: a 2-key clip bank -> locate/sample (one play time per character) ->
local_to_model -> skinning_matrices -> skin, then the result converted to glTF space.
Everything is native space (Z up) until the last step.  Then the per-tick form: weights
prepared once (grouped by influence count) and the fused sample_to_model with matrices.
"""
from __future__ import annotations

import numpy as np

from meteor_anim import spaces
from meteor_anim.runtime import jobs, quat

# a 3-bone chain along +X, 10 units per bone: parents first
parents = np.array([-1, 0, 1], np.int32)
rest_rot = quat.identity(3)
rest_trans = np.array([[0, 0, 0], [10, 0, 0], [10, 0, 0]], np.float32)

# clip bank: key 0 = straight, key 1 = every joint bent 45 degrees about +Z
bend = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.pi / 4).astype(np.float32)
bank_rot = np.stack([rest_rot, np.broadcast_to(bend, (3, 4))]).astype(np.float32)   # (K=2, N=3, 4)
bank_trans = np.stack([rest_trans, rest_trans])                                     # (2, 3, 3)

# a mesh: 31 vertices along the arm, each skinned to its two nearest bones
x = np.linspace(0, 30, 31, dtype=np.float32)
positions = np.stack([x, np.full_like(x, 1.0), np.zeros_like(x)], axis=1)           # 1 unit off the bone line
normals = np.tile(np.array([0, 1, 0], np.float32), (len(x), 1))
bone = np.clip(x / 10, 0, 2.999)
lo = np.floor(bone).astype(np.int32)
frac = (bone - lo).astype(np.float32)
bone_indices = np.stack([lo, np.minimum(lo + 1, 2)], axis=1)
bone_weights = np.stack([1 - frac, frac], axis=1)

# bind pose -> inverse bind matrices
rest = jobs.local_to_model(parents, rest_rot, rest_trans, want_matrices=True)
inv_bind = jobs.inverse_bind_matrices(rest.mat)

# four characters at different times of a 1-second clip (keys at t = 0 and t = 1)
t = np.array([0.0, 0.25, 0.5, 1.0])
key_a, key_b, alpha = jobs.locate(np.array([0.0, 1.0]), t)
local_rot, local_trans = jobs.sample(bank_rot, bank_trans, key_a, key_b, alpha)
world = jobs.local_to_model(parents, local_rot, local_trans, want_matrices=True)
skin_mats = jobs.skinning_matrices(world.mat, inv_bind)
skinned, skinned_normals = jobs.skin(positions, normals, bone_indices, bone_weights, skin_mats)

for i, ti in enumerate(t):
    tip = world.pos[i, 2] + quat.rotate(world.rot[i, 2], np.array([10.0, 0, 0], np.float32))
    print(f"t={ti:4.2f}  joint angles {np.degrees(2 * np.arccos(np.clip(local_rot[i, :, 0], -1, 1))).round(1)}"
          f"  last vertex {skinned[i, -1].round(2)}  arm tip {tip.round(2)}")

# hand the last character to a Y-up, metre-based consumer
p_gltf, n_gltf, _ = spaces.convert_mesh(skinned[-1], skinned_normals[-1], None, "native", "gltf")
print("glTF (Y up, metres): last vertex", p_gltf[-1].round(3), " normal", n_gltf[-1].round(3))
assert np.allclose(skinned[0], positions, atol=1e-5)         # t = 0 is the bind pose

# the per-tick form: weights normalised and vertices grouped by influence count once, in
# tiles of 16 consecutive vertices (the compiled kernel writes each tile with vector stores)
# (a model Mesh does this when it is built: mesh.influences), and the fused job giving
# the model matrices directly; same results as above
influences = jobs.prepare_weights(bone_indices, bone_weights, len(parents))
print("vertices per influence count:", np.bincount((influences.weights > 0).sum(axis=1))[1:].tolist())
fused = jobs.sample_to_model(parents, bank_rot, bank_trans, key_a, key_b, alpha, want_matrices=True)
again, _ = jobs.skin(positions, None, influences, None, jobs.skinning_matrices(fused.mat, inv_bind))
assert np.allclose(again, skinned, atol=1e-5)
print("numba loaded in this process:", jobs.kernels_loaded(), "(small work runs on numpy until it pays)")
