"""Files as the exporter wrote them with pose tables of version 1 (before issue 9, commit
591a219^), made from today's exports: the test's own statement of the old layout, written
from docs/export.md and the old writer's rules, not from the importer's code.

Version 1: frame i lasted ``1/(fps*speed(i))`` with the *last* segment holding i; a key's
time was the sum of the frames before it; the animation ran to the end of End (one more
key, at the duration: the loop's first key when the loop ran to End, else End's key); a
block's ``end_time`` and the loop's were the end of their last frame; no ``windows`` or
entry frames.  (Checked once against the old writer's own output for the sample's 13
poses: same key times, same closing keys, same extras.)
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import pygltflib as G


def v1_clock(entry: Dict[str, Any], fps: float) -> Tuple[np.ndarray, np.ndarray]:
    """(key times, frame durations) of an entry's frames on the version-1 clock."""
    start, end = entry["start"], entry["end"]
    frames = np.arange(start, end + 1)
    speed = np.ones(len(frames))
    for s in entry["segments"]:
        v = s["speed"]
        speed[(frames >= s["start"]) & (frames <= s["end"])] = v if v is not None and v > 0 else 1.0
    d = 1.0 / (fps * speed)
    return np.concatenate([[0.0], np.cumsum(d[:-1])]), d


def _times(k: np.ndarray, d: np.ndarray, start: int, end: int, lo: Optional[int], hi: Optional[int]) -> Dict[str, Any]:
    if lo is None:
        return {"start_time": None, "end_time": None}
    hi = lo if hi is None else hi
    if hi < start or lo > end or hi < lo:
        return {"start_time": None, "end_time": None}
    a, b = max(lo, start) - start, min(hi, end) - start
    return {"start_time": round(float(k[a]), 6), "end_time": round(float(k[b] + d[b]), 6)}


def v1_entry(entry: Dict[str, Any], fps: float) -> Dict[str, Any]:
    """A version-2 pose entry as version 1 wrote it."""
    e = json.loads(json.dumps(entry))
    for key in ("windows", "entry_frame", "entry_frame_after_attack"):
        e.pop(key, None)
    if e.get("start") is None or e.get("frames") is None:
        return e
    k, d = v1_clock(e, fps)
    start, end = e["start"], e["end"]
    e["duration"] = round(float(k[-1] + d[-1]), 6)
    if e.get("loop"):
        e["loop"].update(_times(k, d, start, end, e["loop"]["start_frame"], e["loop"]["end_frame"]))
    for kind in ("segments", "attacks", "next_poses", "drags"):
        for b in e[kind]:
            b.update(_times(k, d, start, end, b["start"], b["end"]))
    return e


def v1_table(table: Dict[str, Any]) -> Dict[str, Any]:
    t = dict(table, version=1)
    t["poses"] = [v1_entry(e, table["fps"]) for e in table["poses"]]
    return t


def glb_to_v1(src: Path, dst: Path) -> Path:
    """An exported GLB rewritten with version-1 keys and extras."""
    g = G.GLTF2.load_from_bytes(src.read_bytes())
    blob = bytearray(g.binary_blob() or b"")
    table = v1_table(g.extras["meteor_anim"])
    fps = table["fps"]
    by_anim = {e["animation"]: e for e in table["poses"] if e.get("animation") is not None}

    def add(arr: np.ndarray, acc_type: str) -> int:
        data = np.ascontiguousarray(arr, np.float32).tobytes()
        while len(blob) % 4:
            blob.append(0)
        g.bufferViews.append(G.BufferView(buffer=0, byteOffset=len(blob), byteLength=len(data)))
        blob.extend(data)
        acc = G.Accessor(bufferView=len(g.bufferViews) - 1, componentType=G.FLOAT, count=len(arr), type=acc_type)
        if acc_type == G.SCALAR:
            acc.min, acc.max = [float(arr.min())], [float(arr.max())]
        g.accessors.append(acc)
        return len(g.accessors) - 1

    for i, an in enumerate(g.animations):
        e = by_anim[i]
        k, d = v1_clock(e, fps)
        n = len(k)
        loop = e.get("loop")
        last = loop["start_frame"] - e["start"] if loop and loop["end_frame"] == e["end"] else n - 1
        t_in = add(np.append(k, k[-1] + d[-1]), G.SCALAR)
        for s in an.samplers:
            vals = _read(g, bytes(blob), s.output)
            assert len(vals) == n, (len(vals), n)
            s.input = t_in
            s.output = add(np.concatenate([vals, vals[last:last + 1]]), G.VEC4 if vals.shape[1] == 4 else G.VEC3)
    g.buffers[0].byteLength = len(blob)
    g.set_binary_blob(bytes(blob))
    doc = json.loads(g.to_json())
    # extras verbatim (pygltflib leaves out the nulls and empty lists the exporter writes)
    for i, an in enumerate(doc["animations"]):
        an["extras"] = {"meteor_anim": by_anim[i]}
    doc["extras"] = {"meteor_anim": table}
    for sc in doc["scenes"]:
        sc["extras"] = {"meteor_anim": table}
    dst.write_bytes(pack_glb(doc, bytes(blob)))
    return dst


def pack_glb(doc: Dict[str, Any], blob: bytes) -> bytes:
    """The GLB container of a JSON document and its binary chunk (glTF 2.0, section 4.4)."""
    import struct
    js = json.dumps(doc, ensure_ascii=False).encode("utf-8")
    js += b" " * (-len(js) % 4)
    bn = blob + b"\0" * (-len(blob) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(bn), 0x004E4942) + bn
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def _read(g: G.GLTF2, blob: bytes, index: int) -> np.ndarray:
    acc = g.accessors[index]
    view = g.bufferViews[acc.bufferView]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc.type]
    off = (view.byteOffset or 0) + (acc.byteOffset or 0)
    return np.frombuffer(blob, np.float32, acc.count * width, off).reshape(acc.count, width).astype(np.float64)


def bvh_sidecar_to_v1(bvh: Path) -> None:
    """The export's BVH sidecar rewritten as version 1 (the motion of a pose at speed 1
    whose loop, if any, runs to End is the same in both versions)."""
    side = bvh.with_name(bvh.name + ".json")
    doc = json.loads(side.read_text(encoding="utf-8"))
    doc["pose_table"] = v1_table(doc["pose_table"])
    durations = {e["id"]: e["duration"] for e in doc["pose_table"]["poses"]}
    for c in doc["clips"]:
        c["duration"] = durations[c["id"]]
    side.write_text(json.dumps(doc, ensure_ascii=False), encoding="utf-8")


def times_of(g: G.GLTF2, animation: int) -> List[float]:
    an = g.animations[animation]
    return _read(g, g.binary_blob(), an.samplers[0].input)[:, 0].tolist()
