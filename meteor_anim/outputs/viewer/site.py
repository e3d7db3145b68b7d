"""The viewer's site: the page, its scripts, the pinned three.js it ships, a favicon, and
the CSP that allows exactly those; the models come from a :class:`~.models.Catalogue`.

three.js is a pinned copy inside the package (``static/vendor/three``: the modules the page
imports and the files they import, its LICENSE, ``VERSION`` and ``SHA256SUMS``), checked
against its manifest when a site is built, so a plain ``pip install`` serves it with no
network; so is the CJK web font for the pose names (``static/vendor/fonts``, Noto Sans SC).  ``cdn=True`` points the import map at the same release on a CDN instead (an
explicit opt-in; the page and the CSP then name that origin).
"""
from __future__ import annotations

import base64
import hashlib
import io
import json
import re
from dataclasses import dataclass, field
from importlib import resources
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Sequence, Union

from ...errors import MeteorError
from ...model.folder import GameFolder
from .editor import MAX_EDIT_BODY, Editor
from .models import JSON_TYPE, Catalogue
from .server import Resource, ViewerServer

if TYPE_CHECKING:
    import os

__all__ = ["THREE_VERSION", "FONT_VERSION", "CDN_ORIGIN", "CDN_BASE", "Site", "vendor_files", "font_files",
           "build_site", "make_server", "favicon_ico"]

#: three.js release the page is written for, shipped in static/vendor/three
THREE_VERSION = "0.187.0"
CDN_ORIGIN = "https://cdn.jsdelivr.net"
CDN_BASE = f"{CDN_ORIGIN}/npm/three@{THREE_VERSION}/"
JS_TYPE = "text/javascript; charset=utf-8"
#: @fontsource/noto-sans-sc release shipped in static/vendor/fonts (tools/viewer/fonts.py)
FONT_VERSION = "5.3.0"
_FONT_TYPES = {".woff2": "font/woff2", ".css": "text/css; charset=utf-8"}
_PAGE_FILES = ("boot.js", "viewer.js", "timeline.js", "blend.js", "editor.js")


def _static(name: str) -> bytes:
    return (resources.files(__package__) / "static" / name).read_bytes()


def _pinned(folder: str, what: str, want: str) -> Dict[str, bytes]:
    """The files of ``static/vendor/<folder>`` (path under it -> bytes), each checked
    against its ``SHA256SUMS``, and its ``VERSION`` against ``want``; a missing or
    altered file is a MeteorError naming it."""
    root = resources.files(__package__) / "static" / "vendor" / folder
    try:
        manifest = (root / "SHA256SUMS").read_text("ascii")
        version = (root / "VERSION").read_text("ascii").strip()
    except OSError as e:
        raise MeteorError(f"viewer: the shipped {what} is incomplete ({e}); reinstall meteor-anim") from None
    if version != want:
        raise MeteorError(f"viewer: shipped {what} is {version}, the page needs {want}")
    out: Dict[str, bytes] = {}
    for line_no, line in enumerate(manifest.splitlines(), 1):
        digest, _, rel = line.partition("  ")
        if not re.fullmatch(r"[0-9a-f]{64}", digest) or not re.fullmatch(r"[A-Za-z0-9_./-]+", rel) or ".." in rel:
            raise MeteorError(f"viewer: vendor/{folder}/SHA256SUMS line {line_no}: not '<sha256>  <path>'")
        try:
            data = (root / rel).read_bytes()
        except OSError:
            raise MeteorError(f"viewer: vendor/{folder}/{rel} is missing; reinstall meteor-anim") from None
        if hashlib.sha256(data).hexdigest() != digest:
            raise MeteorError(f"viewer: vendor/{folder}/{rel} does not match its SHA-256 in SHA256SUMS")
        out[rel] = data
    return out


def vendor_files() -> Dict[str, bytes]:
    """The shipped three.js files (path under ``vendor/three/`` -> bytes), checked."""
    return _pinned("three", "three.js", THREE_VERSION)


def font_files() -> Dict[str, bytes]:
    """The shipped CJK web font (path under ``vendor/fonts/`` -> bytes), checked: Noto Sans
    SC in WOFF2 pieces with their ``unicode-range`` (``meteor-cjk.css``), so pose names
    show on machines without CJK fonts; the browser fetches only the pieces it needs."""
    return _pinned("fonts", "CJK font", FONT_VERSION)


