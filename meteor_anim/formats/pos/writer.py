"""The ``.pos`` writer: unedited poses as the bytes they were read from, edited ones in the
game's layout with their own keyword spellings and item order."""
from __future__ import annotations

import math
from typing import Callable, Dict, List, Optional, Sequence

from .._limits import MAX_ABS_FLOAT, MAX_INT
from ...errors import FormatError
from .data import Attack, Drag, NextPose, Pose, _POSE_ATTRS, PosFile, Segment
from .grammar import _ATTACK_WIDE, _BLOCKS, _color, _float, _int, _POSE_REFS, _POSE_SPEC, _Spec, _text, _WIDTH
from .parser import _header_lines, _parse

__all__ = ["serialize"]


def serialize(obj: PosFile) -> bytes:
    """Write a PosFile.  A pose that still equals the bytes it was read from is written
    as those bytes; any other pose in the game's layout, keeping the keyword spellings
    and item order it was read with (new items go after the old ones)."""
    if not isinstance(obj, PosFile):
        raise TypeError(f"serialize() needs a PosFile, not {type(obj).__name__}")
    if obj.newline not in ("\n", "\r\n"):
        raise ValueError(f"newline must be '\\n' or '\\r\\n', not {obj.newline!r}")
    nl = obj.newline.encode("ascii")
    out: List[bytes] = []
    head = obj._header_raw
    if head is not None and _header_lines(head) == [bytes(h) for h in obj.header]:
        if head:
            out.append(head)
    else:
        for h in obj.header:
            h = bytes(h)
            if (h.strip() and not h.lstrip().startswith(b"#")) or b"\n" in h:
                raise ValueError(f"header line {h!r} is not a comment line; it would not read back")
            out.append(h + nl)
    seen = set()
    for p in obj.poses:
        if not isinstance(p, Pose):
            raise TypeError(f"PosFile.poses holds {type(p).__name__}, not Pose")
        if isinstance(p.id, bool) or not isinstance(p.id, int) or not 0 <= p.id <= MAX_INT:
            raise ValueError(f"pose id {p.id!r} must be an integer in 0..{MAX_INT}")
        if p.id in seen:
            raise ValueError(f"duplicate pose id {p.id}")
        seen.add(p.id)
        if out and out[-1] and not out[-1].endswith(b"\n"):
            out.append(nl)
        layout = _layout(p)
        raw = p._raw if layout is not None and layout == p else None   # not None: _layout read it
        out.append(raw if raw is not None else _emit_pose(p, nl, layout))
        if p._trail:                  # blank or comment lines that followed the pose
            out.append(p._trail)
    return b"".join(out)


def _layout(p: Pose) -> Optional[Pose]:
    """The pose re-read from its original bytes with spellings and order recorded:
    equal to ``p`` means "unchanged, write the bytes"; else it styles the new text."""
    if p._raw is None:
        return None
    try:
        q = _parse(p._raw, None, record=True).poses
    except FormatError:
        return None
    if len(q) != 1:
        return None
    lay = q[0]
    read = p._name_read
    if read is not None and lay.name_raw == read[0]:
        # the name was decided with the whole file as context; the lone pose lacks it
        lay.name, lay.name_codec, lay._name_read = read[1], p.name_codec, read
    return lay


def _fmt_int(v, attr: str) -> str:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ValueError(f"{attr} must be an integer, not {v!r}")
    if not -MAX_INT <= v <= MAX_INT:
        raise ValueError(f"{attr} = {v} is out of range [{-MAX_INT}, {MAX_INT}]")
    if attr in _POSE_REFS and v >= 0:
        return f"{v:03d}"        # the game's files write pose numbers with three digits
    return str(v)


def _fmt_float(v, attr: str) -> str:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{attr} must be a number, not {v!r}")
    x = float(v)
    if not math.isfinite(x) or abs(x) > MAX_ABS_FLOAT:
        raise ValueError(f"{attr} = {v!r} is not a finite value within ±{MAX_ABS_FLOAT:g}")
    if x.is_integer():
        return str(int(x))
    return repr(x)               # shortest text that reads back to the same float


