"""The ``.bnc`` skeleton (text): bones and dummies with their rest transforms.

Grammar (keywords case-insensitive, any whitespace between tokens, braces may share a
line with anything)::

    file     := header counts bone* dummy*
    header   := ( "#" comment-line | blank-line )*
    counts   := "Bones" [":"] INT  ("Dummey" | "Dummy") [":"] INT
    bone     := "bone" NAME "{" "parent" REF  "pivot" F F F  "quaternion" F F F F  "children" INT "}"
    dummy    := ("Dummey" | "Dummy") NAME "{" "parent" REF  "pivot" F F F  "quaternion" F F F F "}"
    REF      := NAME | "NULL" | "b"N | "d"N

Inside a block the fields may come in any order; each must appear exactly once.
A reference resolves, in this order, to: a node with exactly that name; the scene
root for ``NULL``; the N-th bone for ``bN``; the N-th dummy for ``dN`` (0-based, file
order).  A node may not be called ``NULL``.  ``#`` starts a comment anywhere; comments
after the counts line are not kept by the writer.

Text is handled as latin-1 so that every byte of a name or header line round trips.
The writer reproduces the game exporter's layout (see :func:`serialize`); for the
game's ``P0.bnc`` and ``P1.bnc`` its output is byte-identical to the input.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ._text import Line, TextCursor, detect_newline, format_float
from ..errors import FormatError, PathArg, excerpt

__all__ = ["BncFile", "FILE_TYPE", "parse", "serialize", "resolve_parent",
           "MAX_NODES", "MAX_HEADER_LINES", "ROOT"]

#: Parent index meaning "no parent" (the scene root).
ROOT = -1
#: More nodes than this is not a game skeleton (the game's have 36).
MAX_NODES = 1 << 16
#: Comment/blank lines kept before the counts line (the game's files have 3; each kept
#: line costs ~60 bytes, so an unbounded header could be a memory attack).
MAX_HEADER_LINES = 10000
#: ``children`` is stored as int32.
_INT32_MAX = (1 << 31) - 1

_INDEX_REF = re.compile(r"^([bBdD])(\d+)$")
_BRACE_PARTS = re.compile(r"[{}]|[^{}]+")
_COUNTS = re.compile(
    r"^\s*(?P<bl>bones?(?:\s*:)?)\s*(?P<b>[^\s:]+)\s+(?P<dl>dumm(?:e?y|ies)(?:\s*:)?)\s*(?P<d>[^\s:]+)\s*$",
    re.IGNORECASE)
_DUMMY_KEYWORDS = ("dummey", "dummy")


@dataclass(eq=False)
class BncFile:
    """A parsed ``.bnc``.  Nodes are the bones (0..B-1) then the dummies (B..B+D-1)."""

    bone_names: List[str]
    dummy_names: List[str]
    #: Parent of each node as written: a name, ``NULL``, ``bN`` or ``dN``.
    parent_refs: List[str]
    #: (B+D,) int32 index of each node's parent in node order; -1 (:data:`ROOT`) = scene root.
    parents: np.ndarray
    #: (B+D, 3) float64 local rest translation (``pivot``).
    translations: np.ndarray
    #: (B+D, 4) float64 local rest rotation ``w x y z`` (``quaternion``), as written (not normalised).
    rotations: np.ndarray
    #: (B,) int32 ``children`` count of each bone, as written (not checked against the tree).
    children: np.ndarray
    #: Lines before the counts line (comments, blank lines), verbatim, without EOL.
    header: List[str] = field(default_factory=list)
    #: The input's line ending, kept by the writer.
    newline: str = "\n"
    #: Spelling of the counts line's labels as written (``Bones:``, ``Dummey:`` sic).
    bones_label: str = "Bones:"
    dummies_label: str = "Dummey:"
    #: Spelling of the block keywords as written (first block of each kind).
    bone_keyword: str = "bone"
    dummy_keyword: str = "Dummey"
    #: Whether the file ends with a line ending.
    final_newline: bool = True

    def __post_init__(self) -> None:
        self.bone_names = list(self.bone_names)
        self.dummy_names = list(self.dummy_names)
        self.parent_refs = list(self.parent_refs)
        self.header = list(self.header)
        n = len(self.bone_names) + len(self.dummy_names)
        self.parents = np.asarray(self.parents, dtype=np.int32).reshape(n)
        self.translations = np.asarray(self.translations, dtype=np.float64).reshape(n, 3)
        self.rotations = np.asarray(self.rotations, dtype=np.float64).reshape(n, 4)
        self.children = np.asarray(self.children, dtype=np.int32).reshape(len(self.bone_names))
        if len(self.parent_refs) != n:
            raise ValueError(f"{len(self.parent_refs)} parent_refs for {n} nodes")

    # sizes ---------------------------------------------------------------------
    @property
    def num_bones(self) -> int:
        return len(self.bone_names)

    @property
    def num_dummies(self) -> int:
        return len(self.dummy_names)

    @property
    def num_nodes(self) -> int:
        return len(self.bone_names) + len(self.dummy_names)

    @property
    def names(self) -> List[str]:
        """Bone names then dummy names: the name of every node in node order."""
        return self.bone_names + self.dummy_names

    def index(self, name: str) -> int:
        """Node index of ``name`` (bones first, then dummies); KeyError if absent."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(name) from None

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, BncFile):
            return NotImplemented
        return (self.bone_names == other.bone_names
                and self.dummy_names == other.dummy_names
                and self.parent_refs == other.parent_refs
                and np.array_equal(self.parents, other.parents)
                and np.array_equal(self.translations, other.translations)
                and np.array_equal(self.rotations, other.rotations)
                and np.array_equal(self.children, other.children)
                and self.header == other.header
                and self.newline == other.newline
                and self.bones_label == other.bones_label
                and self.dummies_label == other.dummies_label
                and self.bone_keyword == other.bone_keyword
                and self.dummy_keyword == other.dummy_keyword
                and self.final_newline == other.final_newline)

    __hash__ = None  # type: ignore[assignment]

    # construction ----------------------------------------------------------------
    @classmethod
    def build(cls, bone_names: Sequence[str], dummy_names: Sequence[str], parents: Sequence[int],
              translations, rotations, children=None, *, header: Sequence[str] = (),
              newline: str = "\n") -> "BncFile":
        """Make a file from a tree, writing parent references the way the game's exporter
        does: a bone's parent by name, a dummy's parent as ``bN``/``dN``, the root as ``NULL``.
        ``children`` defaults to the number of bone children of each bone."""
        bone_names, dummy_names = list(bone_names), list(dummy_names)
        nb = len(bone_names)
        names = bone_names + dummy_names
        par = np.asarray(parents, dtype=np.int64).reshape(len(names))
        refs = []
        for i, p in enumerate(par.tolist()):
            if p == ROOT:
                refs.append("NULL")
            elif not 0 <= p < len(names):
                raise ValueError(f"node {i}: parent index {p} out of range")
            elif i < nb:
                refs.append(names[p])
            else:
                refs.append(f"b{p}" if p < nb else f"d{p - nb}")
        if children is None:
            children = np.bincount(par[:nb][par[:nb] >= 0], minlength=len(names))[:nb] \
                if nb else np.zeros(0, np.int32)
        obj = cls(bone_names, dummy_names, refs, par, translations, rotations, children,
                  header=list(header), newline=newline)
        _check_tree(obj)
        return obj


