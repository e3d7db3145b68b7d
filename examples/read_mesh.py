"""Print what a .skc mesh holds: counts per skin, its materials and the influence histogram.

    python examples/read_mesh.py [path/to/mesh.skc]

Without a path it reads p0.skc from $METEOR_DATA, else from the generated sample
character.
"""
from __future__ import annotations

import sys
from pathlib import Path

from meteor_anim.formats import FormatError, skc

from _data import character_file  # noqa: E402


def main(argv: list[str]) -> int:
    path = Path(argv[1]) if len(argv) > 1 else character_file("p0.skc")
    try:
        mesh = skc.parse(path.read_bytes(), path)
    except OSError as e:
        print(f"{path}: cannot read: {e.strerror or e}", file=sys.stderr)
        return 1
    except FormatError as e:
        print(e, file=sys.stderr)
        return 1
    print(f"{path}: {mesh.static_count} static, {mesh.dynamic_count} dynamic skin(s)")
    for i, s in enumerate(mesh.skins):
        kind = "dynamic" if mesh.is_dynamic(i) else "static"
        print(f"  {kind} skin {s.name!r}: {s.num_vertices} vertices, {s.num_triangles} triangles, "
              f"{len(s.materials)} materials, up to {s.max_influences} influences per vertex")
        for j, m in enumerate(s.materials):
            tex = m.texture if m.has_texture else "(no texture)"
            print(f"    material {j}: {tex:<16} option {m.option:<6} "
                  f"{'two-sided' if m.two_side else 'one-sided'}")
    hist = skc.influence_histogram(mesh.skins)
    total = sum(hist.values()) or 1
    print("  influences per vertex:")
    for k, n in hist.items():
        print(f"    {k}: {n:6d} vertices ({100 * n / total:5.1f}%)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
