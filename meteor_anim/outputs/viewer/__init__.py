"""A minimal browser viewer: one character's GLB played by three.js, served locally.

Everything served is built in memory once, at start-up, into a fixed route table
(:func:`build_routes`); the :class:`~.server.ViewerServer` answers only those exact
paths.  three.js comes from a local copy when one is found (``METEOR_THREE_DIR``, or
``tools/viewer/node_modules/three`` after ``npm ci`` there) and otherwise from a pinned
CDN URL, which the page and the CSP then name explicitly.
"""
from __future__ import annotations

import base64
import hashlib
import json
import os
import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

from ...errors import MeteorError
from .server import Resource, ViewerServer, is_loopback

__all__ = ["THREE_VERSION", "CDN_ORIGIN", "CDN_BASE", "Site", "find_three_dir", "vendor_routes", "build_glb",
           "build_routes", "build_site", "make_server", "Resource", "ViewerServer", "is_loopback"]

#: three.js release the page is written for (and the CDN fallback pins)
THREE_VERSION = "0.187.0"
CDN_ORIGIN = "https://cdn.jsdelivr.net"
CDN_BASE = f"{CDN_ORIGIN}/npm/three@{THREE_VERSION}/"
#: three.js entry points the page imports; their relative imports are followed
_THREE_ENTRIES = ("build/three.module.js", "examples/jsm/loaders/GLTFLoader.js",
                  "examples/jsm/controls/OrbitControls.js")
_MAX_VENDOR_FILES = 64
_MAX_VENDOR_BYTES = 16 * 1024 * 1024
_IMPORT = re.compile(r"""(?:\bfrom\s*|\bimport\s*\(?\s*)(['"])(\.{1,2}/[^'"\s]+)\1""")
_REPO_THREE = Path(__file__).resolve().parents[3] / "tools" / "viewer" / "node_modules" / "three"


def find_three_dir() -> Optional[Path]:
    """The local three.js package folder, or None (then the CDN is used)."""
    env = os.environ.get("METEOR_THREE_DIR")
    for cand in ([Path(env)] if env else []) + [_REPO_THREE]:
        if (cand / "build" / "three.module.js").is_file():
            return cand
    return None


def vendor_routes(three_dir: Path) -> Dict[str, Resource]:
    """``/vendor/three/...`` routes for the page's three.js modules and the files they
    import (relative imports followed from :data:`_THREE_ENTRIES`).  Read once, here; the
    request path never reaches the filesystem."""
    root = Path(three_dir).resolve()
    out: Dict[str, Resource] = {}
    todo = list(_THREE_ENTRIES)
    total = 0
    while todo:
        rel = todo.pop()
        route = "/vendor/three/" + rel
        if route in out:
            continue
        path = (root / rel).resolve()
        if root not in path.parents or not path.is_file():
            raise MeteorError(f"three.js at {root}: {rel} is missing (run 'npm ci' in tools/viewer)")
        data = path.read_bytes()
        total += len(data)
        if len(out) >= _MAX_VENDOR_FILES or total > _MAX_VENDOR_BYTES:
            raise MeteorError(f"three.js at {root}: its modules import more than expected; refusing to serve them")
        out[route] = Resource(data, "text/javascript; charset=utf-8")
        base = rel.rsplit("/", 1)[0]
        for m in _IMPORT.finditer(data.decode("utf-8", "replace")):
            todo.append(os.path.normpath(f"{base}/{m.group(2)}").replace(os.sep, "/"))
    return out


def build_glb(folder: Any, number: int, *, lod: Optional[str] = None, poses: Optional[Sequence[int]] = None,
              root_motion: str = "keep", scale: Optional[float] = None
              ) -> Tuple[bytes, List[Dict[str, Any]], List[str]]:
    """(GLB bytes, pose rows, warnings) for character ``number``, built in memory.

    A pose row is ``{id, name, duration, loop, animation}``: ``loop`` is ``[start, end]``
    in seconds or None, ``animation`` the index of its glTF animation."""
    from ...model.character import load_character
    from .. import ExportOptions, prepare_clips, select_poses
    from ..gltf import build_gltf, gltf_bytes
    opts = ExportOptions(format="glb", lod=lod, poses=poses, root_motion=root_motion, scale=scale)
    ch = load_character(folder, number, opts.lod, with_mesh=True)
    chosen, warnings = select_poses(ch, opts.poses)
    if opts.poses is not None and not chosen:
        raise MeteorError(f"character {number}: none of the requested poses can be shown"
                          + (f" ({'; '.join(warnings)})" if warnings else ""))
    clips = prepare_clips(ch, chosen, opts.root_motion)
    build = build_gltf(ch, clips, scale=opts.resolved_scale, root_motion=opts.root_motion)
    rows = []
    for i, c in enumerate(clips):
        tl = c.timeline
        loop = None
        if tl.loop is not None:
            a, b = tl.loop
            loop = [round(float(tl.key_times[a]), 6), round(float(tl.key_times[b] + tl.durations[b]), 6)]
        rows.append({"id": int(c.pose.id), "name": c.pose.name, "duration": round(c.duration, 6),
                     "loop": loop, "animation": i})
    return gltf_bytes(build, binary=True), rows, list(ch.notes) + warnings + list(build.warnings)