FILE_TYPE = BncFile


# ---------------------------------------------------------------------------------
# reading

def resolve_parent(ref: str, name_to_index: Dict[str, int], num_bones: int, num_dummies: int
                   ) -> Optional[int]:
    """Node index a parent reference names, :data:`ROOT` for NULL, or None if it names nothing."""
    i = name_to_index.get(ref)
    if i is not None:
        return i
    if ref.upper() == "NULL":
        return ROOT
    m = _INDEX_REF.match(ref)
    if m:
        n = int(m.group(2))
        if m.group(1) in "bB":
            return n if n < num_bones else None
        return num_bones + n if n < num_dummies else None
    return None


class _Tokens:
    """Whitespace/brace-split tokens of the body, each with its line number.

    Streamed one line at a time: only the current line's tokens are held, so a body of a
    million ``{`` costs no more memory than the file itself (a list of every token would
    take ~60 bytes per token)."""

    def __init__(self, cur: TextCursor, start: int) -> None:
        self.cur = cur
        self._lines = cur.lines
        self._j = start                     # next line to split
        self._buf: List[str] = []           # tokens of the current line, reversed
        self._line = 0
        self.last_line = cur.lines[-1].number if cur.lines else 1

    def _fill(self) -> bool:
        while not self._buf:
            if self._j >= len(self._lines):
                return False
            ln = self._lines[self._j]
            self._j += 1
            toks: List[str] = []
            for t in ln.tokens:
                if "{" in t or "}" in t:
                    parts = _BRACE_PARTS.findall(t)
                    if toks:
                        toks.extend(parts)
                    else:
                        toks = parts    # no second copy of a long run of braces
                else:
                    toks.append(t)
            toks.reverse()
            self._buf = toks
            self._line = ln.number
        return True

    def peek(self) -> Optional[Tuple[str, int]]:
        return (self._buf[-1], self._line) if self._fill() else None

    def next(self, what: str) -> Tuple[str, int]:
        if not self._fill():
            raise self.cur.error(f"unexpected end of file, expected {what}", self.last_line)
        return self._buf.pop(), self._line


