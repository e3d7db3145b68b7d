"""A weapon in the hand: read the weapon files, place the weapon as the game does, follow
its trail points through an attack, and export the character holding it.

    python examples/weapon_in_hand.py [GAME_FOLDER] [NUMBER] [WEAPON]

On the generated sample: its sword ``w0_90`` through the light attack 295 (whose trail
window is open for 0.33 s).  With the game's files: character 1 and its own dagger
(``W1_5``, from the remake's tables), or the weapon you name (``w7_15``, ``w8_0``, ``541``).
"""
import sys
import tempfile
from pathlib import Path

import numpy as np
from _data import DATA, IS_SAMPLE

import meteor_anim as ma
from meteor_anim.model.weapon import choose_weapon
from meteor_anim.model.weapon_table import own_weapon
from meteor_anim.play.character import sample_world
from meteor_anim.play.trails import trail_spec
from meteor_anim.play.weapons import hold, trail_segments

folder = Path(sys.argv[1]) if len(sys.argv) > 1 and sys.argv[1] else DATA
number = int(sys.argv[2]) if len(sys.argv) > 2 else (0 if IS_SAMPLE else 1)
spec = sys.argv[3] if len(sys.argv) > 3 else ("w0_90" if IS_SAMPLE else "default")

game = ma.GameFolder(folder)
print(f"{len(game.weapons())} weapon models, {len(game.objects())} scene objects in {folder}")
ch = ma.load_character(game, number)
weapon = choose_weapon(game, number, spec)
if weapon is None:
    weapon = choose_weapon(game, number, game.weapons()[0])
it = own_weapon(number)
print(f"character {number}'s own weapon in the remake's tables: {it.name + ' ' + str(it.models(0)) if it else 'none'}")
for side, model in weapon.hands():
    mesh = ma.read(model.mesh_path)            # the .gmc or .gmb itself, any of the formats
    print(f"  hand {side}: {model.name} ({model.mesh_path.name}, {mesh.num_vertices} vertices), "
          f"parts {[p.name + ('' if p.visible else ' (hidden helper)') for p in model.parts]}, "
          f"dummies {[d.name for d in model.dummies]}")

held = hold(ch.skeleton, weapon)
rot, pos = sample_world(ch, rest=True, weapon=held)
n = ch.skeleton.num_nodes
print(f"at rest the holder sits at the hand {pos[ch.skeleton.index('d_wpnR')].round(2)}, "
      f"rotation {rot[n].round(3)} (world identity, as the remake makes it)")

attack = next((p for p in ch.playable_poses() if p.drags), None)
if attack is not None:
    s = trail_spec(attack, ch.timing(attack))
    times = np.linspace(s.t0, s.t1, 5)
    for t in times:
        r, p = sample_world(ch, pose=attack.id, time=float(t))
        seg = trail_segments(held, r, p)[0]
        print(f"  pose {attack.id} at {t:.3f} s: trail from {seg[0].round(1)} to {seg[1].round(1)}")
else:
    print("no playable pose opens a trail window here (the game's attacks play from character.amb)")

with tempfile.TemporaryDirectory() as tmp:
    from meteor_anim.outputs import ExportOptions
    from meteor_anim.outputs.batch import export_character
    r = export_character(game, number, tmp, ExportOptions(poses=[0] if not IS_SAMPLE else None,
                                                          weapon=spec if spec != "default" else "default"))
    print(f"exported {Path(r.paths[0]).name}: {r.animations} animations, weapon {r.stats.get('weapon')}")