def _fmt_text(v, attr: str) -> str:
    s = str(v)
    if not s or any(ord(ch) > 255 or ch.isspace() or ch in '#{}"' for ch in s):
        raise ValueError(f"{attr} = {v!r}: must be one Latin-1 word without # {{ }} or quotes")
    return s


def _fmt_color(v, attr: str) -> str:
    try:
        r, g, b = v
    except (TypeError, ValueError):
        raise ValueError(f"{attr} must be three integers, not {v!r}") from None
    for c in (r, g, b):
        if isinstance(c, bool) or not isinstance(c, int) or not 0 <= c <= 255:
            raise ValueError(f"{attr} components must be integers in 0..255, not {v!r}")
    return f"{r},{g},{b}"


_FMT = {_int: _fmt_int, _float: _fmt_float, _text: _fmt_text, _color: _fmt_color}


def _word(keys: Optional[dict], canon: str, default: str) -> str:
    s = keys.get(canon) if keys else None
    return s.decode("latin-1") if isinstance(s, bytes) else default


def _emit_extra(lines: List[str], indent: str, key: str, value: str, width: int) -> None:
    base = key.split("#", 1)[0]
    if not base or not base.isascii() or any(ch.isspace() or ch in '{}"=,' for ch in base) \
            or base.lower() == "pose":
        raise ValueError(f"extra key {key!r} cannot be written as a key")
    if not isinstance(value, str) or any(ord(ch) > 255 for ch in value):
        raise ValueError(f"extra value for {key!r} must be Latin-1 text, not {value!r}")
    if value.startswith("{"):                      # an unknown block, kept as text
        lines.append(indent + base)
        vl = value.split("\n")
        lines.append(indent + vl[0])
        lines.extend(vl[1:])
    elif value:
        if "\n" in value or "\r" in value or "#" in value or "{" in value or "}" in value:
            raise ValueError(f"extra value for {key!r} must be one line without # {{ }}")
        lines.append(f"{indent}{base.ljust(width - 1)} {value}")
    else:
        lines.append(indent + base)


def _emit_bones(a: Attack, indent: str, lines: List[str], word: str) -> None:
    names = a.written_bones()
    if not names:
        return
    for n in names:
        if not isinstance(n, str) or any(ch in '"\n\r' or ord(ch) > 255 for ch in n) or not n.strip():
            raise ValueError(f"bone name {n!r} cannot be written")
    q = [f'"{n}"' for n in names]
    cont = indent + " " * (len(word) + 3)          # continuation lines align after "bone = "
    rows = [q[i:i + 3] for i in range(0, len(q), 3)]
    for r, row in enumerate(rows):
        text = ",".join(row) + ("," if r + 1 < len(rows) else "")
        lines.append((f"{indent}{word} = " if r == 0 else cont) + text)


def _emit_fields(obj, lay, spec: _Spec, kind: str, indent: str, lines: List[str],
                 blocks: Optional[Dict[str, Callable[[], bool]]] = None) -> None:
    """Emit the keys of ``obj``: first in the order ``lay`` (the same object as read
    from the file, or None) had them, then whatever is new in the game's canonical
    order (scalars, blocks, unknown keys)."""
    keys = lay._keys if lay is not None else None
    order = list(lay._order or []) if lay is not None else []
    width = _WIDTH[kind]
    extra = obj.extra
    done = set()
    done_extra = set()

    def scalar(canon: str) -> None:
        attr, conv, default = spec[canon]
        done.add(canon)
        v = getattr(obj, attr)
        if v is None:
            return
        w = 17 if kind == "attack" and canon in _ATTACK_WIDE else width
        lines.append(f"{indent}{_word(keys, canon, default).ljust(w - 1)} {_FMT[conv](v, attr)}")

    if kind == "attack" and "bone" not in order and "bones" not in order:
        _emit_bones(obj, indent, lines, "bone")    # the game's files list bones first
    for item in order:
        if isinstance(item, tuple):
            k = item[1]
            if k in extra and k not in done_extra:
                done_extra.add(k)
                _emit_extra(lines, indent, k, extra[k], width)
        elif item in spec:
            if item not in done:
                scalar(item)
        elif item in ("bone", "bones"):
            _emit_bones(obj, indent, lines, _word(keys, item, "bone"))
        elif blocks is not None and item in blocks:
            blocks[item]()
    for canon in spec:
        if canon not in done:
            scalar(canon)
    if blocks is not None:
        for tag in ("seg", "attack", "drag", "nextpose"):
            while blocks[tag]():
                pass
    for k, v in extra.items():
        if k not in done_extra:
            _emit_extra(lines, indent, k, v, width)


