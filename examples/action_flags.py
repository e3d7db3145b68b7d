"""The game's per-pose movement flags: an IgnoreMove pose gives no root motion.

Runs on the generated sample character, or on METEOR_DATA when it is set.
"""
from _data import DATA

from meteor_anim.model.action_flags import GAME_FLAGS, ActionFlags
from meteor_anim.model.character import load_character
from meteor_anim.play import ActionPlayer

ch = load_character(DATA, 0, with_mesh=False)
print(f"game table: {len(GAME_FLAGS.ignore_move)} IgnoreMove poses, jump 151 flagged: {151 in GAME_FLAGS.ignore_move}")
for name, flags in (("game flags", GAME_FLAGS), ("walk flagged", ActionFlags(ignore_move={140})), ("no flags", None)):
    player = ActionPlayer(ch, flags=flags)
    player.play(140, blend=0)                    # walk: root motion on d_base
    for _ in range(30):
        player.update(1 / 30)
    print(f"{name:12}: after 1 s of walking the character is at {player.position.round(2)}")