def favicon_ico() -> bytes:
    """A 32x32 icon (a meteor streak), drawn once with Pillow."""
    from PIL import Image, ImageDraw
    im = Image.new("RGBA", (32, 32), (0, 0, 0, 0))
    d = ImageDraw.Draw(im)
    d.rounded_rectangle((0, 0, 31, 31), radius=7, fill=(32, 36, 40, 255))
    for i in range(10):
        d.line((6 + i, 26 - i, 18 + i, 14 - i), fill=(255, 140 + 10 * i, 40, 60 + 19 * i), width=2)
    d.ellipse((18, 6, 27, 15), fill=(255, 224, 140, 255))
    buf = io.BytesIO()
    im.save(buf, format="ICO", sizes=[(32, 32)])
    return buf.getvalue()


def _hash(text: str) -> str:
    return "'sha256-" + base64.b64encode(hashlib.sha256(text.encode("utf-8")).digest()).decode("ascii") + "'"


def _escape(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")


@dataclass
class Site:
    """What the server serves: fixed routes, the catalogue that builds models, the CSP."""

    routes: Dict[str, Resource]
    csp: str
    cdn: bool
    catalogue: Optional[Catalogue] = None
    warnings: List[str] = field(default_factory=list)
    #: the pose-table editor (``view --edit``); None: the viewer is read-only
    editor: Optional[Editor] = None


def build_site(folder: Union[str, "os.PathLike[str]", GameFolder], character: Optional[int] = None, *,
               lod: Optional[str] = None, poses: Optional[Sequence[int]] = None, root_motion: str = "keep", alpha: str = "mask",
               scale: Optional[float] = None, cdn: bool = False, edit: bool = False,
               obj: Optional[str] = None) -> Site:
    """The site for every character of ``folder`` (``character``: the one shown first).
    Models are built when the page first asks for them; with ``character`` given, its
    model is built now, so a broken character fails here rather than in the browser.
    ``edit``: the page may change the characters' ``.pos`` files (docs/viewer.md).
    ``obj``: a scene object (or weapon) model of the folder shown on its own (``view
    BBox01.gmb``); it is built now, for the same reason."""
    if obj is not None:
        return _object_site(folder, obj, scale=scale, cdn=cdn)
    cat = Catalogue(folder, lod=lod, poses=poses, root_motion=root_motion, alpha=alpha, scale=scale)
    if character is not None and int(character) not in cat.numbers:
        raise MeteorError(f"{cat.folder.path}: no character {character} "
                          f"(found {', '.join(str(n) for n in cat.numbers)})")
    first = int(character) if character is not None else cat.numbers[0]
    editor = None
    if edit:
        editor = Editor(cat.folder, scale=cat.options.resolved_scale, root_motion=cat.options.root_motion,
                        alpha=cat.options.alpha)
        if character is not None:
            editor.session(first)          # a table that cannot be edited fails here
    site = build_routes(cat, first, cdn=cdn, editor=editor)
    if character is not None:
        table = cat.pose_table(first)
        if cat.options.poses is not None and not any(p["shown"] for p in table["poses"]):
            raise MeteorError(f"character {first}: none of the requested poses can be shown")
        site.warnings = list(table["warnings"])
    return site


def _object_site(folder: Union[str, "os.PathLike[str]", GameFolder], obj: str, *, scale: Optional[float],
                 cdn: bool) -> Site:
    cat = Catalogue(folder, scale=scale, allow_empty=True)
    mf = cat.folder.model(obj)                     # any case; an unknown name names close ones
    weapon = mf.is_weapon
    names = cat.folder.weapons() if weapon else cat.folder.objects()
    name = next((n for n in names if n.lower() == mf.name.lower()), mf.name)
    cat.resolve(f"/models/{'weapons' if weapon else 'objects'}/{name}.glb")     # built now: fails here
    return build_routes(cat, -1, cdn=cdn, shown={"object": name, "kind": "weapons" if weapon else "objects"})


def build_routes(cat: Catalogue, first: int, *, cdn: bool = False, editor: Optional[Editor] = None,
                 shown: Optional[Dict[str, str]] = None) -> Site:
    """Fixed routes (page, scripts, favicon, character list, three.js unless ``cdn``) and
    the CSP allowing only this origin (and the pinned CDN in CDN mode)."""
    base = CDN_BASE if cdn else "/vendor/three/"
    importmap = json.dumps({"imports": {"three": base + "build/three.module.js",
                                        "three/addons/": base + "examples/jsm/"}}, indent=2)
    note = (f"three.js {THREE_VERSION} from {CDN_ORIGIN} (--cdn)" if cdn
            else f"three.js {THREE_VERSION} (shipped with meteor-anim)")
    html = _static("index.html").decode("utf-8")
    html = html.replace("@@IMPORTMAP@@", importmap).replace("@@THREE_NOTE@@", _escape(note))
    html = html.replace("@@TITLE@@", _escape(f"meteor-anim viewer: {cat.folder.path.name or cat.folder.path}"))
    inline = re.findall(r"<(script|style)\b[^>]*>(.*?)</\1>", html, flags=re.DOTALL)
    scripts = "".join(" " + _hash(body) for kind, body in inline if kind == "script" and body.strip())
    styles = "".join(" " + _hash(body) for kind, body in inline if kind == "style" and body.strip())
    extra = f" {CDN_ORIGIN}" if cdn else ""
    csp = (f"default-src 'none'; script-src 'self'{extra}{scripts}; style-src 'self'{styles}; "
           f"font-src 'self'; img-src 'self' blob: data:; connect-src 'self' blob: data:{extra}; "
           f"base-uri 'none'; form-action 'none'; frame-ancestors 'none'")
    listing = {"folder": str(cat.folder.path.name), "default": int(first), "three": {"version": THREE_VERSION,
               "cdn": cdn}, "options": {"root_motion": cat.options.root_motion, "alpha": cat.options.alpha,
                                        "lod": cat.options.lod}, "characters": cat.characters(),
               "edit": None if editor is None else {"token": editor.token, "max_body": MAX_EDIT_BODY},
               # issue 23: the folder's scene objects, and the one shown alone (view BBox01.gmb)
               "objects": cat.folder.objects(), "object": None if shown is None else shown}
    routes: Dict[str, Resource] = {
        "/": Resource(html.encode("utf-8"), "text/html; charset=utf-8"),
        "/favicon.ico": Resource(favicon_ico(), "image/x-icon"),
        "/api/characters.json": Resource(json.dumps(listing, ensure_ascii=False).encode("utf-8"), JSON_TYPE),
    }
    for name in _PAGE_FILES:
        try:
            routes["/" + name] = Resource(_static(name), JS_TYPE)
        except FileNotFoundError:
            continue
    for rel, data in font_files().items():      # ours: served in --cdn mode too
        routes["/vendor/fonts/" + rel] = Resource(data, _FONT_TYPES.get(rel[rel.rfind("."):],
                                                                        "text/plain; charset=utf-8"))
    if not cdn:
        for rel, data in vendor_files().items():
            ctype = JS_TYPE if rel.endswith(".js") else "text/plain; charset=utf-8"
            routes["/vendor/three/" + rel] = Resource(data, ctype)
    return Site(routes, csp, cdn, cat, editor=editor)


def make_server(site: Site, host: str = "127.0.0.1", port: int = 8000, **kwargs: Any) -> ViewerServer:
    """A :class:`ViewerServer` for ``site`` (kwargs: timeout, idle_timeout, max_connections, log, ...)."""
    resolve = site.catalogue.resolve if site.catalogue is not None else None
    ed = site.editor
    if ed is not None:
        models = resolve

        def resolve(path: str) -> Optional[Resource]:
            if path.startswith("/api/edit/"):
                return ed.resolve_glb(path)
            return models(path) if models is not None else None
        return ViewerServer(site.routes, host, port, csp=site.csp, resolve=resolve, post=ed.handle,
                            token_ok=ed.token_ok, max_post_bytes=MAX_EDIT_BODY, **kwargs)
    return ViewerServer(site.routes, host, port, csp=site.csp, resolve=resolve, **kwargs)
