"""A key bank packed once for the fused ``sample_to_model`` job: each key's node in one row.

The plain bank is two arrays, rotations (K,N,4) and translations (K,N,3); the fused kernel
reads, for every character, node and key, one rotation and one translation -- two short
loads from two places.  :func:`prepare_bank` packs them into (K,N,8) float32 rows
(rotation, translation, one pad float): 32 contiguous bytes per lane, node and key, which
the kernel moves into its SIMD lanes with one vector load each.  Packing costs a pass
over the bank, so it is done once, when the bank is built (as ozz-animation builds its
runtime animation once), not per tick.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._checks import F32, _bank_inputs

__all__ = ["KeyBank", "prepare_bank"]


class KeyBank(NamedTuple):
    """A checked key bank in both layouts (see the module docstring).

    ``rotations`` (K,N,4) / ``translations`` (K,N,3) are the C-contiguous float32 arrays
    (the numpy path and the other jobs use them); ``packed`` (K,N,8) the fused kernel's
    rows.  Pass a KeyBank as ``rotations`` (and ``translations=None``) to
    :func:`~meteor_anim.runtime.sample_to_model.sample_to_model`."""

    rotations: np.ndarray
    translations: np.ndarray
    packed: np.ndarray

    @property
    def num_keys(self) -> int:
        return int(self.rotations.shape[0])

    @property
    def num_nodes(self) -> int:
        return int(self.rotations.shape[1])


def prepare_bank(rotations: np.ndarray, translations: np.ndarray) -> KeyBank:
    """Check a (K,N,4)/(K,N,3) float32 bank once and pack it for the fused job.

    The KeyBank holds read-only copies (so its two layouts cannot drift apart when the
    caller edits the arrays it came from: prepare again after editing a bank)."""
    rot, trans, k, n = _bank_inputs(rotations, translations)
    rot = np.array(rot, F32, order="C")
    trans = np.array(trans, F32, order="C")
    packed = np.zeros((k, n, 8), F32)
    packed[..., :4] = rot
    packed[..., 4:7] = trans
    for a in (rot, trans, packed):
        a.flags.writeable = False
    return KeyBank(rot, trans, packed)
