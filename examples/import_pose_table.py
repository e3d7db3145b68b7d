"""An attack exported to GLB and imported back as a new pose, its .pos table carried along.

    python examples/import_pose_table.py [OUT_DIR]

Exports one playable pose of character 0 (the one with the most of a timing table:
Attack windows, NextPose, Drag, speed segments, loop) to GLB, imports it back as a new pose
appended to the character's own .amb and added to a copy of its .pos, and prints the new
pose's table next to the original's: every frame number moved by the same offset.  On the
generated sample (no game data) that is attack pose 295.  The same as

    meteor-anim export GAME -c 0 --poses 295 -o OUT
    meteor-anim import-anim P0.bnc OUT/p0.glb --animation 295 -o OUT/p0.amb --append-to p0.amb \\
        --pos OUT/P0.pos --force
"""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

from meteor_anim import MeteorError, formats
from meteor_anim.inputs import import_files
from meteor_anim.model.character import load_character
from meteor_anim.outputs import ExportOptions
from meteor_anim.outputs.batch import export_character

from _data import DATA  # noqa: E402


def _table(p) -> list:
    """The pose's table, one line per block (what the import carries)."""
    lines = [f"frames {p.start}..{p.end}" + (f", loop {p.loop_start}..{p.loop_end}" if p.loop_start else "")
             + (f", link {p.link}" if p.link is not None else "")]
    lines += [f"{s.kind:6} {s.start}..{s.end} speed {s.speed}" for s in p.segments]
    lines += [f"attack {a.start}..{a.end} {','.join(a.bones)}" for a in p.attacks]
    lines += [f"next   {n.start}..{n.end} time {n.time}" for n in p.next_poses]
    lines += [f"drag   {d.start}..{d.end} time {d.time}" for d in p.drags]
    return lines


def main(argv: list) -> int:
    out = Path(argv[1]) if len(argv) > 1 else Path("out")
    out.mkdir(parents=True, exist_ok=True)
    try:
        ch = load_character(DATA, 0, with_mesh=False)
        pose = max(ch.playable_poses(), key=lambda p: (len(p.attacks) + len(p.next_poses) + len(p.drags),
                                                       len(p.segments), p.loop_start is not None))
        glb = export_character(DATA, 0, out, ExportOptions(format="glb", poses=[pose.id], force=True)).paths[0]
        files = ch.folder.character(0)
        own = files.amb if pose.source == 1 else ch.folder.shared_amb
        target = out / own.name.lower()
        shutil.copyfile(files.pos, out / "P0.pos")                 # the table to add the pose to
        r = import_files(files.bnc, glb, target, pos=out / "P0.pos", append_to=own, animation=str(pose.id),
                         force=True)
    except MeteorError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    new = formats.read(out / "P0.pos").get(r["pose"])
    print(f"pose {pose.id} -> {Path(glb).name} -> pose {r['pose']} in {out / 'P0.pos'} "
          f"(frames of {target.name} {r['start']}..{r['end']})")
    print(f"carried from the file (pose table version {r['table_version']}): {', '.join(r['carried'])}; "
          f"frame offset {r['frame_offset']:+d}")
    for a, b in zip(_table(pose), _table(new)):
        print(f"  {a:44} | {b}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
