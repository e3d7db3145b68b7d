"""Export files people edit, and whether a file already written is complete.

- ``--format gltf --separate``: ``p{N}.gltf`` with its buffer in ``p{N}.bin`` and every
  texture as its own image file beside it (``p{N}_{i}_{name}.png``), instead of base64
  inside the JSON, so a texture can be painted over and the JSON diffed.
  :func:`separate_gltf` takes the document :func:`meteor_anim.outputs.gltf.build_gltf`
  built (textures as bufferViews) and moves the images out, packing the remaining views
  again (4-byte aligned, indices renumbered), so the ``.bin`` holds no texture bytes.
- ``--format bvh --split``: one ``p{N}-pose{ID}.bvh`` (+ its ``.bvh.json`` sidecar) per pose.
- :func:`incomplete`: why an existing output is not a complete one of ours (None when it
  is): what ``export --skip-existing`` checks before keeping a file.  A GLB's header length
  must be its size and its JSON chunk must parse; a ``.gltf`` must parse and every file it
  names must exist (the ``.bin`` at least ``byteLength`` long); a BVH must hold as many
  motion lines as its ``Frames:``; a sidecar must parse.  Writes are atomic, so this
  mostly catches a file from elsewhere (a copy cut short, a different program).
"""
from __future__ import annotations

import json
import os
import re
import struct
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Dict, List, Optional, Sequence, Tuple

from .. import _atomic

if TYPE_CHECKING:
    from ..model.character import Character
    from .gltf import GltfBuild
    from .prepare import ExportClip

__all__ = ["separate_gltf", "export_gltf_separate", "bin_path", "split_bvh_path", "split_bvh_glob",
           "incomplete"]

_EXT = {"image/png": ".png", "image/jpeg": ".jpg"}
_SAFE = re.compile(r"[^0-9A-Za-z_.-]+")


def bin_path(gltf_path: os.PathLike) -> Path:
    """``OUT/p0.gltf`` -> ``OUT/p0.bin``."""
    return Path(gltf_path).with_suffix(".bin")


def split_bvh_path(out_dir: os.PathLike, number: int, pose_id: int) -> Path:
    """One pose's BVH of ``export --format bvh --split``: ``OUT/p{N}-pose{ID}.bvh``."""
    return Path(out_dir) / f"p{int(number)}-pose{int(pose_id)}.bvh"


def split_bvh_glob(number: int) -> str:
    """The glob of every :func:`split_bvh_path` of character ``number``."""
    return f"p{int(number)}-pose*.bvh"


def separate_gltf(build: "GltfBuild", stem: str) -> Tuple[bytes, List[Tuple[str, bytes]]]:
    """(the ``.gltf`` JSON, [(file name, bytes)]) for ``build`` written as separate files:
    ``{stem}.bin`` first, then one image file per texture.  Changes ``build.gltf``."""
    from .gltf import document_json
    gltf, blob = build.gltf, build.blob
    files: List[Tuple[str, bytes]] = []
    taken: set = set()
    moved = set()
    for i, im in enumerate(gltf.images):
        if im.bufferView is None:
            continue
        view = gltf.bufferViews[im.bufferView]
        data = blob[view.byteOffset or 0:(view.byteOffset or 0) + view.byteLength]
        base = _SAFE.sub("_", im.name or "image").strip("._") or "image"
        name = f"{stem}_{i}_{base}{_EXT.get(im.mimeType or '', '.png')}"
        while name.lower() in taken:
            name = f"{stem}_{i}_{len(taken)}_{base}{_EXT.get(im.mimeType or '', '.png')}"
        taken.add(name.lower())
        files.append((name, data))
        moved.add(im.bufferView)
        im.bufferView = None
        im.uri = name
    renumber: Dict[int, int] = {}
    kept: List[Any] = []
    parts: List[bytes] = []
    size = 0
    for old, view in enumerate(gltf.bufferViews):
        if old in moved:
            continue
        data = blob[view.byteOffset or 0:(view.byteOffset or 0) + view.byteLength]
        pad = -size % 4
        parts.append(b"\0" * pad)
        size += pad
        view.byteOffset = size
        parts.append(data)
        size += len(data)
        renumber[old] = len(kept)
        kept.append(view)
    parts.append(b"\0" * (-size % 4))
    new_blob = b"".join(parts)
    gltf.bufferViews = kept
    for acc in gltf.accessors:
        if acc.bufferView is not None:
            acc.bufferView = renumber[acc.bufferView]
    gltf.buffers[0].byteLength = len(new_blob)
    gltf.buffers[0].uri = f"{stem}.bin"
    return document_json(gltf), [(f"{stem}.bin", new_blob)] + files


