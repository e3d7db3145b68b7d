"""The game's controls in the player: press J three times, each in the NextPose window of
the move playing, and the combo table picks the chain.

Runs on the generated sample character (its own table: 295 -> 296 -> 297, no weapon), or on
METEOR_DATA when it is set (the game's table with the blade; its moves need character.amb,
so without it the example says which move could not play).
"""
from _data import DATA, IS_SAMPLE

from meteor_anim.model.character import load_character
from meteor_anim.play import ActionPlayer

ch = load_character(DATA, 0, with_mesh=False)
player = ActionPlayer(ch)
if not IS_SAMPLE:
    player.set_controls(weapon="blade")
presses = ["J", "J", "J"]
print(f"press {presses[0]} at t=0.000 -> {player.press(presses.pop(0))}")
for _ in range(180):
    for e in player.update(1 / 30):
        if e.kind == "pose_started":
            print(f"  t={e.t:.3f} pose {e.pose} starts (from {e.info['from']}, blend {e.info['blend']} s)")
        elif e.kind == "press_unanswered":
            print(f"  t={e.t:.3f} no move: {e.info['reason']}")
        elif e.kind == "next_pose_open" and presses:
            print(f"press {presses[0]} at t={player.time:.3f} (NextPose of {e.pose} open) -> {player.press(presses.pop(0))}")
