"""Pose names: Big5 or GBK, decided per name by how plausible each reading is, and
encoded back so that they read as the same text."""
from __future__ import annotations

from typing import Dict, List, Optional, Tuple

__all__ = ["decode_name"]


# Python's "cp950" is the Big5 that Traditional-Chinese Windows (where these files were
# written) uses; "gbk" is cp936.  Both are what the game's era tools produced.
_CODECS = {"big5": "cp950", "gbk": "gbk"}
_score_cache: Dict[str, float] = {}


def _char_score(ch: str) -> float:
    """How plausible ``ch`` is in a move name.  The codec tables act as frequency lists:
    Big5 level 1 holds the 5401 common Traditional characters, GB2312 level 1 the 3755
    common Simplified ones; mis-decoded bytes land on rare characters, kana, Cyrillic,
    box drawing or private-use code points instead."""
    s = _score_cache.get(ch)
    if s is not None:
        return s
    o = ord(ch)
    if o < 0x80:
        s = 0.0
    else:
        b5 = _code(ch, "cp950")
        gb = _code(ch, "gb2312")
        if 0xA440 <= b5 <= 0xC67E:
            s = 3.0                                   # common Traditional
        elif 0xB0A1 <= gb <= 0xD7FE:
            s = 1.5                                   # common Simplified
        elif 0xC940 <= b5 <= 0xF9D5 or 0xD8A1 <= gb <= 0xF7FE:
            s = 0.5                                   # less common
        elif 0x4E00 <= o <= 0x9FFF or 0x3400 <= o <= 0x4DBF:
            s = -1.0                                  # rare ideograph
        elif 0x3000 <= o <= 0x303F or 0xFF00 <= o <= 0xFFEF or 0x3100 <= o <= 0x312F \
                or 0x2010 <= o <= 0x2027 or 0x2200 <= o <= 0x223F:
            s = -0.5                                  # CJK / full-width punctuation, bopomofo
        else:
            s = -3.0                                  # kana, Greek, Cyrillic, boxes, PUA ...
    if len(_score_cache) < 100_000:
        _score_cache[ch] = s
    return s


def _code(ch: str, codec: str) -> int:
    try:
        b = ch.encode(codec)
    except UnicodeEncodeError:
        return -1
    return int.from_bytes(b, "big") if len(b) == 2 else -1


_name_cache: Dict[bytes, Tuple[str, Optional[str], bool]] = {}


def decode_name(raw: bytes, vocab: Optional[frozenset] = None) -> Tuple[str, Optional[str]]:
    """Decode one pose name: ``(text, codec)`` with codec ``"ascii"``, ``"big5"`` or
    ``"gbk"``; surrounding blanks are stripped from the text.

    Each name is decoded on its own because the files mix both encodings.  When only
    one codec decodes the bytes it wins; when both do, the text whose characters are
    more plausible wins (common characters score high; kana, Cyrillic, box drawing,
    private use score low), and ties go to Big5 because most names are Big5.  A few
    names mix both encodings inside the name: codec ``"mixed"``, read character by
    character.  Bytes no reading covers give Big5 text with U+FFFD and codec None.

    ``vocab``: characters known from the other names of the same file; each one found
    in a candidate reading counts extra.  ``parse`` uses this for ambiguous names.
    """
    return _decode(bytes(raw), vocab)[:2]


def _decode(raw: bytes, vocab: Optional[frozenset] = None) -> Tuple[str, Optional[str], bool]:
    """(text, codec, ambiguous); ambiguous means file context could change the answer."""
    if vocab is None:
        hit = _name_cache.get(raw)
        if hit is not None:
            return hit
    else:      # an ambiguous name with its file's vocabulary: the same file read again
        hit = _context_cache.get((raw, vocab))
        if hit is not None:
            return hit
    res = _decode_uncached(raw, vocab)
    if vocab is None and len(_name_cache) < 20_000 and len(raw) < 256:
        _name_cache[raw] = res
    elif vocab is not None and len(_context_cache) < 4096 and len(raw) < 256 and len(vocab) < 4096:
        _context_cache[(raw, vocab)] = res
    return res


_context_cache: Dict[Tuple[bytes, frozenset], Tuple[str, Optional[str], bool]] = {}


def _score(text: str, vocab: Optional[frozenset]) -> float:
    s = sum(map(_char_score, text))
    if vocab:
        s += _VOCAB_BONUS * sum(1 for ch in text if ch in vocab)
    return s


