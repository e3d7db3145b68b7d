"""Render on the CPU: the T-pose (PNG), a contact sheet of a playable pose whose tiles carry
their time, and the whole move as an animated GIF and an MP4 (one framing, ground grid and
soft shadow, anti-aliased).

    python examples/render_preview.py [GAME_FOLDER] [NUMBER]      # writes out/preview_*
"""
import sys
from pathlib import Path

from _data import DATA

import meteor_anim as ma
from meteor_anim.outputs.movie import write_render
from meteor_anim.outputs.preview import PreviewOptions, contact_sheet, move_times, png_bytes, render, render_frames

folder = sys.argv[1] if len(sys.argv) > 1 and sys.argv[1] else DATA
number = int(sys.argv[2]) if len(sys.argv) > 2 else 0
ch = ma.load_character(folder, number)
out = Path("out")
out.mkdir(exist_ok=True)
(out / f"preview_p{number}_rest.png").write_bytes(png_bytes(render(ch, rest=True)))
pose = ch.playable_poses()[-1]
sheet = contact_sheet(ch, pose.id, 8, options=PreviewOptions(size=256))
(out / f"preview_p{number}_pose{pose.id}.png").write_bytes(png_bytes(sheet))
# the move: 12 frames a second for one pass, small and quick (meteor-anim render ... -o x.gif does the same);
# frames are drawn in threads (the same pictures as one by one) and counted as they are done
times = move_times(ch.clip(pose.id).duration, 12)
frames = render_frames(ch, pose.id, times, options=PreviewOptions(width=240, height=240, supersample=2),
                       progress=lambda done, total: print(f"\rframe {done}/{total}", end="", flush=True))
print()
for ext in (".gif", ".mp4"):
    write_render(out / f"preview_p{number}_pose{pose.id}{ext}", frames, fps=12, overwrite=True)
print(f"wrote {out}/preview_p{number}_rest.png, a contact sheet of pose {pose.id} ({sheet.shape[1]}x{sheet.shape[0]}) "
      f"and the move as .gif and .mp4 ({len(frames)} frames)")
