"""The ``.pos`` parser: a fast path for plain ``Key value`` lines and a careful tokenizer for
the rest, sharing one state machine (no recursion; every error names its line)."""
from __future__ import annotations

from array import array
from itertools import accumulate, islice
from typing import Any, Callable, Dict, List, Literal, Optional, Tuple, Union

from .._limits import MAX_ABS_FLOAT, MAX_INT, MAX_LINE_BYTES
from ...errors import FormatError, PathArg
from .data import Attack, Drag, NextPose, Pose, PosFile, Segment
from .grammar import (_ACTION_SPEC, _ATTACK_SPEC, _BLEND_SPEC, _BLOCKS, _CAREFUL, _DRAG_SPEC, _NEXT_SPEC,
                      _POSE_SPEC, MAX_BONES, MAX_DEPTH, MAX_FILE_BYTES, _Bad, _color, _float, _int, _show, _text)
from .names import _decode

__all__ = ["parse"]

_FAST = True  # the inline fast path; tests switch it off to cross-check the general path


def parse(data: bytes, path: PathArg = None) -> PosFile:
    """Parse the bytes of a .pos file.  Raises FormatError naming the line on bad input."""
    return _parse(data, path, record=False)


def _parse(data: bytes, path: PathArg, record: bool) -> PosFile:
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError(f"parse() needs bytes, not {type(data).__name__}")
    data = bytes(data)
    if len(data) > MAX_FILE_BYTES:
        raise FormatError(f"file is {len(data)} bytes; a .pos file is at most {MAX_FILE_BYTES}", path)
    parser = _Parser(data, path, record)
    if max(map(len, parser.lines)) > MAX_LINE_BYTES:
        raise FormatError(f"line is longer than {MAX_LINE_BYTES} bytes", path,
                          line=next(i for i, ln in enumerate(parser.lines) if len(ln) > MAX_LINE_BYTES) + 1)
    return parser.run()


_K_INT, _K_FLOAT, _K_TEXT, _K_OTHER = range(4)
_CONV_KIND = {_int: _K_INT, _float: _K_FLOAT, _text: _K_TEXT, _color: _K_OTHER}
_SPECS = {"pose": _POSE_SPEC, "blend": _BLEND_SPEC, "action": _ACTION_SPEC,
          "attack": _ATTACK_SPEC, "drag": _DRAG_SPEC, "nextpose": _NEXT_SPEC}
# raw key token as spelled -> (attribute, converter kind, converter) or False, per block
# kind.  Shared by all parses (bounded), so the hot loop does one lookup per line.
_FastEntry = Union[Tuple[str, int, Callable[[bytes], Any]], Literal[False]]
_FAST_SPECS: Dict[str, Dict[bytes, _FastEntry]] = {k: {} for k in _SPECS}
_BLOCK_WORDS: Dict[bytes, Union[str, Literal[False]]] = {}   # raw token -> canonical block keyword or False


def _fast_entry(kind: str, tok: bytes) -> _FastEntry:
    ent = _SPECS[kind].get(tok.decode("latin-1").lower())
    val: _FastEntry = (ent[0], _CONV_KIND[ent[1]], ent[1]) if ent is not None else False
    cache = _FAST_SPECS[kind]
    if len(cache) < 512:
        cache[tok] = val
    return val


def _block_word(tok: bytes) -> Union[str, Literal[False]]:
    c = tok.decode("latin-1").lower()
    val: Union[str, Literal[False]] = c if c in _BLOCKS else False
    if len(_BLOCK_WORDS) < 512:
        _BLOCK_WORDS[tok] = val
    return val


_bone_cache: Dict[Tuple[bytes, bool], Optional[List[str]]] = {}


def _bone_line(line: bytes, key_line: bool) -> Optional[List[str]]:
    """Names of a bone-list line in the usual shape (``bone = "a", "b",`` or a
    continuation ``"c","d"``), or None when the general path must look at it.
    The same few lines recur hundreds of times, hence the (bounded) cache."""
    key = (line, key_line)
    try:
        return _bone_cache[key]
    except KeyError:
        pass
    res = _bone_line_uncached(line, key_line)
    if len(_bone_cache) < 4096 and len(line) < 512:
        _bone_cache[key] = res
    return res


