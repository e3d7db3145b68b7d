"""What the viewer page asks the server for: the folder's characters, one character's pose
table, one character's GLB -- each built on first use and cached by the content of the
files it is made from (a file edited while the server runs gives a new model on the next
request; an unchanged folder is never exported twice).

The pose rows carry everything the page's timeline and transitions need, computed here
from the game's clock (:mod:`meteor_anim.model.timing`, via :func:`..pose_entry`) so the
page never re-derives a rule: seconds of every segment and window, the loop range, the
entry frame (plain and after an attack) and the outgoing blend time.
"""
from __future__ import annotations

import hashlib
import json
import re
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from ...errors import MeteorError
from ...model.clip import unplayable_reason
from ...model.folder import LODS, GameFolder
from ...model.timing import CUT_IN, NATURAL_END, NotPlayableError, PoseTiming, blend_time
from ..gltf import build_gltf, gltf_bytes
from ..options import ExportOptions
from ..pose_table import _clean, pose_entry
from ..prepare import prepare_export
from .server import Resource

if TYPE_CHECKING:
    import os

    from ...formats.amb import AmbFile
    from ...formats.pos import Pose

__all__ = ["Catalogue", "pose_clock", "transition_fields", "why_not_playable", "GLB_TYPE", "JSON_TYPE"]

GLB_TYPE = "model/gltf-binary"
JSON_TYPE = "application/json; charset=utf-8"
_NUM = r"(0|[1-9][0-9]{0,3})"     # no leading zeros: one spelling per character
_CHAR_JSON = re.compile(rf"/api/p{_NUM}\.json")
_MODEL = re.compile(rf"/models/p{_NUM}(?:_(full|800|300))?\.glb")
#: a weapon or scene object by its model name, spelled as the folder lists it (issue 23)
_WEAPON = re.compile(r"/models/(weapons|objects)/([A-Za-z0-9_]{1,64})\.glb")


def _holder_offsets(sk: Any) -> Dict[str, List[float]]:
    """{"R": [x, y, z, w], "L": ...}: a weapon holder's local rotation under each hand dummy
    the skeleton has, converted to glTF (play/weapons.py says why it is not identity)."""
    import numpy as np

    from ...runtime import quat
    from ...runtime.local_to_model import local_to_model
    from ...spaces import convert_rotations
    rest = local_to_model(sk.parents, sk.rest_rotations, sk.rest_translations)
    out: Dict[str, List[float]] = {}
    for side, name in (("R", "d_wpnR"), ("L", "d_wpnL")):
        try:
            i = sk.index(name)
        except KeyError:
            continue
        q = np.asarray(convert_rotations(quat.inverse(quat.normalize(rest.rot[i]))[None].astype(np.float64),
                                         "native", "gltf"), np.float64)[0]
        q /= np.linalg.norm(q)
        out[side] = [float(q[1]), float(q[2]), float(q[3]), float(q[0])]
    return out


def why_not_playable(pose: "Pose", sources: Mapping[int, Optional["AmbFile"]]) -> Optional[str]:
    """None when ``pose`` can play, else its reason: the one string every command uses
    (:func:`meteor_anim.model.clip.unplayable_reason`; the catalogue asks the character,
    which names its own .amb)."""
    return unplayable_reason(pose, sources)


def pose_clock(pose: "Pose", fps: float) -> Optional[PoseTiming]:
    """The game's clock of one pose (:class:`meteor_anim.model.timing.PoseTiming`), or None
    for a pose that has none (no frames)."""
    try:
        return PoseTiming.from_pose(pose, fps=fps)
    except (NotPlayableError, MeteorError, ValueError):
        return None