def _float(cur: TextCursor, tok: str, line: int, what: str) -> float:
    return cur.float_(tok, Line(line, b"", []), what)


def _error(cur: TextCursor, reason: str, line: int) -> FormatError:
    return FormatError(reason, cur.path, line=line)


def _parse_block(cur: TextCursor, tk: _Tokens, is_bone: bool, kw: str, kw_line: int):
    kind = "bone" if is_bone else "Dummey"
    name, name_line = tk.next(f"a {kind} name")
    if name in ("{", "}"):
        raise _error(cur, f"expected a {kind} name after {kw!r}, found {excerpt(name)}", name_line)
    tok, line = tk.next("'{'")
    if tok != "{":
        raise _error(cur, f"expected '{{' after {kind} {name!r}, found {excerpt(tok)}", line)
    fields: Dict[str, object] = {}
    needed = ("parent", "pivot", "quaternion", "children") if is_bone else ("parent", "pivot", "quaternion")
    while True:
        tok, line = tk.next(f"'}}' closing {kind} {name!r}")
        key = tok.lower()
        if tok == "}":
            break
        if key not in needed:
            if key in ("parent", "pivot", "quaternion", "children"):
                raise _error(cur, f"{tok!r} is not allowed in a {kind} block ({name!r})", line)
            raise _error(cur, f"expected one of {', '.join(needed)} or '}}' in {kind} {name!r}, "
                              f"found {excerpt(tok)}", line)
        if key in fields:
            raise _error(cur, f"{kind} {name!r} has a second {tok!r}", line)
        if key == "parent":
            ref, rline = tk.next("a parent reference")
            if ref in ("{", "}"):
                raise _error(cur, f"expected a parent reference, found {excerpt(ref)}", rline)
            fields[key] = (ref, rline)
        elif key in ("pivot", "quaternion"):
            n = 3 if key == "pivot" else 4
            vals: List[float] = []
            for _ in range(n):
                v, vline = tk.next(f"{n} numbers after {tok!r}")
                if v in ("{", "}") or v.lower() in needed:
                    raise _error(cur, f"{tok!r} needs {n} numbers, found {len(vals)}", vline)
                vals.append(_float(cur, v, vline, f"{key} value"))
            fields[key] = vals
        else:  # children
            v, vline = tk.next("a children count")
            fields[key] = cur.int_(v, Line(vline, b"", []), "children count", 0, _INT32_MAX)
    missing = [k for k in needed if k not in fields]
    if missing:
        raise _error(cur, f"{kind} {name!r} has no {', '.join(missing)}", line)
    return name, name_line, fields