def _bone_line_uncached(line: bytes, key_line: bool) -> Optional[List[str]]:
    parts = line.split(b'"')
    if len(parts) < 3 or not len(parts) & 1:
        return None
    head = parts[0].strip()
    if key_line:
        if head[-1:] != b"=" or head[:-1].rstrip().lower() not in (b"bone", b"bones"):
            return None
    elif head:
        return None
    tail = parts[-1].strip()
    if tail and tail != b",":
        return None
    names = parts[1::2]
    for sep in parts[2:-1:2]:
        if sep.strip() != b",":
            return None
    out = []
    for n in names:
        if not n.strip() or b"#" in n or b"{" in n or b"}" in n or b"\r" in n:
            return None
        out.append(n.decode("latin-1"))
    return out


# parser states (the two hot ones first, so "state <= _IN_BLOCK" tests both)
_IN_POSE, _IN_BLOCK, _TOP, _POSE_OPEN, _BLOCK_OPEN, _MAYBE_OPEN, _RAW = range(7)


class _Ctx:
    """The pose or block whose keys are being read."""

    __slots__ = ("kind", "vals", "extra", "fs", "keys", "order", "bones", "line", "word", "xn")

    def __init__(self, kind: str, line: int, word: bytes, record: bool) -> None:
        self.kind = kind
        self.vals: dict = {}
        self.extra: Dict[str, str] = {}
        self.fs = _FAST_SPECS[kind]
        self.keys: Optional[dict] = {"": word} if record else None  # "" = keyword as written
        self.order: Optional[list] = [] if record else None
        self.bones: List[str] = []
        self.line = line
        self.word = word
        self.xn: Dict[str, int] = {}    # next "#n" to try per repeated unknown key


class _Source:
    """The bytes a PosFile was read from, with line offsets computed on first use
    (only the writer needs them, so parsing does not pay for them)."""

    __slots__ = ("data", "nlines", "starts")

    def __init__(self, data: bytes, nlines: int) -> None:
        self.data = data
        self.nlines = nlines
        self.starts: Optional[array] = None

    def offset(self, i: int) -> int:
        """Byte offset where line ``i`` (0-based) starts; the end of the data past the last."""
        if i >= self.nlines:
            return len(self.data)
        if self.starts is None:
            st = array("q", [0])
            st.extend(accumulate(n + 1 for n in map(len, self.data.split(b"\n"))))
            self.starts = st
        return self.starts[i]


_NO_PENDING: Tuple[str, bytes, int] = ("", b"", 0)   # Parser.pending when nothing awaits '{'