def transition_fields(pose: "Pose", timeline: Optional[PoseTiming], fps: float) -> Dict[str, Any]:
    """What the page needs to enter ``pose`` the game's way, from the game's clock rules
    (:mod:`meteor_anim.model.timing`): the entry frame after a plain pose and after an attack,
    each with its time on the exported clip's clock, whether the pose is an attack, and its
    outgoing blend time for an input that cuts in and at a natural end."""
    pt = pose_clock(pose, fps)
    if pt is None or timeline is None or pose.start is None:
        return {"entry": None, "entry_after_attack": None, "is_attack": bool(pose.attacks),
                "blend_out": {"cut_in": 0.0, "natural_end": blend_time(None, NATURAL_END)}}
    out: Dict[str, Any] = {}
    for tag, after in (("entry", False), ("entry_after_attack", True)):
        f = int(pt.entry(after))
        k = min(max(f - int(pose.start), 0), timeline.num_keys - 1)
        out[tag] = {"frame": f, "time": round(float(timeline.key_times[k]), 6)}
    out["is_attack"] = bool(pt.is_attack)
    out["blend_out"] = {"cut_in": round(blend_time(pt, CUT_IN), 6), "natural_end": round(blend_time(pt, NATURAL_END), 6)}
    return out


@dataclass
class _Entry:
    key: str
    resource: Optional[Resource]
    error: Optional[BaseException] = None     # a failed build, answered again without rebuilding


#: estimated peak bytes of one model build per byte of the files it reads (measured: the
#: real P0 and P1 peaked at 10.6-13.9x their files, ~13 MB), for the memory budget
BUILD_BYTES_FACTOR = 32
#: models built at once by one catalogue (80 concurrent requests for every model and LOD
#: built them all at once: 566 MB; the builds are CPU-bound Python, one at a time loses nothing)
MAX_CONCURRENT_BUILDS = 1


