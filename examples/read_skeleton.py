"""Print the bone tree of a .bnc skeleton.

    python examples/read_skeleton.py [path/to/P0.bnc]

Without a path it reads P0.bnc from $METEOR_DATA, else from the generated sample character.
"""
from __future__ import annotations

import sys
from pathlib import Path

import meteor_anim

from _data import character_file  # noqa: E402


def main(argv: list[str]) -> int:
    path = Path(argv[1]) if len(argv) > 1 else character_file("P0.bnc")
    try:
        sk = meteor_anim.read(path)
    except meteor_anim.FormatError as e:
        print(e, file=sys.stderr)
        return 1
    print(f"{path.name}: {sk.num_bones} bones, {sk.num_dummies} dummies")
    kids: dict[int, list[int]] = {}
    for i, p in enumerate(sk.parents.tolist()):
        kids.setdefault(p, []).append(i)

    def show(i: int, depth: int) -> None:
        kind = f"bone {i}" if i < sk.num_bones else f"dummy {i - sk.num_bones}"
        x, y, z = sk.translations[i]
        print(f"{'  ' * depth}{sk.names[i]}  ({kind}, parent written as {sk.parent_refs[i]!r}, "
              f"pivot {x:.3f} {y:.3f} {z:.3f})")
        for c in kids.get(i, []):
            show(c, depth + 1)

    for r in kids.get(-1, []):
        show(r, 0)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