def parse(data: bytes, path: PathArg = None) -> BncFile:
    """Parse the bytes of a ``.bnc`` file.  Raises :class:`FormatError` (with the line) on any
    malformed input; see the module docstring for the grammar."""
    cur = TextCursor(data, path, comment=b"#")
    if not cur.lines:
        raise FormatError("empty file: expected a 'Bones: N Dummey: M' line", path, line=1)
    counts = cur.lines[0]
    if counts.number - 1 > MAX_HEADER_LINES:
        raise cur.error(f"{counts.number - 1} lines before the counts line (limit {MAX_HEADER_LINES})",
                        counts)
    # split only the header: splitting the whole file would hold every line at once
    head_end = 0
    for _ in range(counts.number - 1):
        head_end = data.index(b"\n", head_end) + 1
    header = [(ln[:-1] if ln.endswith(b"\r") else ln).decode("latin-1")
              for ln in data[:head_end].split(b"\n")[:counts.number - 1]]
    m = _COUNTS.match(counts.raw.split(b"#", 1)[0].decode("latin-1"))
    if not m:
        raise cur.error(f"expected 'Bones: N Dummey: M', found {excerpt(counts.raw.decode('latin-1').strip())}",
                        counts)
    nb = cur.int_(m.group("b"), counts, "bone count", 0, MAX_NODES)
    nd = cur.int_(m.group("d"), counts, "dummy count", 0, MAX_NODES)

    tk = _Tokens(cur, 1)
    # Nothing is sized from the counts: blocks are collected as they are found (at most
    # one more than the counts promise) and the counts are compared with what was found.
    bones: list = []
    dummies: list = []
    bone_kw: Optional[str] = None
    dummy_kw: Optional[str] = None
    while tk.peek() is not None:
        kw, kw_line = tk.next("a block")
        low = kw.lower()
        if low == "bone":
            if dummies:
                raise _error(cur, "bone block after the Dummey blocks (bones must come first)", kw_line)
            bone_kw = bone_kw or kw
            bones.append(_parse_block(cur, tk, True, kw, kw_line))
        elif low in _DUMMY_KEYWORDS:
            dummy_kw = dummy_kw or kw
            dummies.append(_parse_block(cur, tk, False, kw, kw_line))
        else:
            raise _error(cur, f"expected 'bone' or 'Dummey', found {excerpt(kw)}", kw_line)
        if len(bones) > nb or len(dummies) > nd:
            break  # reported just below, at the count line
    if len(bones) != nb or len(dummies) != nd or tk.peek() is not None:
        raise cur.error(f"counts line says {nb} bones and {nd} dummies, but the file has "
                        f"{len(bones)}{'+' if len(bones) > nb else ''} bone blocks and "
                        f"{len(dummies)}{'+' if len(dummies) > nd else ''} Dummey blocks", counts)

    nodes = bones + dummies
    name_to_index: Dict[str, int] = {}
    for i, (name, line, _f) in enumerate(nodes):
        if name.upper() == "NULL":
            raise _error(cur, f"a node may not be named {name!r} (it means the scene root)", line)
        if name in name_to_index:
            first = nodes[name_to_index[name]][1]
            raise _error(cur, f"duplicate name {name!r} (first used on line {first})", line)
        name_to_index[name] = i

    n = len(nodes)
    parents = np.empty(n, dtype=np.int32)
    refs: List[str] = []
    ref_lines: List[int] = []
    for i, (name, _line, f) in enumerate(nodes):
        ref, rline = f["parent"]
        p = resolve_parent(ref, name_to_index, nb, nd)
        if p is None:
            m2 = _INDEX_REF.match(ref)
            if m2:
                kind, count = ("bone", nb) if m2.group(1) in "bB" else ("dummy", nd)
                raise _error(cur, f"parent {ref!r} of {name!r}: {kind} index {m2.group(2)} is out of "
                                  f"range (the file has {count} {kind}s)", rline)
            raise _error(cur, f"parent {ref!r} of {name!r} is not a bone or dummy name, NULL, bN or dN",
                         rline)
        parents[i] = p
        refs.append(ref)
        ref_lines.append(rline)

    obj = BncFile(
        bone_names=[b[0] for b in bones],
        dummy_names=[d[0] for d in dummies],
        parent_refs=refs,
        parents=parents,
        translations=np.array([f["pivot"] for _, _, f in nodes], dtype=np.float64).reshape(n, 3),
        rotations=np.array([f["quaternion"] for _, _, f in nodes], dtype=np.float64).reshape(n, 4),
        children=np.array([f["children"] for _, _, f in bones], dtype=np.int32).reshape(nb),
        header=header,
        newline=detect_newline(data),
        bones_label=m.group("bl"),
        dummies_label=m.group("dl"),
        bone_keyword=bone_kw or "bone",
        dummy_keyword=dummy_kw or "Dummey",
        final_newline=data.endswith(b"\n"),
    )
    _check_tree(obj, cur, ref_lines)
    return obj


