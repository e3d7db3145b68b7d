"""Where the examples find a game folder.

``METEOR_DATA`` (a folder with the game's files, e.g. ``characters/`` and ``textures/``)
when it is set and exists; otherwise the project generates its sample character into a
temporary folder (deleted at exit), so every example runs on a machine without the game.

``DATA`` is the game folder to pass to ``load_character``/``GameFolder``; ``character_file``
finds one character file in it in any letter case; ``IS_SAMPLE`` says which one you got.
"""
import atexit
import os
import shutil
import sys
import tempfile
from pathlib import Path

_env = os.environ.get("METEOR_DATA")
if _env and Path(_env).is_dir():
    DATA = Path(_env)
    IS_SAMPLE = False
else:
    from meteor_anim.synthetic import make_sample_folder

    if _env:
        print(f"METEOR_DATA={_env} is not a folder; using the generated sample character", file=sys.stderr)
    _tmp = tempfile.mkdtemp(prefix="meteor-sample-")
    atexit.register(shutil.rmtree, _tmp, True)
    DATA = make_sample_folder(_tmp)
    IS_SAMPLE = True

#: The folder holding the character files (``characters/`` in meteor-data, else DATA).
CHARACTERS = DATA / "characters" if (DATA / "characters").is_dir() else DATA


def character_file(name: str) -> Path:
    """``CHARACTERS/name``, matched in any letter case (``P0.pos`` finds ``p0.pos``)."""
    p = CHARACTERS / name
    if p.exists():
        return p
    for q in CHARACTERS.iterdir():
        if q.name.lower() == name.lower():
            return q
    return p
