"""``meteor-anim info``: what one game file holds, or what a game folder has and lacks."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Dict

from .. import formats
from ..errors import MeteorError
from ..model.folder import GameFolder
from ._table import emit, render
from .args import add_json

__all__ = ["register", "file_info", "folder_info"]


def register(sub: Any) -> None:
    p = sub.add_parser("info", help="describe a game file or a game folder",
                       description="Counts of a .bnc/.skc/.amb/.pos file, the textures, shaders, objects, dummies, "
                                   "vertices and faces of a .gmb/.gmc/.des weapon or object, the groups and links of "
                                   "the combo table characteract, or the characters of a game folder "
                                   "with the files found, what is missing and how many poses can play.")
    p.add_argument("path", type=Path,
                   help="a .bnc, .skc, .amb, .pos, .gmb, .gmc or .des file, a characteract, or a game folder")
    add_json(p)
    p.set_defaults(func=run_info)


def file_info(path: Path) -> Dict[str, Any]:
    """The counts `info` reports for one file (public JSON contract)."""
    from ..formats.files import format_of
    obj = formats.read(path)
    ext = format_of(path)
    out: Dict[str, Any] = {"format": ext, "path": str(path)}
    if ext == "bnc":
        out.update(bones=obj.num_bones, dummies=obj.num_dummies)
    elif ext == "skc":
        out.update(vertices=sum(s.num_vertices for s in obj.skins),
                   triangles=sum(s.num_triangles for s in obj.skins),
                   materials=sum(len(s.materials) for s in obj.skins),
                   max_influences=max([s.max_influences for s in obj.skins] or [0]),
                   skins=len(obj.skins))
    elif ext == "amb":
        out.update(bones=obj.num_bones, dummies=obj.num_dummies, frames=obj.num_frames, fps=obj.fps,
                   first_frame=obj.first_frame if obj.num_frames else None,
                   last_frame=obj.last_frame if obj.num_frames else None)
    elif ext == "pos":
        out["poses"] = [{"id": p.id, "name": p.name, "source": p.source, "start": p.start, "end": p.end}
                        for p in obj.poses]
    elif ext == "characteract":
        out["counts"] = obj.counts()
        out["groups"] = [{"row": g.row, "first": g.first, "last": g.last, "line": g.line} for g in obj.groups]
        out["links"] = [{"pose": k.source, "targets": list(k.targets), "line": k.line} for k in obj.links]
    elif ext in ("gmb", "gmc", "des"):
        out.update(model_info(path, obj))
    return out


def _sibling_des(path: Path) -> Any:
    """The ``.des`` beside a mesh (same stem, any letter case), parsed, or None."""
    try:
        for q in path.parent.iterdir():
            if q.suffix.lower() == ".des" and q.stem.lower() == path.stem.lower() and q.is_file():
                return formats.read(q)
    except OSError:
        return None
    return None


def model_info(path: Path, obj: Any) -> Dict[str, Any]:
    """``textures``, ``shaders``, ``objects`` and ``dummies`` (names), ``vertices``, ``faces``
    of a .gmb/.gmc (dummies from the .des beside it) or a .des (public JSON contract)."""
    if path.suffix.lower() == ".des":
        n_obj = obj.declared[0]
        return {"textures": [], "shaders": [], "objects": [i.name for i in obj.items[:n_obj]],
                "dummies": [i.name for i in obj.items[n_obj:]], "vertices": None, "faces": None,
                "hidden": [i.name for i in obj.items if not i.visible],
                "declared": {"objects": obj.declared[0], "dummies": obj.declared[1]},
                "object_details": [{"name": i.name, "position": list(i.position),
                                    "quaternion": list(i.quaternion), "visible": i.visible,
                                    "custom": list(i.custom)} for i in obj.items]}
    des = _sibling_des(path)
    declared = (dict(zip(("objects", "dummies", "vertices", "faces"), obj.declared))
                if isinstance(obj.declared, tuple) else dict(obj.declared))
    n_mesh = int(declared.get("objects", len(obj.objects)))    # the .des items that are meshes, as the remake counts
    return {"textures": list(obj.textures),
            "shaders": [{"texture": s.texture, "mode": s.mode, "two_side": s.two_side, "blend": s.blend,
                         "opaque": s.opaque} for s in obj.shaders],
            "objects": [o.name for o in obj.objects],
            "dummies": [] if des is None else [i.name for i in des.items[n_mesh:]],
            "vertices": obj.num_vertices, "faces": obj.num_faces,
            "hidden": [] if des is None else [i.name for i in des.items[:n_mesh] if not i.visible],
            "declared": declared,
            "object_details": [{"name": o.name, "vertices": o.num_vertices, "faces": o.num_faces}
                               for o in obj.objects]}


def folder_info(path: Path) -> Dict[str, Any]:
    from ..model.character import load_character
    gf = GameFolder(path)
    chars = []
    for num, cf in gf.characters.items():
        entry: Dict[str, Any] = {"number": num, "files": cf.files(), "missing": gf.missing(num),
                                 "poses": None, "playable_poses": None, "notes": []}
        try:
            ch = load_character(gf, num, with_mesh=False)
            s = ch.summary()
            entry.update(poses=s["poses"], playable_poses=s["playable_poses"], notes=s["notes"])
        except MeteorError as e:
            entry["notes"] = [str(e)]
        chars.append(entry)
    return {"format": "folder", "path": str(path), "shared_amb": None if gf.shared_amb is None else str(gf.shared_amb),
            "characteract": None if gf.characteract is None else str(gf.characteract),
            "textures": sorted({p.name for p in gf.textures.values()}), "characters": chars,
            "weapons": gf.weapons(), "objects": gf.objects()}


def _short(ids: Any, width: int = 64) -> str:
    """A list of ids for a table cell: cut with the count said when it is long."""
    text = ",".join(map(str, ids))
    return text if len(text) <= width else text[:width].rsplit(",", 1)[0] + f",... ({len(ids)} in all)"


def run_info(args: argparse.Namespace) -> int:
    path: Path = args.path
    if path.is_dir():
        info = folder_info(path)
        rows = [{"character": c["number"], "poses": c["poses"], "playable": c["playable_poses"],
                 "missing": ", ".join(c["missing"]) or "-"} for c in info["characters"]]
        notes = [n for c in info["characters"] for n in c["notes"]]
        human = f"{path}: {len(rows)} character(s)\n" + render(rows, ["character", "poses", "playable", "missing"])
        if info["weapons"] or info["objects"]:
            human += (f"\n{len(info['weapons'])} weapon model(s), {len(info['objects'])} scene object(s)"
                      " (meteor-anim info FILE.gmb|.gmc|.des for one)")
        human += "\n\ncombo table: " + (info["characteract"] or "none (no file named characteract)")
        if notes:
            human += "\n\n" + "\n".join(notes)
        emit(info, args.json, human)
        # nothing usable is a failure (issue 15): an empty folder, or none of its characters loads
        if not info["characters"]:
            raise MeteorError(f"{path}: no game files found (p<N>.bnc/.skc/.amb/.pos, character.amb)")
        if all(c["poses"] is None for c in info["characters"]):
            raise MeteorError(f"{path}: none of the {len(rows)} character(s) found could be loaded")
        return 0
    if not path.exists():
        raise MeteorError(f"{path}: no such file or folder")
    info = file_info(path)
    if info["format"] in ("gmb", "gmc", "des"):
        human = (f"{path}: {len(info['objects'])} object(s), {len(info['dummies'])} dummies"
                 + ("" if info["vertices"] is None else f", {info['vertices']} vertices, {info['faces']} faces")
                 + (f"\ntextures: {', '.join(info['textures'])}" if info["textures"] else "")
                 + f"\nobjects: {', '.join(info['objects']) or '-'}"
                 + f"\ndummies: {', '.join(info['dummies']) or '-'}"
                 + (f"\nhidden (visible=0): {', '.join(info['hidden'])}" if info["hidden"] else ""))
    elif info["format"] == "pos":
        human = f"{path}: {len(info['poses'])} poses\n" + render(info["poses"], ["id", "name", "source", "start", "end"])
    elif info["format"] == "characteract":
        c = info["counts"]
        rows = [{"row": g["row"], "poses": str(g["first"]) if g["first"] == g["last"] else f"{g['first']}-{g['last']}",
                 "line": g["line"]} for g in info["groups"]]
        human = (f"{path}: combo table, {c['groups']} groups ({c['grouped_poses']} poses), {c['links']} link lines "
                 f"({c['link_targets']} targets), {c['comment_lines']} comment lines\n"
                 + render(rows, ["row", "poses", "line"]) + "\n\n"
                 + render([{"pose": k["pose"], "may be followed by": _short(k["targets"]), "line": k["line"]}
                           for k in info["links"]], ["pose", "may be followed by", "line"]))
    else:
        human = "\n".join(f"{k:15} {v}" for k, v in info.items())
    emit(info, args.json, human)
    return 0