def _check_tree(obj: BncFile, cur: Optional[TextCursor] = None, ref_lines: Optional[List[int]] = None) -> None:
    """Every parent chain must end at the root: report the first node (file order) on a cycle."""
    par = obj.parents.tolist()
    n = len(par)
    state = [0] * n  # 0 unvisited, 1 on the current path, 2 reaches the root
    for start in range(n):
        path = []
        i = start
        while i != ROOT and state[i] == 0:
            state[i] = 1
            path.append(i)
            i = par[i]
            if i != ROOT and not 0 <= i < n:
                raise ValueError(f"parent index {i} out of range")
        if i != ROOT and state[i] == 1:
            cycle = path[path.index(i):]
            first = min(cycle)
            names = obj.names
            chain = " -> ".join(names[j] for j in cycle + [cycle[0]])
            reason = f"parent references form a cycle: {chain}"
            if cur is not None and ref_lines is not None:
                raise FormatError(reason, cur.path, line=ref_lines[first])
            raise ValueError(reason)
        for j in path:
            state[j] = 2


# ---------------------------------------------------------------------------------
# writing

def _pivot(vals) -> str:
    return " ".join(format_float(float(v), 3).rjust(6) for v in vals)


def _quat(vals) -> str:
    return " ".join(format_float(float(v), 5) for v in vals)


def serialize(obj: BncFile) -> bytes:
    """Write the game exporter's layout: ``{`` and ``}`` on their own lines, fields indented by
    two spaces, pivots with 3 decimals right-aligned in 6 columns (dummy pivots one column
    further right), quaternions with 5 decimals; values that 3 or 5 decimals cannot hold
    exactly are written in full so that reading back gives the same numbers.

    Parent references are written as they are in ``parent_refs``; each must resolve to the
    index in ``parents`` (ValueError otherwise), so an edited tree cannot be written stale.
    """
    nb, nd = obj.num_bones, obj.num_dummies
    names = obj.names
    name_to_index: Dict[str, int] = {}
    for i, nm in enumerate(names):
        if not nm or any(c.isspace() or c in "{}#" for c in nm) or nm.upper() == "NULL":
            raise ValueError(f"node {i}: name {nm!r} cannot be written (empty, NULL, or has "
                             f"whitespace, braces or '#')")
        if nm in name_to_index:
            raise ValueError(f"duplicate node name {nm!r}")
        name_to_index[nm] = i
    for i, ref in enumerate(obj.parent_refs):
        if resolve_parent(ref, name_to_index, nb, nd) != int(obj.parents[i]):
            raise ValueError(f"node {names[i]!r}: parent reference {ref!r} does not resolve to "
                             f"parent index {int(obj.parents[i])}; update parent_refs too")
    for h in obj.header:
        s = h.strip()
        if s and not s.startswith("#"):
            raise ValueError(f"header line {h!r} is not a comment")
    _check_tree(obj)

    out: List[str] = list(obj.header)
    out.append(f"{obj.bones_label} {nb} {obj.dummies_label} {nd}")
    tr, rot, refs = obj.translations, obj.rotations, obj.parent_refs
    for i in range(nb):
        out += [f"{obj.bone_keyword} {names[i]}", "{",
                f"  parent {refs[i]}",
                f"  pivot {_pivot(tr[i])}",
                f"  quaternion {_quat(rot[i])}",
                f"  children {int(obj.children[i])}",
                "}"]
    for i in range(nb, nb + nd):
        out += [f"{obj.dummy_keyword} {names[i]}", "{",
                f"  parent {refs[i]}",
                f"  pivot  {_pivot(tr[i])}",
                f"  quaternion {_quat(rot[i])}",
                "}"]
    text = obj.newline.join(out)
    if obj.final_newline:
        text += obj.newline
    try:
        return text.encode("latin-1")
    except UnicodeEncodeError as e:
        raise ValueError(f"text outside latin-1 cannot be written to a .bnc: {e}") from None
