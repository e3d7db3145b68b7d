"""The ``.des`` description (text, "GModel Description File V1.0"): a model's objects and
dummies with their placement and custom properties.

Grammar (words split on blanks; ``#`` lines and blank lines anywhere; read by the
remake's ``DESLoader.cs``, ``DesFile.Load`` lines 138-187 and ``ReadObjAttr`` 65-135)::

    file   := "SceneObjects" O "DummeyObjects" D  item*
    item   := "Object" NAME "{" field* "}"
    field  := "Position:" X Y Z | "Quaternion:" W X Y Z | "TextureAnimation:" ON U V
            | "Custom:" "{" LINE* "}"

Fields may come in any order, each at most once; a missing Position reads as 0 0 0 and
a missing Quaternion as 0 0 0 0, as in the remake.  ``Custom`` lines are kept as text
(``visible=0`` marks a helper object that is not drawn).  Values are kept as written
(native space, ``w x y z``); the remake's rounding down to 4 decimals and its axis swap
belong to the placement (``model/weapon.py``), not to the file.  The declared counts are
kept as written; the items are what the file holds.  Every line is kept (:mod:`._kept`),
so a game file written back is byte-identical.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional, Tuple

import numpy as np

from ._kept import KeptLines, LineReader, integer, num
from ..errors import FormatError, PathArg, excerpt

__all__ = ["DesItem", "DesFile", "FILE_TYPE", "parse", "serialize", "FIELDS"]

#: The fields of an item, in the order the exporter writes them.
FIELDS = ("Position:", "Quaternion:", "TextureAnimation:", "Custom:")


@dataclass(eq=False)
class DesItem:
    """One object or dummy of a ``.des``."""

    name: str
    position: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: ``w x y z`` as written (the game's identity is written ``-1 0 0 0``).
    quaternion: Tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    #: (on, u, v): UV animation switch and speeds.
    texture_animation: Tuple[int, float, float] = (0, 0.0, 0.0)
    #: ``key=value`` lines (or any text) of the Custom block, blanks around them dropped.
    custom: List[str] = field(default_factory=list)
    #: The fields as written, in order (a field absent from the file is not written).
    fields: Tuple[str, ...] = FIELDS

    def value(self, key: str) -> Optional[str]:
        """The value of ``key=value`` in Custom (quotes and blanks dropped), as the remake's
        ``ContainsKey`` reads it; None when absent."""
        for line in self.custom:
            k, sep, v = line.partition("=")
            if sep and k.strip() == key:
                parts = [p for p in v.strip().split('"') if p]
                return parts[0].strip() if parts else ""
        return None

    @property
    def visible(self) -> bool:
        """False for helper objects (``visible=0``), which the game does not draw."""
        return self.value("visible") != "0"

    def _key(self) -> tuple:
        f = lambda v: np.asarray(v, np.float64).tobytes()  # noqa: E731 - bitwise: -0.0 != 0.0
        return (self.name, f(self.position), f(self.quaternion),
                self.texture_animation[0], f(self.texture_animation[1:]),
                tuple(self.custom), tuple(self.fields))


@dataclass(eq=False)
class DesFile:
    """A parsed ``.des``: its items (objects first, then dummies, as the file lists them)."""

    items: List[DesItem]
    #: (scene objects, dummies) as the counts line says.
    declared: Tuple[int, int] = (0, 0)
    kept: Optional[KeptLines] = field(default=None, repr=False)

    def find(self, name: str) -> Optional[DesItem]:
        """The first item called ``name`` (exact case first, else any case), or None."""
        for it in self.items:
            if it.name == name:
                return it
        low = name.lower()
        return next((it for it in self.items if it.name.lower() == low), None)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, DesFile):
            return NotImplemented
        return (tuple(self.declared) == tuple(other.declared)
                and [i._key() for i in self.items] == [i._key() for i in other.items])

    __hash__ = None  # type: ignore[assignment]


FILE_TYPE = DesFile


def _item(r: LineReader, k: int, first_line: int, name: str) -> DesItem:
    path = r.path
    it = DesItem(name)
    r.expect(("{", k), "{", f"the '{{' of {name}")
    order: List[str] = []
    while True:
        line, w, text = r.take(("fld", k, len(order)), f"a field or the '}}' of {name}")
        if w == ["}"]:
            r.kept.lines[("}", k)] = r.kept.lines.pop(("fld", k, len(order)))
            b = r.kept.before.pop(("fld", k, len(order)), None)
            if b:
                r.kept.before[("}", k)] = b
            break
        head = w[0]
        if head not in FIELDS:
            raise FormatError(f"unknown field {excerpt(head)} in {name} (expected one of "
                              f"{', '.join(FIELDS)} or '}}')", path, line=line)
        if head in order:
            raise FormatError(f"{head} given twice in {name}", path, line=line)
        r.kept.lines[("fld", k, head)] = r.kept.lines.pop(("fld", k, len(order)))
        b = r.kept.before.pop(("fld", k, len(order)), None)
        if b:
            r.kept.before[("fld", k, head)] = b
        order.append(head)
        want = {"Position:": 4, "Quaternion:": 5, "TextureAnimation:": 4, "Custom:": 1}[head]
        if len(w) != want:
            raise FormatError(f"{head} takes {want - 1} values, found {len(w) - 1}", path, line=line)
        if head == "Position:":
            it.position = (num(w[1], path, line, head), num(w[2], path, line, head), num(w[3], path, line, head))
        elif head == "Quaternion:":
            q = [num(x, path, line, head) for x in w[1:5]]
            it.quaternion = (q[0], q[1], q[2], q[3])
        elif head == "TextureAnimation:":
            it.texture_animation = (integer(w[1], path, line, head), num(w[2], path, line, head),
                                    num(w[3], path, line, head))
        else:
            r.expect(("c{", k), "{", f"the '{{' of {name}'s Custom block")
            while True:
                line, w, text = r.take(("cl", k, len(it.custom)), f"a Custom line or '}}' in {name}")
                if w == ["}"]:
                    r.kept.lines[("c}", k)] = r.kept.lines.pop(("cl", k, len(it.custom)))
                    b = r.kept.before.pop(("cl", k, len(it.custom)), None)
                    if b:
                        r.kept.before[("c}", k)] = b
                    break
                if w == ["{"]:
                    raise FormatError(f"a '{{' inside {name}'s Custom block", path, line=line)
                it.custom.append(text.strip(" \t"))
    it.fields = tuple(order)
    return it


def parse(data: bytes, path: PathArg = None) -> DesFile:
    """Parse a ``.des``'s bytes; FormatError (file + line) on anything else."""
    r = LineReader(bytes(data), path)
    line, w, text = r.take("counts", "'SceneObjects O DummeyObjects D'")
    if len(w) != 4 or w[0] != "SceneObjects" or w[2] != "DummeyObjects":
        raise FormatError(f"expected 'SceneObjects O DummeyObjects D', found {excerpt(text.strip())}",
                          path, line=line)
    declared = (integer(w[1], path, line, "object count", 0), integer(w[3], path, line, "dummy count", 0))
    items: List[DesItem] = []
    while not r.at_end():
        k = len(items)
        line, w, text = r.take(("obj", k), "an Object line")
        if w[0] != "Object" or len(w) < 2:
            raise FormatError(f"expected 'Object NAME', found {excerpt(text.strip())}", path, line=line)
        items.append(_item(r, k, line, text.strip().split(None, 1)[1]))
    r.finish()
    return DesFile(items, declared, r.kept)


