"""The skeleton the runtime animates: bones and dummies in parents-first order.

The ``.bnc`` file lists bones before dummies, and a bone's parent may be a dummy that
comes later (P0's root bone ``b`` hangs from ``d_base``), so file order cannot be used
by a single forward pass.  :class:`Skeleton` reorders the nodes depth-first so every
parent precedes its children, and keeps the mapping back to file order, which is what
``.skc`` weights and ``.amb`` records index.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

from ..formats.bnc import BncFile
from ..errors import FormatError
from ..runtime.local_to_model import local_to_model
from ..runtime.skin import inverse_bind_matrices

BONE = "bone"
DUMMY = "dummy"

#: name of the dummy that carries root motion in every character
ROOT_MOTION_NODE = "d_base"


@dataclass(eq=False)
class Skeleton:
    """Bones and dummies, ordered so that ``parents[i] < i`` (``-1`` for a root).

    ``file_index[i]`` is node ``i``'s position in the ``.bnc`` (bones ``0..B-1`` then
    dummies ``B..B+D-1``); ``bone_nodes[b]`` and ``dummy_nodes[d]`` go the other way.
    """

    names: List[str]
    kinds: List[str]
    parents: np.ndarray            # (N,) int32
    rest_rotations: np.ndarray     # (N,4) float32, local, w x y z
    rest_translations: np.ndarray  # (N,3) float32, local
    file_index: np.ndarray         # (N,) int32
    bone_nodes: np.ndarray         # (B,) int32: file bone index -> node index
    dummy_nodes: np.ndarray        # (D,) int32: file dummy index -> node index
    _bind_world: Optional[np.ndarray] = field(default=None, repr=False)

    # construction -------------------------------------------------------------
    @classmethod
    def from_bnc(cls, bnc: BncFile) -> "Skeleton":
        """Order the file's nodes depth-first (siblings in file order) from their roots."""
        n = bnc.num_nodes
        file_parents = np.asarray(bnc.parents, dtype=np.int64)
        children: List[List[int]] = [[] for _ in range(n)]
        roots: List[int] = []
        for i, p in enumerate(file_parents):
            (roots if p < 0 else children[int(p)]).append(i)
        order: List[int] = []
        stack = list(reversed(roots))
        while stack:  # iterative: a deep chain cannot exhaust recursion
            i = stack.pop()
            order.append(i)
            stack.extend(reversed(children[i]))
        if len(order) != n:  # the reader rejects cycles; keep the model honest anyway
            raise FormatError("parent references form a cycle", getattr(bnc, "path", None))
        file_index = np.asarray(order, dtype=np.int32)
        node_of_file = np.empty(n, dtype=np.int32)
        node_of_file[file_index] = np.arange(n, dtype=np.int32)
        parents = np.where(file_parents[file_index] < 0, -1,
                           node_of_file[np.maximum(file_parents[file_index], 0)]).astype(np.int32)
        names = [bnc.names[i] for i in order]
        kinds = [BONE if i < bnc.num_bones else DUMMY for i in order]
        rot = np.asarray(bnc.rotations, dtype=np.float64)[file_index]
        norms = np.linalg.norm(rot, axis=1, keepdims=True)
        rot = np.where(norms > 0, rot / np.where(norms > 0, norms, 1), np.array([1.0, 0, 0, 0]))
        return cls(
            names=names, kinds=kinds, parents=parents,
            rest_rotations=rot.astype(np.float32),
            rest_translations=np.asarray(bnc.translations, dtype=np.float32)[file_index],
            file_index=file_index,
            bone_nodes=node_of_file[: bnc.num_bones].copy(),
            dummy_nodes=node_of_file[bnc.num_bones:].copy(),
        )

    # sizes and lookups ------------------------------------------------------------
    @property
    def num_nodes(self) -> int:
        return len(self.names)

    @property
    def num_bones(self) -> int:
        return len(self.bone_nodes)

    @property
    def num_dummies(self) -> int:
        return len(self.dummy_nodes)

    def index(self, name: str) -> int:
        """Node index of ``name``; also accepts the spaced form used in ``.pos`` bone lists."""
        lut = self._lut()
        key = name if name in lut else name.replace(" ", "_")
        try:
            return lut[key]
        except KeyError:
            raise KeyError(f"no bone or dummy named {name!r}") from None

    def _lut(self) -> Dict[str, int]:
        lut = getattr(self, "_name_lut", None)
        if lut is None:
            lut = {nm: i for i, nm in enumerate(self.names)}
            object.__setattr__(self, "_name_lut", lut)
        return lut

    @property
    def root_motion_node(self) -> Optional[int]:
        """Node index of ``d_base`` (root-motion carrier), or None if the file has none."""
        return self._lut().get(ROOT_MOTION_NODE)

    # bind pose --------------------------------------------------------------------
    def bind_world_matrices(self) -> np.ndarray:
        """(N,4,4) float32 model-space matrices of the rest (T-) pose, computed once."""
        if self._bind_world is None:
            _, _, mats = local_to_model(self.parents, self.rest_rotations[None], self.rest_translations[None],
                                        want_matrices=True)
            assert mats is not None    # want_matrices=True
            self._bind_world = np.ascontiguousarray(mats[0], dtype=np.float32)
        return self._bind_world

    def inverse_bind_matrices(self) -> np.ndarray:
        """(N,4,4) float32 inverses of :meth:`bind_world_matrices` (for skinning and glTF)."""
        inv = getattr(self, "_inv_bind", None)
        if inv is None:
            inv = inverse_bind_matrices(self.bind_world_matrices())
            object.__setattr__(self, "_inv_bind", inv)
        return inv