def _emit_block(obj, lay, kind: str, lines: List[str]) -> None:
    _, spec, default = _BLOCKS[kind]
    if lay is not None and lay._keys and not _BLOCKS[_word(lay._keys, "", default).lower()][0] == kind:
        lay = None                                 # a Blend turned into an Action: default style
    lines.append("  " + _word(lay._keys if lay is not None else None, "", default))
    lines.append("  {")
    _emit_fields(obj, lay, spec, kind, "    ", lines)
    lines.append("  }")


def _emit_pose(p: Pose, nl: bytes, lay: Optional[Pose] = None) -> bytes:
    """One pose in the game's layout (styled after ``lay``, its original, if given)."""
    kw = _word(lay._keys if lay is not None else None, "pose", "Pose")
    nm = p.written_name()
    if nm is None:
        head = f"{kw} {p.id}".encode("ascii")
    else:
        if b"\n" in nm or b"\r" in nm:
            raise ValueError(f"pose {p.id}: the name contains a line break")
        head = f"{kw} {p.id:<3}     #".encode("ascii") + nm
    has_content = (any(getattr(p, a) is not None for a in _POSE_ATTRS) or p.segments
                   or p.attacks or p.drags or p.next_poses or p.extra)
    if not has_content:
        return head + nl + b"{}" + nl
    lines: List[str] = ["{"]
    mine: Dict[str, Sequence[object]] = {"seg": p.segments, "attack": p.attacks, "drag": p.drags,
                                         "nextpose": p.next_poses}
    theirs: Optional[Dict[str, Sequence[object]]] = {"seg": lay.segments, "attack": lay.attacks, "drag": lay.drags,
              "nextpose": lay.next_poses} if lay is not None else None
    pos = dict.fromkeys(mine, 0)
    want = {"attack": Attack, "drag": Drag, "nextpose": NextPose}

    def emitter(tag: str) -> Callable[[], bool]:
        def go() -> bool:
            k = pos[tag]
            if k >= len(mine[tag]):
                return False
            pos[tag] = k + 1
            o = mine[tag][k]
            ol = theirs[tag][k] if theirs is not None and k < len(theirs[tag]) else None
            if tag == "seg":
                if not isinstance(o, Segment) or o.kind not in ("blend", "action"):
                    raise ValueError(f"pose {p.id}: segments must be Segment('blend'|'action', ...)")
                if o.start is None or o.end is None:
                    raise ValueError(f"pose {p.id}: a {o.kind} segment needs start and end")
                _emit_block(o, ol, o.kind, lines)
            else:
                if not isinstance(o, want[tag]):
                    raise ValueError(f"pose {p.id}: {type(o).__name__} in the {tag} list")
                _emit_block(o, ol, tag, lines)
            return True
        return go

    _emit_fields(p, lay, _POSE_SPEC, "pose", "  ", lines, {t: emitter(t) for t in mine})
    lines.append("}")
    try:
        body = nl.decode("ascii").join(lines).encode("latin-1")
    except UnicodeEncodeError as e:
        raise ValueError(f"pose {p.id}: text outside Latin-1 cannot be written ({e})") from None
    return head + nl + body + nl
