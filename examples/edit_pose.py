"""Change a move's timing in its .pos, checked, and save it next to the original.

    python examples/edit_pose.py [OUT_DIR]

Moves the NextPose window (the combo input window) of the first pose that has one two frames
earlier and lengthens its cross-fade, through the same checked edit the viewer's editor and
``meteor-anim edit-pose`` use, then writes ``OUT_DIR/P0_edited.pos`` (default ./out; an
existing one is replaced): only that pose's bytes differ from the original.
Runs on P0.pos from $METEOR_DATA, else on the generated sample character.
"""
from __future__ import annotations

import sys
from pathlib import Path

from meteor_anim.errors import EditError
from meteor_anim.formats.pos import parse
from meteor_anim.formats.pos.edit import apply_edit, pose_table, save_edits

from _data import character_file  # noqa: E402


def main(argv: list[str]) -> int:
    src = character_file("P0.pos")
    out_dir = Path(argv[1]) if len(argv) > 1 else Path("out")
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "P0_edited.pos").unlink(missing_ok=True)
    loaded = src.read_bytes()
    table = parse(loaded, src)
    pose = next(p for p in table if p.next_poses)
    window = pose_table(pose)["next_poses"][-1]
    print(f"pose {pose.id} {pose.name or ''}: NextPose {window['start']}..{window['end']}, "
          f"blend {window['time']} s")
    moved = {**window, "start": window["start"] - 2, "time": round((window["time"] or 0.1) + 0.05, 3)}
    result = apply_edit(table, pose.id, {"next_poses": pose_table(pose)["next_poses"][:-1] + [moved]})
    print("changed:", ", ".join(result.changed), *(f"\nnote: {w}" for w in result.warnings))
    try:                                       # a refused edit names its field and changes nothing
        apply_edit(table, pose.id, {"loop_start": 1, "loop_end": pose.start})
    except EditError as e:
        print(f"refused ({e.field}): {e}")
    saved = save_edits(table, src, loaded=loaded, out=out_dir / "P0_edited.pos")
    print(f"wrote {saved.written}; poses whose bytes changed: {saved.poses_changed}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