class Catalogue:
    """The characters of one game folder, with their models built on first use.

    ``poses`` (ids), ``root_motion``, ``alpha`` and ``scale`` apply to every model, as for
    ``export``; ``lod`` is the default mesh detail (the page can ask for another)."""

    def __init__(self, folder: Union[str, "os.PathLike[str]", GameFolder], *, lod: Optional[str] = None,
                 poses: Optional[Sequence[int]] = None,
                 root_motion: str = "keep", alpha: str = "mask", scale: Optional[float] = None,
                 allow_empty: bool = False) -> None:
        self.folder = folder if isinstance(folder, GameFolder) else GameFolder(folder)
        self.options = ExportOptions(format="glb", lod=lod, poses=poses, root_motion=root_motion, alpha=alpha,
                                     scale=scale)
        self.numbers: List[int] = sorted(self.folder.characters)
        if not self.numbers and not allow_empty:     # allow_empty: a page showing one object (issue 23)
            raise MeteorError(f"{self.folder.path}: no characters found (no P*.bnc)")
        self._lock = threading.Lock()
        self._building: Dict[Tuple[int, str], threading.Lock] = {}
        self._cache: Dict[Tuple[str, int, str], _Entry] = {}
        self._build_slots = threading.BoundedSemaphore(MAX_CONCURRENT_BUILDS)
        self.failed_builds = 0   # builds that raised (each is cached with its error)
        self._file_hash: Dict[Tuple[str, int, int], str] = {}
        self.builds = 0          # models actually built (tests check the cache with it)
        self.warnings: Dict[int, List[str]] = {}

    # content keys ----------------------------------------------------------------------
    def _hash_file(self, path: Path) -> str:
        st = path.stat()
        k = (str(path), st.st_mtime_ns, st.st_size)
        h = self._file_hash.get(k)
        if h is None:
            from ...formats.files import open_regular
            hasher = hashlib.sha256()
            with open_regular(path) as f:     # a FIFO named like a game file must not block
                for block in iter(lambda: f.read(1 << 20), b""):
                    hasher.update(block)
            h = hasher.hexdigest()
            self._file_hash[k] = h
        return h

    def content_key(self, number: int, lod: Optional[str]) -> str:
        """SHA-256 of everything a character's model is made from: its files, the shared
        character.amb, the textures, and the options."""
        cf = self.folder.character(number)
        parts = [json.dumps({"lod": lod, "poses": list(self.options.poses) if self.options.poses else None,
                             "root_motion": self.options.root_motion, "alpha": self.options.alpha,
                             "scale": self.options.scale}, sort_keys=True)]
        files = [v for v in cf.files().values() if v]
        if self.folder.shared_amb is not None:
            files.append(str(self.folder.shared_amb))
        files += sorted({str(p) for p in self.folder.textures.values()})
        for f in files:
            parts.append(f + "=" + self._hash_file(Path(f)))
        return hashlib.sha256("\n".join(parts).encode("utf-8")).hexdigest()

    # what the page gets ----------------------------------------------------------------
    def characters(self) -> List[Dict[str, Any]]:
        """``[{number, missing, lods, files}]`` for the picker (no model is built)."""
        out = []
        for n in self.numbers:
            cf = self.folder.character(n)
            out.append({"number": n, "missing": self.folder.missing(n), "lods": [x for x in LODS if x in cf.skc],
                        "files": {k: (Path(v).name if v else None) for k, v in cf.files().items()}})
        return out

    def resolve(self, path: str) -> Optional[Resource]:
        """The resource for ``/api/p{N}.json`` or ``/models/p{N}[_{lod}].glb``, or None."""
        m = _CHAR_JSON.fullmatch(path)
        if m:
            n = int(m.group(1))
            return self._get(n, "json", None) if n in self.numbers else None
        m = _MODEL.fullmatch(path)
        if m:
            n, lod = int(m.group(1)), m.group(2)
            if n not in self.numbers or (lod is not None and lod not in self.folder.character(n).skc):
                return None      # no such character, or no such mesh detail: 404, not a failed build
            return self._get(n, "glb", lod)
        m = _WEAPON.fullmatch(path)
        if m:
            names = self.folder.weapons() if m.group(1) == "weapons" else self.folder.objects()
            return self.model_resource(m.group(2), m.group(1) == "weapons") if m.group(2) in names else None
        return None

    # weapons and scene objects (issue 23) ----------------------------------------------
    def weapon_names(self, number: int) -> Tuple[List[str], Optional[str]]:
        """(the folder's weapon models, the character's own first; the own one or None)."""
        from ...model.weapon_table import own_weapon
        names = self.folder.weapons()
        it = own_weapon(number)
        own = None
        if it is not None:
            low = {n.lower(): n for n in names}
            have = [low[m.lower()] for m in it.models(0) if m and m.lower() in low]
            own = have[0] if have else None
        return ([own] + [n for n in names if n != own]) if own else names, own

    def model_resource(self, name: str, weapon: bool) -> Resource:
        """The GLB of weapon (both hands of a pair) or scene object ``name``, cached by the
        content of its files."""
        from ...model.weapon import load_model, load_weapon
        from ..weapon_glb import model_glb, weapon_glb
        mf = self.folder.model(name)
        files: List[str] = [str(p) for p in (mf.gmb, mf.gmc, mf.des) if p is not None]
        if weapon:
            w = load_weapon(self.folder, name)
            files = sorted({str(p) for _, m in w.hands() for p in (m.mesh_path, m.des_path) if p})
        key = hashlib.sha256("\n".join(f"{f}={self._hash_file(Path(f))}" for f in map(str, files)).encode()).hexdigest()
        with self._lock:
            hit = self._cache.get(("model", 0, name))
            if hit is not None and hit.key == key and hit.resource is not None:
                return hit.resource
        body = weapon_glb(w, self.options.scale) if weapon else model_glb(load_model(self.folder, name),
                                                                           self.options.scale)
        res = Resource(body, GLB_TYPE)
        with self._lock:
            self._cache[("model", 0, name)] = _Entry(key, res)
        return res

    def glb(self, number: int, lod: Optional[str] = None) -> bytes:
        return self._get(number, "glb", lod).body

    def pose_table(self, number: int) -> Dict[str, Any]:
        return dict(json.loads(self._get(number, "json", None).body))

    def _cached(self, kind: str, number: int, lod: Optional[str], key: str) -> Optional[Resource]:
        """The cached resource for ``key``; a cached failure is raised again (no rebuild)."""
        with self._lock:
            hit = self._cache.get((kind, number, lod or ""))
        if hit is None or hit.key != key:
            return None
        if hit.error is not None:
            import copy
            raise copy.copy(hit.error).with_traceback(None)
        return hit.resource

    def _get(self, number: int, kind: str, lod: Optional[str]) -> Resource:
        lod = lod or self.options.lod
        key = self.content_key(number, lod)
        hit = self._cached(kind, number, lod, key)
        if hit is not None:
            return hit
        with self._lock:
            gate = self._building.setdefault((number, lod or ""), threading.Lock())
        with gate:   # one build per character at a time; others wait for it
            hit = self._cached(kind, number, lod, key)
            if hit is not None:
                return hit
            try:
                with self._build_slots:       # and at most MAX_CONCURRENT_BUILDS in all
                    self._check_budget(number)
                    glb, table = self._build(number, lod)
            except Exception as e:   # noqa: BLE001  (cached with its error until the files change)
                with self._lock:
                    self.failed_builds += 1
                    for k in ("glb", "json"):
                        self._cache[(k, number, lod or "")] = _Entry(key, None, e)
                raise
            with self._lock:
                self._cache[("glb", number, lod or "")] = _Entry(key, Resource(glb, GLB_TYPE))
                body = json.dumps(table, ensure_ascii=False, allow_nan=False).encode("utf-8")
                self._cache[("json", number, lod or "")] = _Entry(key, Resource(body, JSON_TYPE))
                out = self._cache[(kind, number, lod or "")].resource
                assert out is not None
                return out

    def _check_budget(self, number: int) -> None:
        """A build's estimated peak (:data:`BUILD_BYTES_FACTOR` x the files it reads) against
        the memory budget, before it starts."""
        from ..._budget import check
        cf = self.folder.character(number)
        files = [v for v in cf.files().values() if v]
        if self.folder.shared_amb is not None:
            files.append(str(self.folder.shared_amb))
        files += sorted({str(p) for p in self.folder.textures.values()})
        size = 0
        for f in files:
            try:
                size += Path(f).stat().st_size
            except OSError:
                pass
        check(size * BUILD_BYTES_FACTOR, f"the viewer's model of character {number} ({size} bytes of files)",
              f"the files of character {number}")

    def _build(self, number: int, lod: Optional[str]) -> Tuple[bytes, Dict[str, Any]]:
        """(GLB, pose table) of one character."""
        opts = self.options
        prep = prepare_export(self.folder, number, opts, lod=lod, strict=False)
        ch, clips = prep.character, prep.clips
        build = build_gltf(ch, clips, scale=opts.resolved_scale, root_motion=opts.root_motion, alpha=opts.alpha)
        self.builds += 1
        anim = {c.pose.id: i for i, c in enumerate(clips)}
        rows = []
        for p in (ch.poses or []):
            e = pose_entry(ch, p, anim.get(p.id))
            why = None if p.id in anim else (ch.why_not_playable(p) if not e["playable"] else "not in --poses")
            e["why"] = why
            e["shown"] = p.id in anim
            amb = ch.sources.get(p.source) if p.source is not None else None
            e.update(transition_fields(p, ch.timing(p), float(amb.fps) if amb is not None else 30.0))
            rows.append(e)
        sk = ch.skeleton
        nodes = [{"name": sk.names[i], "kind": sk.kinds[i], "parent": int(sk.parents[i])}
                 for i in range(sk.num_nodes)]
        all_warn = list(dict.fromkeys(prep.warnings + list(build.warnings)))
        self.warnings[number] = all_warn
        url = f"/models/p{number}{'_' + lod if lod else ''}.glb"
        weapons, own = self.weapon_names(number)
        table = {"character": number, "lod": lod, "glb": url, "root_motion": opts.root_motion,
                 "alpha": opts.alpha, "nodes": nodes,
                 "warnings": all_warn, "poses": rows,
                 # issue 23: the weapon picker (the character's own first) and the holders' rotation
                 # under each hand in glTF space (x y z w): inverse(hand rest rotation)
                 "weapons": weapons, "weapon": own, "weapon_offsets": _holder_offsets(sk)}
        return gltf_bytes(build, binary=True), _clean(table)