def _decode_uncached(raw: bytes, vocab: Optional[frozenset]) -> Tuple[str, Optional[str], bool]:
    if raw.isascii():
        return raw.decode("ascii").strip(), "ascii", False
    cands: List[Tuple[float, int, str, str]] = []   # (score, preference, text, codec)
    for pref, (label, codec) in enumerate((("big5", "cp950"), ("gbk", "gbk"))):
        try:
            text = raw.decode(codec)
        except UnicodeDecodeError:
            continue
        cands.append((_score(text, vocab), -pref, text, label))
    best = max(cands) if cands else None
    clean = best is not None and min(map(_char_score, best[2])) > _JUNK
    if not clean and len(raw) <= _MIXED_MAX_BYTES:   # the DP is O(n^2) in the length
        # No clean whole-name reading: some names were partly re-typed in the other
        # encoding (P0.pos pose 209 is GBK "暗器重" followed by a Big5 "重").
        mixed = _decode_mixed(raw, vocab)
        if mixed is not None and (best is None or mixed[0] >= best[0] + _MIXED_MARGIN):
            return mixed[1].strip(), "mixed", True
    if best is None:
        return raw.decode("cp950", errors="replace").strip(), None, False
    close = len(cands) > 1 and abs(cands[0][0] - cands[1][0]) < _AMBIGUOUS
    return best[2].strip(), best[3], close or not clean


_JUNK = -3.0          # score of a character no real name contains (kana, Cyrillic, ...)
_SWITCH = 1.0         # cost of changing encoding inside one name
_MIXED_MARGIN = 3.0   # a mixed reading must beat the best whole-name reading by this
_VOCAB_BONUS = 2.0    # per character also seen in the file's unambiguous names
_AMBIGUOUS = 3.0      # readings closer than this (one common character) need context
_MIXED_MAX_BYTES = 256  # longer "names" (the game's are < 70 bytes) skip the mixed reading


def _decode_mixed(raw: bytes, vocab: Optional[frozenset]) -> Optional[Tuple[float, str]]:
    """Best reading choosing Big5 or GBK per character (dynamic programming over byte
    positions, penalising each switch).  None if no reading covers the bytes."""
    n = len(raw)
    NEG = float("-inf")
    # best[i][c]: (score, text) of raw[:i] whose last double-byte char was read with codec c
    best: List[List[Tuple[float, str]]] = [[(NEG, "")] * 2 for _ in range(n + 1)]
    best[0] = [(0.0, ""), (0.0, "")]
    for i in range(n):
        for c in (0, 1):
            s, t = best[i][c]
            if s == NEG:
                continue
            b = raw[i]
            if b < 0x80:
                if s > best[i + 1][c][0]:
                    best[i + 1][c] = (s, t + chr(b))
                continue
            if i + 1 >= n:
                continue
            for c2, codec in ((0, "cp950"), (1, "gbk")):
                try:
                    ch = raw[i:i + 2].decode(codec)
                except UnicodeDecodeError:
                    continue
                s2 = s + _score(ch, vocab) - (_SWITCH if c2 != c and not t.isascii() else 0.0)
                if s2 > best[i + 2][c2][0]:
                    best[i + 2][c2] = (s2, t + ch)
    end = max(best[n])
    return None if end[0] == NEG else end


def _encode_name(name: str, codec: Optional[str]) -> bytes:
    """Bytes for a new name: ``codec`` first, then Big5, then GBK, taking the first
    whose bytes read back as ``name`` without needing context (short GBK names are
    often also valid Big5 and would read back as other characters)."""
    if name.isascii():
        return name.encode("ascii")
    order = [codec] if codec in _CODECS else []
    order += [c for c in ("big5", "gbk") if c not in order]
    encoded = []
    for c in order:
        try:
            encoded.append(name.encode(_CODECS[c]))
        except UnicodeEncodeError:
            continue
    if not encoded:
        raise ValueError(f"pose name {name!r} cannot be written in Big5 or GBK")
    reads = [_decode(b) for b in encoded]
    for b, (text, _, ambiguous) in zip(encoded, reads):
        if text == name.strip() and not ambiguous:
            return b
    for b, (text, _, _) in zip(encoded, reads):
        if text == name.strip():
            return b
    return encoded[0]
