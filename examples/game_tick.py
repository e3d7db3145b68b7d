"""The player, tick for tick as the game: a combo pressed on every tick, where each hit starts,
how a blend ends (a hold tick), and why queued moves are refused (hurt poses, a stun).

Runs on the generated sample character, or on METEOR_DATA when it is set.
"""
from _data import DATA

from meteor_anim.model.character import load_character
from meteor_anim.play import ActionPlayer

DT = 1 / 30
ch = load_character(DATA, 0, with_mesh=False)
ids = {p.id for p in ch.playable_poses()}
# a chain of attacks with NextPose windows: a pose and the next id, when both play
chain = [p.id for p in ch.playable_poses() if p.attacks and p.next_poses and p.id + 1 in ids][:1]
if chain:
    chain.append(chain[0] + 1)
    pl = ActionPlayer(ch)
    pl.play(chain[0])
    for tick in range(1, 150):
        for e in pl.update(DT):
            if e.kind in ("pose_started", "blend_done"):
                print(f"tick {tick:3}  {e.kind:12} pose {e.pose}  (clock {pl.clock:.3f} s, frame {pl.frame},"
                      f" blending {pl.blending})")
        if pl.pose == chain[0]:
            pl.queue(chain[1])         # pressed every tick: taken once the NextPose window opens
        if pl.pose == 0 and tick > 5:
            break

# a hurt pose takes no move (MeteorController.AcceptInput), nor does a stunned character
hurt = next((i for i in sorted(ids) if 90 <= i <= 121 and i not in (112, 113)), None)
pl = ActionPlayer(ch)
if hurt is not None:
    pl.play(hurt)
    pl.update(DT)
    print(f"in hurt pose {hurt}: {pl.accepts()}")
pl.play(0)
pl.stun(0.3)
pl.update(DT)
print(f"idle, stunned {pl.stunned:.2f} s: {pl.accepts()}")