def _static(name: str) -> bytes:
    return (resources.files(__name__) / "static" / name).read_bytes()


def _hash(text: str) -> str:
    return "'sha256-" + base64.b64encode(hashlib.sha256(text.encode("utf-8")).digest()).decode("ascii") + "'"


@dataclass
class Site:
    """What the server serves: the route table and the CSP that matches the page."""

    routes: Dict[str, Resource]
    csp: str
    cdn: bool
    warnings: List[str] = field(default_factory=list)


def build_routes(glb: bytes, number: int, pose_rows: Sequence[Dict[str, Any]],
                 three_dir: Optional[Path] = None) -> Site:
    """The fixed route table: ``/``, ``/viewer.js``, ``/p{N}.glb``, ``/poses.json`` and,
    with ``three_dir``, ``/vendor/three/...``; plus a CSP allowing only this origin (and
    the pinned CDN when three.js is not local)."""
    cdn = three_dir is None
    base = CDN_BASE if cdn else "/vendor/three/"
    importmap = json.dumps({"imports": {"three": base + "build/three.module.js",
                                        "three/addons/": base + "examples/jsm/"}}, indent=2)
    note = (f"three.js {THREE_VERSION} is loaded from {CDN_ORIGIN} (no local copy found; run "
            f"'npm ci' in tools/viewer or set METEOR_THREE_DIR to serve it locally)."
            if three_dir is None else f"three.js {_local_version(Path(three_dir))} served locally.")
    html = _static("index.html").decode("utf-8")
    html = html.replace("@@IMPORTMAP@@", importmap).replace("@@THREE_NOTE@@", _escape(note))
    html = html.replace("@@TITLE@@", f"meteor-anim viewer: p{int(number)}")
    inline = re.findall(r"<(script|style)\b[^>]*>(.*?)</\1>", html, flags=re.DOTALL)
    scripts = "".join(" " + _hash(body) for kind, body in inline if kind == "script" and body.strip())
    styles = "".join(" " + _hash(body) for kind, body in inline if kind == "style" and body.strip())
    extra = f" {CDN_ORIGIN}" if cdn else ""
    csp = (f"default-src 'none'; script-src 'self'{extra}{scripts}; style-src 'self'{styles}; "
           f"img-src 'self' blob: data:; connect-src 'self' blob: data:{extra}; "
           f"base-uri 'none'; form-action 'none'; frame-ancestors 'none'")
    glb_route = f"/p{int(number)}.glb"
    table = {"character": int(number), "glb": glb_route, "three": {"version": THREE_VERSION, "cdn": cdn},
             "poses": list(pose_rows)}
    routes: Dict[str, Resource] = {
        "/": Resource(html.encode("utf-8"), "text/html; charset=utf-8"),
        "/viewer.js": Resource(_static("viewer.js"), "text/javascript; charset=utf-8"),
        glb_route: Resource(bytes(glb), "model/gltf-binary"),
        "/poses.json": Resource(json.dumps(table, ensure_ascii=False).encode("utf-8"),
                                "application/json; charset=utf-8"),
    }
    if three_dir is not None:
        routes.update(vendor_routes(three_dir))
    return Site(routes, csp, cdn)


def _local_version(three_dir: Path) -> str:
    """The version in the local package.json (a METEOR_THREE_DIR may hold another release)."""
    try:
        return str(json.loads((three_dir / "package.json").read_text("utf-8"))["version"])[:32]
    except (OSError, ValueError, KeyError, TypeError):
        return "(unknown version)"


def _escape(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")


def build_site(folder: Any, number: int, *, lod: Optional[str] = None, poses: Optional[Sequence[int]] = None,
               root_motion: str = "keep", three_dir: Optional[Path] = None, use_local_three: bool = True) -> Site:
    """GLB + routes for one character; three.js local when found (unless told not to)."""
    glb, rows, warnings = build_glb(folder, number, lod=lod, poses=poses, root_motion=root_motion)
    if three_dir is None and use_local_three:
        three_dir = find_three_dir()
    site = build_routes(glb, number, rows, three_dir if use_local_three else None)
    site.warnings = warnings
    return site


def make_server(site: Site, host: str = "127.0.0.1", port: int = 8000, **kwargs: Any) -> ViewerServer:
    """A :class:`ViewerServer` for ``site`` (kwargs: timeout, max_connections, log, ...)."""
    return ViewerServer(site.routes, host, port, csp=site.csp, **kwargs)
