"""The Blender add-on: build it, and (with Blender's bpy module installed) open a
character in Blender, send a move and the mesh back to the game's files.

    python examples/blender_addon.py [GAME_FOLDER] [OUT_DIR]

Writes OUT_DIR/meteor_blade.zip (``meteor-anim blender-addon``).  Without bpy it sends
the mesh back the command-line way: export a GLB, ``meteor-anim import-mesh`` it, and
compare the .skc with the original.  With bpy (``pip install -e '.[blender]'``, Python
3.11) it installs the zip into a scratch Blender user folder, imports the character
(``bpy.ops.import_scene.meteor_blade``) and exports its first action
(``bpy.ops.export_anim.meteor_blade``) and its mesh (``bpy.ops.export_mesh.meteor_blade``).
"""
from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from meteor_anim import formats
from meteor_anim.blender.build import build_addon
from meteor_anim.cli.main import main as cli
from meteor_anim.model.folder import GameFolder

from _data import DATA  # noqa: E402

IN_BLENDER = r'''
import sys, bpy
zip_path, game, out = sys.argv[1:4]
bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
bpy.ops.import_scene.meteor_blade(filepath=game)
arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
print("actions:", ", ".join(a.name for a in bpy.data.actions[:6]), "...")
bpy.context.view_layer.objects.active = arm
bpy.ops.export_anim.meteor_blade(filepath=out + "/move.amb", pos=out + "/move.pos")
mesh = next(o for o in arm.children if o.type == "MESH")
bpy.context.view_layer.objects.active = mesh
bpy.ops.export_mesh.meteor_blade(filepath=out + "/mesh.skc")
'''


def main(argv: list) -> int:
    game = Path(argv[1]) if len(argv) > 1 else DATA
    out = Path(argv[2]) if len(argv) > 2 else Path(tempfile.mkdtemp(prefix="meteor-blender-"))
    out.mkdir(parents=True, exist_ok=True)
    r = build_addon(out / "meteor_blade.zip", force=True)
    print(f"{r['zip']}: {r['files']} files, {int(r['bytes']) / 1e6:.1f} MB")  # type: ignore[call-overload]
    folder = GameFolder(game)
    n = next(iter(folder.characters))
    cf = folder.character(n)
    skc = cf.skc_for(None)
    runs = importlib.util.find_spec("bpy") is not None and subprocess.run(
        [sys.executable, "-c", "import bpy"], capture_output=True).returncode == 0
    if runs:
        env = dict(os.environ, BLENDER_USER_RESOURCES=str(out / "blender-user"))
        subprocess.run([sys.executable, "-c", IN_BLENDER, str(r["zip"]), str(game), str(out)], check=True, env=env)
        back = formats.read(out / "mesh.skc")
        print(f"move.amb: {formats.read(out / 'move.amb').num_frames} frames; mesh.skc: "
              f"{back.skins[0].num_vertices} vertices")
        return 0
    # without Blender: the mesh back through a GLB and import-mesh
    assert cli(["export", str(game), "-c", str(n), "--poses", "0", "-o", str(out), "-q"]) == 0
    glb = next(out.glob(f"p{n}*.glb"))
    assert cli(["import-mesh", str(cf.bnc), str(glb), "-o", str(out / "back.skc"), "--force"]) == 0
    a, b = formats.read(skc), formats.read(out / "back.skc")
    d = max(float(np.abs(x.vertices - y.vertices).max()) for x, y in zip(a.skins, b.skins))
    print(f"back.skc: {sum(s.num_vertices for s in b.skins)} vertices, largest position difference {d:.1e} "
          f"(bpy not installed: pip install -e '.[blender]' to run the add-on itself)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
