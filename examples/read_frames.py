"""Print the frame count, fps and a few root positions of an .amb file.

    python examples/read_frames.py [path/to/p0.amb]

Without a path it reads p0.amb from $METEOR_DATA, else from the generated sample character.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import meteor_anim

from _data import character_file  # noqa: E402


def main(argv: list[str]) -> int:
    path = Path(argv[1]) if len(argv) > 1 else character_file("p0.amb")
    try:
        frames = meteor_anim.read(path)
    except meteor_anim.FormatError as e:
        print(e, file=sys.stderr)
        return 1
    n = frames.num_frames
    print(f"{path.name}: {n} frames (numbers {frames.first_frame}..{frames.last_frame}) at {frames.fps} fps, "
          f"{frames.num_bones} bones, {frames.num_dummies} dummies, {n / frames.fps:.1f} s in all")
    if n == 0:
        return 0
    picks = sorted(set(np.linspace(0, n - 1, min(n, 6)).astype(int).tolist()))
    numbers = frames.frame_numbers[picks]
    for i in frames.frame_indices(numbers).tolist():
        x, y, z = frames.root_positions[i]
        print(f"  frame {int(frames.frame_numbers[i]):6d}: root bone at ({x:8.3f}, {y:8.3f}, {z:8.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
