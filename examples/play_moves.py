"""Play moves one after another the way the game does: walk, an attack, a queued follow-up.

Runs on the generated sample character, or on METEOR_DATA when it is set.
"""
from _data import DATA

from meteor_anim.model.character import load_character
from meteor_anim.play import ActionPlayer, Crowd

ch = load_character(DATA, 0, with_mesh=False)
ids = {p.id for p in ch.playable_poses()}
attacks = [p.id for p in ch.playable_poses() if p.attacks] or [p.id for p in ch.playable_poses() if p.link]

player = ActionPlayer(ch)
player.play(140)                                  # walk (a loop with root motion on d_base)
for _ in range(30):
    player.update(1 / 30)
print(f"after 1 s of walking: pose {player.pose}, position {player.position.round(2)}")

if attacks:
    player.play(attacks[0], blend=0.2)            # the game's freeze blend into the attack
    for _ in range(90):
        for e in player.update(1 / 30):
            print(f"  {e.t:6.3f} s  {e.kind:16} pose {e.pose}")
        if len(attacks) > 1 and player.crowd.next_open[0]:
            if player.queue(attacks[1]):          # taken inside the NextPose window
                print(f"  queued pose {attacks[1]} at frame {player.frame}")
                attacks = attacks[:1]
print(f"at {player.time:.2f} s: pose {player.pose}, frame {player.frame}, position {player.position.round(2)}")

# the same rules for a thousand characters in one batched tick
crowd = Crowd(ch, 1000, table=player.crowd.table)
crowd.play(140, chars=range(0, 1000, 2))
for _ in range(30):
    crowd.update(1 / 30)
print(f"crowd of {crowd.count}: {int((crowd.pose_ids == 140).sum())} walking, "
      f"model-space matrices {crowd.world_mat.shape}")
