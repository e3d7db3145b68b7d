"""Render PNG previews on the CPU: the T-pose, and a contact sheet of a playable pose.

    python examples/render_preview.py [GAME_FOLDER] [NUMBER]      # writes out/preview_*.png
"""
import sys
from pathlib import Path

from _data import DATA

import meteor_anim as ma
from meteor_anim.outputs.preview import PreviewOptions, contact_sheet, png_bytes, render

folder = sys.argv[1] if len(sys.argv) > 1 and sys.argv[1] else DATA
number = int(sys.argv[2]) if len(sys.argv) > 2 else 0
ch = ma.load_character(folder, number)
out = Path("out")
out.mkdir(exist_ok=True)
(out / f"preview_p{number}_rest.png").write_bytes(png_bytes(render(ch, rest=True)))
pose = ch.playable_poses()[-1]
sheet = contact_sheet(ch, pose.id, 8, options=PreviewOptions(size=256))
(out / f"preview_p{number}_pose{pose.id}.png").write_bytes(png_bytes(sheet))
print(f"wrote {out}/preview_p{number}_rest.png and a contact sheet of pose {pose.id} ({sheet.shape[1]}x{sheet.shape[0]})")
