"""Generate the sample character (no game needed) and list its moves.

    python examples/make_sample.py [OUT_DIR]      # default ./meteor-sample
"""
import sys
from pathlib import Path

from meteor_anim.model import load_character
from meteor_anim.synthetic import POSES, make_sample_folder

out = Path(sys.argv[1] if len(sys.argv) > 1 else "meteor-sample")
folder = make_sample_folder(out)
print(f"sample character written to {folder}:")
for p in sorted(folder.rglob("*")):
    if p.is_file():
        print(f"  {p.relative_to(folder)}  {p.stat().st_size} bytes")
ch = load_character(folder, 0)
for p in POSES:
    clip = ch.clip(p.id)
    motion = (f"d_base {abs(p.root_velocity[1]):g} units/s" if p.root_velocity else
              f"lunge {abs(p.lunge[2][1]):g} units" if p.lunge else "")
    print(f"  pose {p.id:3d} {p.name:6s} source {p.source} frames {p.start}-{p.end} "
          f"{clip.duration:.2f} s {'loop ' + str(p.loop) if p.loop else ''} {motion}")
