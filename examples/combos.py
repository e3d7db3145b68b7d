"""The game's controls: which keys lead from a pose to which move (the combo table
``characteract`` and the key map), and a J J J chain picked key by key.

Runs on the generated sample character (its own small table: 295 -> 296 -> 297), or on
METEOR_DATA when it is set (the game's table; the chain as the blade picks it).
"""
from _data import DATA, IS_SAMPLE

from meteor_anim.model import GameFolder
from meteor_anim.model.combos import load_combos, move_list, select

gf = GameFolder(DATA)
graph = load_combos(gf.characteract)
weapon = None if IS_SAMPLE else "blade"          # the sample holds no weapon: every row counts
print(f"{gf.characteract}: {len(graph.rows)} rows, {len(list(graph.links()))} links")
pose = 0
for key in ("J", "J", "J"):
    c = select(graph, pose, key, weapon=weapon)
    print(f"  from {pose:3}: {key} -> {c.pose} (row {c.row}, keys {c.keys})" if c else f"  from {pose}: {key}: {c.reason}")
    pose = c.pose if c else pose
for entry in move_list(graph, weapon=weapon, from_pose=295):
    for m in entry["moves"]:
        print(f"  295 -> {m['pose']}: picked by {m['picked_by'] or '-'} (row {m['row']})")
