"""Index a game folder: which files each character has, and what is missing.

Real game folders differ in letter case (``P0.bnc`` beside ``p0.skc``), put files in
subfolders, add LOD meshes (``p0_800.skc``, ``p0_300.skc``), and some characters have no
``.amb`` of their own or share another's.  Everything is matched case-insensitively.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Union

from ..errors import MeteorError

#: LOD names accepted by ``lod=`` arguments and the CLI
LODS = ("full", "800", "300")
TEXTURE_EXTS = (".tga", ".jpg", ".jpeg", ".png", ".bmp", ".dds")
SHARED_AMB = "character.amb"
#: names of the combo table (formats.characteract), any letter case
COMBO_TABLE_NAMES = ("characteract", "character.act")
#: Characters known to play another character's own frames (the Unity remake maps 11 -> p9.amb).
AMB_ALIASES: Dict[int, int] = {11: 9}
#: Deepest folder nesting we index (stops link loops and pathological trees).
MAX_DEPTH = 12

_CHAR_RE = re.compile(r"^p(\d{1,3})(?:_(800|300))?\.(bnc|skc|amb|pos)$", re.IGNORECASE)
#: the weapon and scene-object files (issue 23): a mesh (.gmb binary, .gmc text) and its .des
MODEL_EXTS = (".gmb", ".gmc", ".des")
#: a weapon model's name: w<type>_<n> with an optional form letter (l/r hands, a/b forms)
WEAPON_NAME_RE = re.compile(r"^w\d+_\d+[a-z]?$", re.IGNORECASE)


@dataclass
class ModelFiles:
    """The files found for one weapon or scene-object model (matched by stem, any case)."""

    name: str                        # the stem as the first file found spells it
    gmb: Optional[Path] = None
    gmc: Optional[Path] = None
    des: Optional[Path] = None

    @property
    def mesh(self) -> Optional[Path]:
        """The mesh the remake loads: the ``.gmc`` when present, else the ``.gmb``
        (WeaponLoader.cs about 303-317)."""
        return self.gmc or self.gmb

    @property
    def is_weapon(self) -> bool:
        return bool(WEAPON_NAME_RE.match(self.name))

    def files(self) -> Dict[str, Optional[str]]:
        return {"gmb": _s(self.gmb), "gmc": _s(self.gmc), "des": _s(self.des)}


@dataclass
class CharacterFiles:
    """The files found for one character number."""

    number: int
    bnc: Optional[Path] = None
    skc: Dict[str, Path] = field(default_factory=dict)   # lod name -> path
    amb: Optional[Path] = None       # its own frames (source 1)
    amb_from: Optional[int] = None   # number of the character whose .amb is used, if not its own
    pos: Optional[Path] = None

    def skc_for(self, lod: Optional[str] = None) -> Optional[Path]:
        """Mesh for ``lod`` ("full", "800", "300"; None = best available)."""
        if lod is None:
            for name in LODS:
                if name in self.skc:
                    return self.skc[name]
            return None
        return self.skc.get(str(lod))

    def files(self) -> Dict[str, Optional[str]]:
        out: Dict[str, Optional[str]] = {"bnc": _s(self.bnc), "pos": _s(self.pos), "amb": _s(self.amb)}
        for lod in LODS:
            out["skc" if lod == "full" else f"skc_{lod}"] = _s(self.skc.get(lod))
        return out


def _s(p: Optional[Path]) -> Optional[str]:
    return None if p is None else str(p)


def folder_error(path: Union[str, os.PathLike]) -> MeteorError:
    """The error for a path that should be a game folder and is not: "no such file or
    folder" when nothing is there (a typo), else "is a file, not a folder"."""
    p = Path(path)
    if not os.path.lexists(p):
        return MeteorError(f"{p}: no such file or folder")
    return MeteorError(f"{p}: is a file, not a folder (a game folder is needed here)")