def _f(x: float) -> str:
    s = f"{x:.3f}"
    return s if float(s) == x else repr(float(x))


def _p(x: float) -> str:
    s = f"{x:6.3f}"
    return s if float(s) == x else repr(float(x))


def serialize(obj: DesFile) -> bytes:
    """The text of ``obj``; for every game file, exactly the bytes it was read from."""
    kept = obj.kept or KeptLines()
    out: List[bytes] = []
    e = kept.emit
    if obj.kept is None:
        out += [b"# GModel Description File V1.0", b"# written by meteor-anim"]
    e(out, "counts", f"SceneObjects {obj.declared[0]} DummeyObjects {obj.declared[1]}")
    for k, it in enumerate(obj.items):
        if not it.name.strip() or any(c in it.name for c in "\r\n"):
            raise ValueError(f"item name {it.name!r} is empty or spans lines")
        vals = np.array(list(it.position) + list(it.quaternion) + list(it.texture_animation[1:]), float)
        if not np.isfinite(vals).all():
            raise ValueError(f"item {it.name!r} has values that are not finite")
        bad = [f for f in it.fields if f not in FIELDS]
        if bad or len(set(it.fields)) != len(it.fields):
            raise ValueError(f"item {it.name!r}: fields {it.fields!r} are not distinct fields of {FIELDS}")
        e(out, ("obj", k), f"Object {it.name}")
        e(out, ("{", k), "{")
        for head in it.fields:
            if head == "Position:":
                line = "  Position: " + " ".join(_p(x) for x in it.position)
            elif head == "Quaternion:":
                line = "  Quaternion: " + " ".join(_f(x) for x in it.quaternion)
            elif head == "TextureAnimation:":
                on, u, v = it.texture_animation
                line = f"  TextureAnimation: {int(on)} {_f(u)} {_f(v)}"
            else:
                line = "  Custom:"
            e(out, ("fld", k, head), line)
            if head == "Custom:":
                e(out, ("c{", k), "  {")
                for j, c in enumerate(it.custom):
                    if c != c.strip(" \t") or not c or c in ("{", "}") or c.startswith("#") or "\n" in c:
                        raise ValueError(f"Custom line {c!r} of {it.name!r} cannot be written as one line")
                    e(out, ("cl", k, j), f"    {c}")
                e(out, ("c}", k), "  }")
        e(out, ("}", k), "}")
    return kept.join(out)
