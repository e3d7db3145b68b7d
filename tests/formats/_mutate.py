"""Random byte edits for the parsers' equivalence tests (one implementation for all)."""
from __future__ import annotations

import random


def mutate(data: bytes, rng: random.Random, edits: int, alphabet: bytes, move_lines: bool = False) -> bytes:
    """``data`` with ``edits`` random edits: a byte replaced, inserted or deleted from
    ``alphabet``, and with ``move_lines`` also a whole line moved elsewhere."""
    buf = bytearray(data)
    for _ in range(edits):
        i = rng.randrange(len(buf) + 1)
        op = rng.randrange(4 if move_lines else 3)
        if op == 0 and i < len(buf):
            buf[i] = rng.choice(alphabet)
        elif op == 1:
            buf[i:i] = bytes([rng.choice(alphabet)])
        elif (op == 2 or not move_lines) and i < len(buf):
            del buf[i]
        elif move_lines:                          # a whole line moved
            lines = bytes(buf).split(b"\n")
            j, k = rng.randrange(len(lines)), rng.randrange(len(lines))
            lines.insert(k, lines.pop(j))
            buf = bytearray(b"\n".join(lines))
    return bytes(buf)