def export_gltf_separate(character: "Character", clips: Sequence["ExportClip"], path: os.PathLike, *, scale: float,
                         root_motion: str = "keep", overwrite: bool = False,
                         on_built: Optional[Callable[[], None]] = None, alpha: str = "mask",
                         weapon: Any = None) -> Dict[str, Any]:
    """Write ``path`` (``.gltf``), its ``.bin`` and its textures as one set
    (:func:`meteor_anim._atomic.atomic_write_files`: all new or all as before); stats like
    :func:`meteor_anim.outputs.gltf.export_gltf`'s, plus ``files`` (every path, the .gltf first)."""
    from .gltf import build_gltf
    path = Path(path)
    build = build_gltf(character, clips, scale=scale, root_motion=root_motion, alpha=alpha, weapon=weapon)
    js, files = separate_gltf(build, path.stem)
    if on_built is not None:
        on_built()
    items = [(path.parent / name, data) for name, data in files] + [(path, js)]   # the .gltf last
    _atomic.atomic_write_files(items, overwrite=overwrite)
    return {**build.stats, "bytes": sum(len(d) for _, d in items), "warnings": build.warnings, "path": str(path),
            "files": [str(path)] + [str(p) for p, _ in items[:-1]]}


# ---------------------------------------------------------------------------------------
# complete or not
# ---------------------------------------------------------------------------------------
def incomplete(path: os.PathLike) -> Optional[str]:
    """None when ``path`` is a complete export file (by its extension), else why not."""
    p = Path(path)
    try:
        if not p.is_file():
            return "missing"
        ext = p.name.lower()
        if ext.endswith(".glb"):
            return _glb(p)
        if ext.endswith(".gltf"):
            return _gltf(p)
        if ext.endswith(".bvh"):
            return _bvh(p)
        if ext.endswith(".json"):
            json.loads(p.read_bytes())
            return None
        return None if p.stat().st_size > 0 else "empty"
    except (OSError, ValueError, UnicodeDecodeError) as e:
        return f"unreadable ({type(e).__name__}: {e})"


def _glb(p: Path) -> Optional[str]:
    size = p.stat().st_size
    with open(p, "rb") as f:
        head = f.read(20)
        if len(head) < 20 or head[:4] != b"glTF":
            return "not a GLB"
        _, total, js_len, kind = struct.unpack("<IIII", head[4:20])
        if total != size:
            return f"{size} bytes, its header says {total}"
        if kind != 0x4E4F534A or 20 + js_len > size:
            return "no JSON chunk"
        doc = json.loads(f.read(js_len))
    return None if isinstance(doc, dict) and "asset" in doc else "no glTF document"


def _gltf(p: Path) -> Optional[str]:
    doc = json.loads(p.read_bytes())
    if not isinstance(doc, dict) or "asset" not in doc:
        return "no glTF document"
    for kind in ("buffers", "images"):
        for item in doc.get(kind) or []:
            uri = item.get("uri") if isinstance(item, dict) else None
            if not isinstance(uri, str) or uri.startswith("data:"):
                continue
            f = p.parent / uri
            if not f.is_file():
                return f"{uri} is missing"
            if kind == "buffers" and f.stat().st_size < int(item.get("byteLength", 0)):
                return f"{uri} is shorter than its byteLength"
    return None


def _bvh(p: Path) -> Optional[str]:
    text = p.read_text(encoding="utf-8")
    if not text.startswith("HIERARCHY"):
        return "not a BVH"
    m = re.search(r"^MOTION\s*\nFrames:\s*(\d+)\s*\nFrame Time:[^\n]*\n", text, re.M)
    if m is None:
        return "no MOTION section"
    rows = [ln for ln in text[m.end():].split("\n") if ln.strip()]
    if len(rows) != int(m.group(1)) or not text.endswith("\n"):
        return f"{len(rows)} motion lines of {m.group(1)}"
    return None
