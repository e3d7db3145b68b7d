"""List the poses of a .pos action table: id, name, frames, segments.

    python examples/list_poses.py [path/to/P0.pos]

Without a path it reads P0.pos from $METEOR_DATA, else from the generated sample character.
Placeholder poses (``{}``) are counted but not listed.
"""
from __future__ import annotations

import sys
import unicodedata
from pathlib import Path

from meteor_anim.formats import FormatError, read

from _data import character_file  # noqa: E402

SOURCES = {0: "character.amb", 1: "own .amb"}


def pad(text: str, width: int) -> str:
    """Left-align for a terminal: CJK characters take two columns."""
    cols = sum(2 if unicodedata.east_asian_width(c) in "WF" else 1 for c in text)
    return text + " " * max(0, width - cols)


def main(argv: list[str]) -> int:
    path = Path(argv[1]) if len(argv) > 1 else character_file("P0.pos")
    try:
        table = read(path)
    except FormatError as e:
        print(e, file=sys.stderr)
        return 1
    empty = sum(p.empty for p in table)
    print(f"{path.name}: {len(table)} poses, {empty} placeholders")
    for p in table:
        if p.empty:
            continue
        frames = f"{p.start}..{p.end}" if p.start is not None else "?"
        loop = f" loop {p.loop_start}..{p.loop_end}" if p.loop_start is not None else ""
        segs = " ".join(f"{s.kind[0].upper()}{s.start}-{s.end}x{s.effective_speed:g}" for s in p.segments)
        extras = []
        if p.attacks:
            extras.append(f"{len(p.attacks)} attack(s)")
        if p.next_poses:
            extras.append("combo")
        if p.link is not None:
            extras.append(f"-> {p.link}")
        print(f"{p.id:4}  {pad(p.name or '', 24)}  {SOURCES.get(p.source, p.source)!s:<13} "
              f"{frames}{loop}  {segs}  {', '.join(extras)}".rstrip())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