class _Parser:
    """One parse.  ``run`` holds the hot loop; ``feed`` is the general token processor
    for every line the fast path does not take.  Values are collected in a dict per
    pose/block (``_Ctx``) and the dataclass is built when its block closes.  The hot
    loop keeps state and context in locals and syncs them around every slow call.

    With ``record`` the keyword spellings and item order are stored on the objects
    (``_keys``/``_order``) so the writer can regenerate an edited pose in its own style;
    recording turns the fast path off."""

    def __init__(self, data: bytes, path: PathArg, record: bool = False) -> None:
        self.data = data
        self.path = path
        self.record = record
        self.lines = data.split(b"\n")
        self.state = _TOP
        self.poses: List[Pose] = []
        self.ids: Dict[int, int] = {}           # id -> line of its Pose header
        self.spans: List[Tuple[int, int]] = []  # (header line index, closing line index)
        # the pose being read
        self.pose_id = -1
        self.pose_name: Tuple = (None, None, None, False)
        self.ambiguous: List[int] = []          # poses whose name needs the file's context
        self.pose_idx = 0
        self.pctx = _Ctx("pose", 0, b"Pose", record)
        self.segs: list = []
        self.attacks: list = []
        self.drags: list = []
        self.nexts: list = []
        self.ctx = self.pctx                    # the pose or block receiving keys
        self.pending: Tuple[str, bytes, int] = _NO_PENDING  # (canon, spelled, line) awaiting '{'
        self.ret = _IN_POSE                     # state to return to after _MAYBE_OPEN / _RAW
        self.raw_depth = 0
        self.raw_key = ""
        self.raw_line = 0
        self.raw_open = (0, 0)                  # (line, column) of an unknown block's '{'
        self.bone_cont = False                  # an Attack bone list may continue here

    # -- helpers -----------------------------------------------------------------------
    def err(self, reason: str, line: int) -> FormatError:
        return FormatError(reason, self.path, line=line)

    def where(self) -> str:
        p = f"pose {self.pose_id}" if self.pose_id >= 0 else "the file"
        return p if self.ctx.kind == "pose" else f"the {self.ctx.kind} block of {p}"

    def dup(self, key: bytes, no: int) -> FormatError:
        return self.err(f"{key.decode('latin-1')!r} given twice in {self.where()}", no)

    # -- main loop -----------------------------------------------------------------------
    def run(self) -> PosFile:
        IN_POSE, IN_BLOCK, TOP, POSE_OPEN, BLOCK_OPEN = _IN_POSE, _IN_BLOCK, _TOP, _POSE_OPEN, _BLOCK_OPEN
        if not (_FAST and not self.record):
            for idx, line in enumerate(self.lines):
                toks = line.split()
                if toks:
                    if self.state == TOP and toks[0].lower() == b"pose":
                        self.pose_header(line, idx, toks)
                    else:
                        self.careful(line, idx)
            return self.finish()
        block_words = _BLOCK_WORDS
        K_INT, K_FLOAT, K_TEXT = _K_INT, _K_FLOAT, _K_TEXT
        max_int, min_int, max_float = MAX_INT, -MAX_INT, MAX_ABS_FLOAT
        bad = _Bad
        Ctx = _Ctx
        build = self.build
        state = self.state
        ctx = self.ctx
        vals = ctx.vals
        fs = ctx.fs
        bone_cont = False
        lines = self.lines
        for idx, toks in enumerate(map(bytes.split, lines)):
            if not toks:
                continue
            if state <= IN_BLOCK:
                t0 = toks[0]
                n = len(toks)
                if n == 2:
                    ent = fs.get(t0)
                    if ent is None:
                        ent = _fast_entry(ctx.kind, t0)
                    if ent:
                        attr, ck, conv = ent
                        tok = toks[1]
                        v: Union[int, float, str, None] = None
                        if ck == K_INT:
                            try:
                                v = int(tok)   # also takes "+5", "-5"; "1_0" is refused below
                            except ValueError:
                                pass
                            else:
                                if v > max_int or v < min_int or 95 in tok:   # 95: "_"
                                    v = None
                        elif ck == K_FLOAT:
                            try:
                                v = float(tok)
                            except ValueError:
                                pass
                            else:
                                if not abs(v) <= max_float or 95 in tok:
                                    v = None
                        elif ck == K_TEXT:
                            if not (35 in tok or 123 in tok or 125 in tok or 34 in tok):   # # { } "
                                v = tok.decode("latin-1")
                        else:
                            try:
                                v = conv(tok)
                            except bad:
                                pass
                        if v is not None:
                            if attr in vals:
                                self.ctx = ctx
                                raise self.dup(t0, idx + 1)
                            vals[attr] = v
                            bone_cont = False
                            continue
                elif n == 1:
                    if t0 == b"}":
                        if state == IN_BLOCK:
                            build(ctx, idx + 1)
                            ctx = self.pctx
                            vals = ctx.vals
                            fs = ctx.fs
                            state = IN_POSE
                        else:
                            self.close_pose(idx + 1)
                            state = TOP
                        bone_cont = False
                        continue
                    if state == IN_POSE:
                        c = block_words.get(t0)
                        if c is None:
                            c = _block_word(t0)
                        if c:
                            self.pending = (c, t0, idx + 1)
                            state = BLOCK_OPEN
                            continue
                if state == IN_BLOCK and ctx.kind == "attack":
                    c0 = t0[0]
                    if (c0 == 34 and bone_cont) or ((c0 == 98 or c0 == 66) and not ctx.bones):  # '"' 'b' 'B'
                        names = _bone_line(lines[idx], c0 != 34)
                        if names is not None and len(ctx.bones) + len(names) <= MAX_BONES:
                            ctx.bones.extend(names)
                            bone_cont = True
                            continue
            elif state == BLOCK_OPEN:
                if len(toks) == 1 and toks[0] == b"{":
                    c, word, kline = self.pending
                    ctx = Ctx(c, kline, word, False)
                    vals = ctx.vals
                    fs = ctx.fs
                    state = IN_BLOCK
                    bone_cont = False
                    continue
            elif state == POSE_OPEN and len(toks) == 1 and (toks[0] == b"{" or toks[0] == b"{}"):
                ctx = self.pctx
                vals = ctx.vals
                fs = ctx.fs
                if toks[0] == b"{}":
                    self.close_pose(idx + 1)
                    state = TOP
                else:
                    state = IN_POSE
                continue
            # the general path
            self.state = state
            self.ctx = ctx
            self.bone_cont = bone_cont
            if state == TOP and toks[0].lower() == b"pose":
                self.pose_header(lines[idx], idx, toks)
            else:
                self.careful(lines[idx], idx)
            state = self.state
            ctx = self.ctx
            vals = ctx.vals
            fs = ctx.fs
            bone_cont = self.bone_cont
        self.state = state
        self.ctx = ctx
        del lines                     # finish() releases the line list; keep no reference
        return self.finish()

    def careful(self, line: bytes, idx: int) -> None:
        """Tokenize a line the fast path did not take (braces split off, quoted strings
        kept whole, ``#`` comments removed) and feed it to the general processor."""
        toks: List[bytes] = []
        cols: List[int] = []
        for m in _CAREFUL.finditer(line):
            t = m.group()
            if t[:1] != b'"' and b"#" in t:
                h = t.find(b"#")
                if h > 0:
                    toks.append(t[:h])
                    cols.append(m.start())
                break
            toks.append(t)
            cols.append(m.start())
        if toks:
            self.feed(toks, cols, idx + 1)

    def pose_header(self, line: bytes, idx: int, toks: List[bytes]) -> None:
        """``Pose N [#name]`` at the top level.  The name is cut off first because its
        Big5/GBK bytes may contain '{' or '}'."""
        no = idx + 1
        h = line.find(35)   # "#"
        name_raw = None
        if h >= 0:
            head = line[:h]
            name_raw = line[h + 1:]
            if name_raw.endswith(b"\r"):
                name_raw = name_raw[:-1]
            toks = head.split()
        else:
            head = line
        rest: List[bytes] = []
        rest_cols: List[int] = []
        if len(toks) != 2 or not toks[1].isdigit():
            ms = list(_CAREFUL.finditer(head))
            toks = [m.group() for m in ms]
            rest = toks[2:]
            rest_cols = [m.start() for m in ms[2:]]
        if len(toks) < 2 or toks[1] in (b"{", b"}"):
            raise self.err("'Pose' without an id", no)
        try:
            pid = _int(toks[1])
        except _Bad as e:
            raise self.err(f"pose id: {e}", no) from None
        if pid < 0:
            raise self.err(f"pose id {pid} is negative", no)
        if pid in self.ids:
            raise self.err(f"duplicate pose id {pid} (first defined at line {self.ids[pid]})", no)
        self.ids[pid] = no
        self.pose_id = pid
        if name_raw is None:
            self.pose_name = (None, None, None, False)
        else:
            self.pose_name = (name_raw,) + _decode(name_raw)
        self.pctx = self.ctx = _Ctx("pose", no, toks[0], self.record)
        self.segs = []
        self.attacks = []
        self.drags = []
        self.nexts = []
        self.pose_idx = idx
        self.state = _POSE_OPEN
        if rest:                              # "Pose 5 {" : the brace on the header line
            self.feed(rest, rest_cols, no)

    # -- general token processor ---------------------------------------------------------
    def feed(self, toks: List[bytes], cols: List[int], no: int) -> None:
        i = 0
        n = len(toks)
        record = self.record
        while i < n:
            t = toks[i]
            st = self.state
            if st == _RAW:
                if t == b"{":
                    self.raw_depth += 1
                    if self.raw_depth + (2 if self.ret == _IN_BLOCK else 1) > MAX_DEPTH:
                        raise self.err(f"braces nested deeper than {MAX_DEPTH}", no)
                elif t == b"}":
                    self.raw_depth -= 1
                    if self.raw_depth == 0:
                        self.end_raw(no, cols[i])
                i += 1
                continue
            if st == _TOP:
                if t.lower() == b"pose":
                    raise self.err("'Pose' must start its own line", no)
                if t == b"}":
                    raise self.err("'}' without a matching '{'", no)
                if t == b"{":
                    raise self.err("'{' outside a pose (expected 'Pose N')", no)
                raise self.err(f"expected 'Pose N', found {_show(t)}", no)
            if st == _POSE_OPEN:
                if t != b"{":
                    raise self.err(f"expected '{{' to open pose {self.pose_id}, found {_show(t)}", no)
                self.state = _IN_POSE
                self.ctx = self.pctx
                i += 1
                continue
            if st == _BLOCK_OPEN:
                canon, spelled, kline = self.pending
                if t != b"{":
                    raise self.err(f"expected '{{' after {spelled.decode('latin-1')!r} (line {kline}), "
                                   f"found {_show(t)}", no)
                self.ctx = _Ctx(canon, kline, spelled, record)
                if self.pctx.order is not None:    # recording
                    self.pctx.order.append("seg" if canon in ("blend", "action") else canon)
                self.bone_cont = False
                self.state = _IN_BLOCK
                i += 1
                continue
            if st == _MAYBE_OPEN:
                canon, spelled, kline = self.pending
                self.pending = _NO_PENDING
                self.state = self.ret
                if t == b"{":
                    if 1 + (2 if self.ret == _IN_BLOCK else 1) > MAX_DEPTH:
                        raise self.err(f"braces nested deeper than {MAX_DEPTH}", no)
                    self.raw_key = spelled.decode("latin-1")
                    self.raw_line = kline
                    self.raw_open = (no, cols[i])
                    self.raw_depth = 1
                    self.state = _RAW
                    i += 1
                    continue
                self.add_extra(spelled.decode("latin-1"), "")  # a key without value
                continue                                       # t again, in the restored state
            # _IN_POSE or _IN_BLOCK
            ctx = self.ctx
            if t == b"}":
                self.bone_cont = False
                if st == _IN_BLOCK:
                    self.build(ctx, no)
                    self.ctx = self.pctx
                    self.state = _IN_POSE
                else:
                    self.close_pose(no)
                    if i + 1 < n:
                        raise self.err(f"text after the '}}' that closes pose {self.poses[-1].id}", no)
                i += 1
                continue
            if t == b"{":
                raise self.err(f"unexpected '{{' in {self.where()} (a block needs a keyword before it)", no)
            j = i + 1
            while j < n and toks[j] != b"{" and toks[j] != b"}":
                j += 1
            if t[:1] == b'"' or t[:1] == b",":
                if not self.bone_cont:
                    raise self.err(f"unexpected {_show(t)} in {self.where()}", no)
                self.bone_items(toks[i:j], no)
                i = j
                continue
            self.bone_cont = False
            if t[:1] == b"=":
                raise self.err(f"unexpected {_show(t)} in {self.where()}", no)
            c = t.decode("latin-1").lower()
            if c == "pose":
                raise self.err(f"'Pose' inside {self.where()} (opened at line {self.pctx.line}): "
                               "a '}' is missing", no)
            vals = toks[i + 1:j]
            if st == _IN_BLOCK and ctx.kind == "attack" and c in ("bone", "bones"):
                if ctx.bones:
                    raise self.err(f"bone list given twice in {self.where()}", no)
                if ctx.keys is not None and ctx.order is not None:    # recording
                    ctx.keys[c] = t
                    ctx.order.append(c)
                if vals and vals[0] == b"=":
                    vals = vals[1:]
                elif vals and vals[0][:1] == b"=":
                    vals = [vals[0][1:]] + vals[1:]
                self.bone_cont = True
                self.bone_items(vals, no)
                i = j
                continue
            ent = _SPECS[ctx.kind].get(c)
            if ent is not None:
                attr, conv, _ = ent
                if len(vals) != 1:
                    what = "needs a value" if not vals else f"takes one value, found {len(vals)}"
                    raise self.err(f"{t.decode('latin-1')!r} {what}", no)
                try:
                    v = conv(vals[0])
                except _Bad as e:
                    raise self.err(f"{t.decode('latin-1')}: {e}", no) from None
                if attr in ctx.vals:
                    raise self.dup(t, no)
                ctx.vals[attr] = v
                if ctx.keys is not None and ctx.order is not None:    # recording
                    ctx.keys[c] = t
                    ctx.order.append(c)
                i = j
                continue
            if st == _IN_POSE and c in _BLOCKS:
                if vals:
                    raise self.err(f"{t.decode('latin-1')!r} takes no value, found {_show(vals[0])}", no)
                self.pending = (c, t, no)
                self.state = _BLOCK_OPEN
                i = j
                continue
            # unknown key: keep it in .extra
            if vals:
                a = cols[i] + len(t)
                b = cols[j - 1] + len(toks[j - 1])
                self.add_extra(t.decode("latin-1"), self.lines[no - 1][a:b].strip().decode("latin-1"))
                i = j
                continue
            self.pending = (c, t, no)
            self.ret = st
            self.state = _MAYBE_OPEN
            i = j

    def add_extra(self, key: str, value: str) -> None:
        ctx = self.ctx
        extra = ctx.extra
        k = key
        if k in extra:             # repeated unknown keys: "Key", "Key#2", ...
            n = ctx.xn.get(key, 2)  # resume where the last repeat stopped: linear, not O(n^2)
            k = f"{key}#{n}"
            while k in extra:
                n += 1
                k = f"{key}#{n}"
            ctx.xn[key] = n + 1
        extra[k] = value
        if ctx.order is not None:    # recording
            ctx.order.append(("x", k))

    def end_raw(self, no: int, col: int) -> None:
        """Close an unknown block: its text from '{' to '}' becomes an extra value."""
        lno, lcol = self.raw_open
        if lno == no:
            text = self.lines[no - 1][lcol:col + 1]
        else:
            parts = [self.lines[lno - 1][lcol:]]
            parts += self.lines[lno:no - 1]
            parts.append(self.lines[no - 1][:col + 1])
            text = b"\n".join(p[:-1] if p.endswith(b"\r") else p for p in parts)
        self.state = self.ret
        self.add_extra(self.raw_key, text.decode("latin-1"))

    def bone_items(self, toks: List[bytes], no: int) -> None:
        """Quoted names of an Attack bone list: ``"a", "b",`` (the list may continue on
        later lines and may end with a comma before the next key)."""
        bones = self.ctx.bones
        want_name = True
        for k, t in enumerate(toks):
            if t[:1] == b'"':
                if not want_name:
                    raise self.err(f"expected ',' between bone names, found {_show(t)}", no)
                if len(t) < 2 or not t.endswith(b'"'):
                    raise self.err(f"unterminated bone name {_show(t)}", no)
                name = t[1:-1].decode("latin-1")
                if not name.strip():
                    raise self.err("empty bone name", no)
                bones.append(name)
                if len(bones) > MAX_BONES:
                    raise self.err(f"more than {MAX_BONES} bones in one attack", no)
                want_name = False
            elif t == b",":
                if want_name and k > 0:   # a leading comma continues the previous line
                    raise self.err("two commas in a row in the bone list", no)
                want_name = True
            elif not t.strip(b","):
                raise self.err("two commas in a row in the bone list", no)
            else:
                raise self.err(f"expected a quoted bone name, found {_show(t)}", no)
        self.bone_cont = True

    # -- structure -----------------------------------------------------------------------
    def build(self, ctx: _Ctx, no: int) -> None:
        """A block closed: build its object and add it to the pose."""
        kind = ctx.kind
        v = ctx.vals
        obj: Union[Segment, Attack, Drag, NextPose]
        if kind == "blend" or kind == "action":
            s = v.get("start")
            e = v.get("end")
            if s is None or e is None:
                raise self.err(f"{ctx.word.decode('latin-1')} block (line {ctx.line}) "
                               f"of pose {self.pose_id} needs both start and end", no)
            obj = Segment(kind, s, e, v.get("speed"), ctx.extra)
            self.segs.append(obj)
        elif kind == "attack":
            braw = ctx.bones
            obj = Attack(braw, [b.replace(" ", "_") for b in braw], extra=ctx.extra, **v)
            self.attacks.append(obj)
        elif kind == "drag":
            obj = Drag(v.get("start"), v.get("end"), v.get("time"), v.get("color"), ctx.extra)
            self.drags.append(obj)
        else:
            obj = NextPose(v.get("start"), v.get("end"), v.get("time"), ctx.extra)
            self.nexts.append(obj)
        if ctx.keys is not None:
            obj._keys = ctx.keys
            obj._order = ctx.order

    def close_pose(self, no: int) -> None:
        ctx = self.pctx
        v = ctx.vals
        g = v.get
        name_raw, name, codec, ambiguous = self.pose_name
        p = Pose(self.pose_id, name, name_raw, codec, g("source"), g("start"), g("end"),
                 g("loop_start"), g("loop_end"), g("effect_type"), g("effect_id"), g("link"),
                 self.segs, self.attacks, self.drags, self.nexts, ctx.extra)
        if ctx.keys is not None:
            keys = ctx.keys
            if keys.get("") == b"Pose":
                del keys[""]
            else:
                keys["pose"] = keys.pop("")
            p._keys = keys
            p._order = ctx.order
        if name_raw is not None:
            p._name_read = (name_raw, name)
            if ambiguous:
                self.ambiguous.append(len(self.poses))
        self.poses.append(p)
        self.spans.append((self.pose_idx, no - 1))
        self.pose_id = -1
        self.state = _TOP

    def finish(self) -> PosFile:
        st = self.state
        if st != _TOP:           # an EOF error names the last line that holds anything
            last = len(self.lines)
            while last > 1 and not self.lines[last - 1].strip():
                last -= 1
        if st == _MAYBE_OPEN:
            self.state = self.ret
            self.add_extra(self.pending[1].decode("latin-1"), "")
            st = self.state
        if st == _POSE_OPEN:
            raise self.err(f"unexpected end of file: pose {self.pose_id} (line {self.pctx.line}) "
                           "has no '{' block", last)
        if st == _BLOCK_OPEN:
            raise self.err(f"unexpected end of file: expected '{{' after line {self.pending[2]}", last)
        if st == _RAW:
            raise self.err(f"unexpected end of file: block {self.raw_key!r} (line "
                           f"{self.raw_line}) is not closed", last)
        if st == _IN_BLOCK:
            raise self.err(f"unexpected end of file: {self.ctx.kind} block (line {self.ctx.line}) "
                           f"of pose {self.pose_id} is not closed", last)
        if st == _IN_POSE:
            raise self.err(f"unexpected end of file: pose {self.pose_id} (line {self.pctx.line}) "
                           "is not closed", last)
        if self.ambiguous:
            _resolve_names(self.poses, self.ambiguous)
        data = self.data
        lines = self.lines
        src = _Source(data, len(lines))
        poses = self.poses
        spans = self.spans
        for k, (a, b) in enumerate(spans):
            poses[k]._src = (src, a, b + 1, spans[k + 1][0] if k + 1 < len(spans) else len(lines))
        first = spans[0][0] if spans else len(lines)
        head = data[:sum(map(len, islice(lines, first))) + first] if spans else data
        self.lines = []               # released before the header list: keeps the peak low
        del lines
        pf = PosFile(poses, _newline(data), _header_lines(head))
        pf._header_raw = head
        return pf


def _header_lines(head: bytes) -> List[bytes]:
    if not head:
        return []
    lines = head.split(b"\n")
    if lines[-1] == b"":
        lines.pop()
    if b"\r" in head:
        lines = [ln[:-1] if ln.endswith(b"\r") else ln for ln in lines]
    return lines


def _newline(data: bytes) -> str:
    i = data.find(b"\n")
    return "\r\n" if i > 0 and data[i - 1:i] == b"\r" else "\n"


def _resolve_names(poses: List["Pose"], ambiguous: List[int]) -> None:
    """Re-decide ambiguous names with the characters of the file's clear names."""
    amb = set(ambiguous)
    clear = "".join([p.name for k, p in enumerate(poses) if k not in amb and p.name])
    vocab = frozenset(ch for ch in set(clear) if ord(ch) >= 0x80)   # one pass over the text in C
    if not vocab:
        return
    for k in ambiguous:
        p = poses[k]
        raw = p.name_raw
        if raw is None:      # only named poses are listed as ambiguous
            continue
        text, codec, _ = _decode(raw, vocab)
        p.name, p.name_codec = text, codec
        p._name_read = (raw, text)
