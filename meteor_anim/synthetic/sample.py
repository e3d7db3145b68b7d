"""A complete sample game folder generated from nothing, for demos, examples and tests.

``make_sample_folder(out_dir)`` writes character 0 in the game's four formats with the
project's own writers, plus the shared ``character.amb`` and a texture::

    out_dir/P0.bnc  p0.skc  p0.amb  P0.pos  character.amb  characteract  textures/sample01.tga
    out_dir/weapons/w0_90.gmb  w0_90.gmc  w0_90.des  textures/w0_90.tga   (the sample sword)

Nothing is read from game data: names and hierarchy follow the game's skeleton, every
number is generated.  The same seed gives the same bytes.  The poses, their frames and
their exact parameters are in :mod:`meteor_anim.synthetic.poses` (``POSES``) and
docs/synthetic.md.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Union

from .. import formats
from ..formats import amb as amb_fmt, bnc as bnc_fmt, pos as pos_fmt, skc as skc_fmt
from ..formats.amb import AmbFile
from ..formats.bnc import BncFile
from ..errors import OutputError
from ..formats.pos import PosFile
from ..formats.skc import SkcFile
from .combos import characteract_bytes
from .mesh import TEXTURE_NAME, build_skc, texture_bytes
from .motion import build_own_amb, build_shared_amb
from .poses import build_pos
from .skeleton import build_skeleton
from .weapon import weapon_files

#: Character number of the sample (its files are P0.* / p0.*).
SAMPLE_CHARACTER = 0


@dataclass(frozen=True)
class Sample:
    """The sample character as format objects (nothing written yet)."""

    seed: int
    bnc: BncFile
    skc: SkcFile
    amb: AmbFile          # its own frames, source 1 (frame 0 = T-pose)
    shared_amb: AmbFile   # character.amb, source 0 (numbered from 1)
    pos: PosFile
    texture: bytes        # TGA bytes of TEXTURE_NAME

    def files(self, number: int = SAMPLE_CHARACTER) -> Dict[str, bytes]:
        """Relative path -> bytes of every file of the sample folder."""
        return {
            f"P{number}.bnc": bnc_fmt.serialize(self.bnc),
            f"p{number}.skc": skc_fmt.serialize(self.skc),
            f"p{number}.amb": amb_fmt.serialize(self.amb),
            f"P{number}.pos": pos_fmt.serialize(self.pos),
            "character.amb": amb_fmt.serialize(self.shared_amb),
            f"textures/{TEXTURE_NAME}": self.texture,
            "characteract": characteract_bytes(),     # the combo table (synthetic/combos.py)
            **weapon_files(),      # the generated sword (synthetic/weapon.py)
        }


def build_sample(seed: int = 0) -> Sample:
    """Generate the sample character; ``seed`` varies its proportions (scale 0.95-1.05)
    and cloth colours, never the pose table."""
    seed = int(seed)
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    sk = build_skeleton(seed)
    return Sample(seed, sk.bnc, build_skc(sk), build_own_amb(sk), build_shared_amb(sk), build_pos(),
                  texture_bytes(seed))


def make_sample_folder(out_dir: Union[str, os.PathLike], seed: int = 0, *, overwrite: bool = False) -> Path:
    """Write the sample game folder into ``out_dir`` (created if needed) and return it.

    Writes are atomic.  A file already holding the same bytes is left as it is (running
    twice is a no-op); a different file of the same name is an :class:`OutputError`
    unless ``overwrite`` (so a real game folder is never clobbered by mistake).
    """
    out = Path(out_dir)
    files = build_sample(seed).files()
    for rel, data in files.items():
        p = out / rel
        if p.exists() and not overwrite:
            try:
                same = p.is_file() and p.read_bytes() == data
            except OSError as e:
                raise OutputError(f"{p}: cannot read existing file: {e.strerror or e}") from None
            if same:
                continue
            raise OutputError(f"{p}: exists and is not this sample's file (pass overwrite=True to replace it)")
        p.parent.mkdir(parents=True, exist_ok=True)
        formats.atomic_write_bytes(p, data, overwrite=True)
    return out
