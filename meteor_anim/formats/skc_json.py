"""``.skc`` materials and skin layouts as plain JSON values: what the glTF export keeps in
its mesh's extras and the Blender add-on on its materials and mesh, so that a mesh sent
back (``meteor-anim import-mesh``, the add-on's mesh export) gets the game's material
table and skins again.  Reading them back checks every field."""
from __future__ import annotations

from typing import Any, Dict, List, Sequence, Tuple

import numpy as np

from ..errors import FormatError
from .skc import Material

__all__ = ["material_to_dict", "material_from_dict", "run_lengths", "from_run_lengths"]


def material_to_dict(m: Material) -> Dict[str, Any]:
    """A ``.skc`` material as plain values (the add-on keeps it on the Blender material, the
    export in the glTF material's extras)."""
    return {"texture": m.texture, "color_key": list(m.color_key), "ambient": list(m.ambient),
            "diffuse": list(m.diffuse), "specular": list(m.specular), "emissive": list(m.emissive),
            "opacity": float(m.opacity), "option": m.option, "two_side": bool(m.two_side), "extra": dict(m.extra)}


def material_from_dict(d: Any, where: str) -> Material:
    """The inverse of :func:`material_to_dict`, every field checked (FormatError naming ``where``)."""
    if not isinstance(d, dict):
        raise FormatError(f"{where}: the material is not an object")

    def num(key: str, n: int, default: Sequence[float]) -> Tuple[float, ...]:
        v = d.get(key, list(default))
        if not isinstance(v, (list, tuple)) or len(v) != n or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and np.isfinite(x) for x in v):
            raise FormatError(f"{where}.{key}: expected {n} finite numbers, found {str(v)[:60]}")
        return tuple(float(x) for x in v)

    tex = d.get("texture", "NULL")
    opt = d.get("option", "NONE")
    for key, v in (("texture", tex), ("option", opt)):
        if not isinstance(v, str) or not v.strip() or any(ord(c) < 32 for c in v):
            raise FormatError(f"{where}.{key}: expected a name, found {str(v)[:60]!r}")
    op = d.get("opacity", 1.0)
    if not isinstance(op, (int, float)) or isinstance(op, bool) or not np.isfinite(op):
        raise FormatError(f"{where}.opacity: expected a finite number, found {str(op)[:60]}")
    ck = num("color_key", 4, [0, 0, 0, 0])
    extra = d.get("extra", {})
    if not isinstance(extra, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in extra.items()):
        raise FormatError(f"{where}.extra: expected an object of strings")
    return Material(tex, tuple(int(c) for c in ck), num("ambient", 3, [1, 1, 1]),  # type: ignore[arg-type]
                    num("diffuse", 3, [1, 1, 1]), num("specular", 3, [1, 1, 1]),  # type: ignore[arg-type]
                    num("emissive", 3, [0, 0, 0]), float(op), opt, bool(d.get("two_side", False)),  # type: ignore[arg-type]
                    dict(extra))


def run_lengths(values: Any) -> List[List[int]]:
    """``[0, 0, 1, 0] -> [[0, 2], [1, 1], [0, 1]]`` (a triangle-material sequence, small)."""
    out: List[List[int]] = []
    for v in np.asarray(values, np.int64).tolist():
        if out and out[-1][0] == v:
            out[-1][1] += 1
        else:
            out.append([int(v), 1])
    return out


def from_run_lengths(runs: Any, where: str, limit: int) -> np.ndarray:
    """The inverse of :func:`run_lengths`; at most ``limit`` values (checked before allocating)."""
    if not isinstance(runs, list) or not all(
            isinstance(r, list) and len(r) == 2 and all(isinstance(x, int) and not isinstance(x, bool) and x >= 0
                                                         for x in r) for r in runs):
        raise FormatError(f"{where}: expected a list of [value, count] pairs")
    total = sum(r[1] for r in runs)
    if total > limit:
        raise FormatError(f"{where}: {total} values, more than the {limit} expected")
    return np.repeat(np.array([r[0] for r in runs], np.int64), [r[1] for r in runs])
