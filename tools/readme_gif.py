"""Render the README's GIF from the generated sample character (never from game data).

    python tools/readme_gif.py [OUT.gif]      # default docs/img/sample_walk_attack.gif

The same clip as ``meteor-anim demo``: the sample walks (pose 140), then the light attack
295 cuts in with the game's freeze blend and plays back to idle; side view, 15 fps.
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from meteor_anim.cli.demo import run_demo  # noqa: E402
from meteor_anim._atomic import atomic_write_bytes  # noqa: E402


def main(argv: list) -> int:
    out = Path(argv[0]) if argv else ROOT / "docs" / "img" / "sample_walk_attack.gif"
    with tempfile.TemporaryDirectory() as tmp:
        r = run_demo(tmp, steps=("sample", "gif"), progress=lambda s: None)
        data = r.outputs["gif"].read_bytes()
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(out, data, overwrite=True)
    print(f"{out}: {len(data)} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