class GameFolder:
    """A folder of game files, indexed recursively and case-insensitively.

    ``GameFolder(path).characters`` maps character number -> :class:`CharacterFiles`;
    ``models`` maps a lower-case model stem -> :class:`ModelFiles` (weapons and scene
    objects: ``.gmb``/``.gmc`` + ``.des``);
    ``shared_amb`` is ``character.amb`` (source 0) or None; ``textures`` maps lower-case
    base name (``nm001f01``) and lower-case file name (``nm001f01.jpg``) to a path;
    ``characteract`` is the combo table (shared by all characters; the first one found in
    walking order, shallowest folder first) or None.
    """

    def __init__(self, path: Union[str, os.PathLike]) -> None:
        self.path = Path(path)
        if not self.path.is_dir():
            raise folder_error(self.path)
        self.characters: Dict[int, CharacterFiles] = {}
        self.textures: Dict[str, Path] = {}
        self.shared_amb: Optional[Path] = None
        self.characteract: Optional[Path] = None
        #: lower-case stem -> the weapon / scene-object files of that name
        self.models: Dict[str, ModelFiles] = {}
        self._index()

    def _index(self) -> None:
        root_depth = len(self.path.parts)
        for dirpath, dirnames, filenames in os.walk(self.path, followlinks=False):
            if len(Path(dirpath).parts) - root_depth >= MAX_DEPTH:
                dirnames[:] = []
            dirnames.sort()
            for fn in sorted(filenames):
                p = Path(dirpath) / fn
                low = fn.lower()
                if low == SHARED_AMB:
                    self.shared_amb = self.shared_amb or p
                    continue
                if low in COMBO_TABLE_NAMES:
                    self.characteract = self.characteract or p
                    continue
                ext = os.path.splitext(low)[1]
                if ext in TEXTURE_EXTS:
                    self.textures.setdefault(low, p)
                    self.textures.setdefault(os.path.splitext(low)[0], p)
                    continue
                if ext in MODEL_EXTS:
                    stem = os.path.splitext(fn)[0]
                    mf = self.models.setdefault(stem.lower(), ModelFiles(stem))
                    if getattr(mf, ext[1:]) is None:
                        setattr(mf, ext[1:], p)
                    continue
                m = _CHAR_RE.match(fn)
                if not m:
                    continue
                num, lod, kind = int(m.group(1)), m.group(2), m.group(3).lower()
                cf = self.characters.setdefault(num, CharacterFiles(num))
                if kind == "skc":
                    cf.skc.setdefault(lod or "full", p)
                elif lod is None and getattr(cf, kind) is None:
                    setattr(cf, kind, p)
        # characters with a pose table or skeleton but no own frames borrow a known alias
        for num, cf in self.characters.items():
            if cf.amb is None and num in AMB_ALIASES:
                other = self.characters.get(AMB_ALIASES[num])
                if other is not None and other.amb is not None:
                    cf.amb, cf.amb_from = other.amb, other.number
        self.characters = dict(sorted(self.characters.items()))

    # lookups ------------------------------------------------------------------------
    def character(self, number: int) -> CharacterFiles:
        try:
            return self.characters[int(number)]
        except KeyError:
            have = ", ".join(map(str, self.characters)) or "none"
            raise MeteorError(f"{self.path}: no files for character {number} (characters found: {have})") from None

    def weapons(self) -> List[str]:
        """Names of the weapon models found (``w7_15``, ``W8_0l``, ...), sorted."""
        return sorted((m.name for m in self.models.values() if m.is_weapon and m.mesh), key=str.lower)

    def objects(self) -> List[str]:
        """Names of the scene-object models found (every model not named like a weapon)."""
        return sorted((m.name for m in self.models.values() if not m.is_weapon and m.mesh), key=str.lower)

    def model(self, name: str) -> ModelFiles:
        """The files of model ``name`` (any letter case, an extension ignored); MeteorError
        naming close names when there is none."""
        stem = name
        if os.path.splitext(name)[1].lower() in MODEL_EXTS:
            stem = os.path.splitext(name)[0]
        mf = self.models.get(Path(stem).name.lower())
        if mf is None or mf.mesh is None:
            import difflib
            close = difflib.get_close_matches(stem.lower(), list(self.models), n=4)
            hint = f" (close: {', '.join(self.models[c].name for c in close)})" if close else ""
            what = "no .gmb/.gmc mesh" if mf is not None else "no weapon or object"
            raise MeteorError(f"{self.path}: {what} named {name!r}{hint}")
        return mf

    def texture(self, name: Optional[str]) -> Optional[Path]:
        """Resolve a texture name from a mesh (any letter case; ``NULL`` means none)."""
        if not name or name.upper() == "NULL":
            return None
        low = Path(name.replace("\\", "/")).name.lower()
        return self.textures.get(low) or self.textures.get(os.path.splitext(low)[0])

    def missing(self, number: int) -> List[str]:
        """What character ``number`` lacks, each as a readable phrase."""
        cf = self.character(number)
        out = []
        if cf.bnc is None:
            out.append(f"p{number}.bnc (skeleton)")
        if not cf.skc:
            out.append(f"p{number}.skc (mesh)")
        if cf.pos is None:
            out.append(f"p{number}.pos (pose table)")
        if cf.amb is None:
            out.append(f"p{number}.amb (own frames, source 1)")
        if self.shared_amb is None:
            out.append(f"{SHARED_AMB} (shared frames, source 0)")
        return out

    def __repr__(self) -> str:
        return f"GameFolder({str(self.path)!r}, characters={list(self.characters)})"
