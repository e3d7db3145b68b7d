"""Synthetic game data made with the project's own writers.

The shared ``character.amb`` (source 0 of most poses) has no public copy, so tests,
benchmarks and demos that need source-0 frames build one here: smooth, deterministic
motion on a real skeleton, with ``d_base`` travelling so root motion is visible.
Nothing here is used by the library itself.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Iterable, Optional, Union

import numpy as np

from ..formats import read, write
from ..formats.amb import AmbFile
from ..formats.bnc import BncFile
from ..runtime import quat

#: Frames per second of every .amb the game ships.
GAME_FPS = 30
#: Frames in the real shared character.amb (the size the benchmarks use).
SHARED_AMB_FRAMES = 17071


def synthetic_amb(bnc: BncFile, frames: Union[int, Iterable[int]], *, fps: int = GAME_FPS, seed: int = 0,
                  amplitude: float = 0.35, speed: float = 0.25) -> AmbFile:
    """Frames for ``bnc``'s skeleton: each bone swings about its rest rotation on a slow
    sine, bone 0 bobs, and ``d_base`` walks along +X at ``speed`` units per frame.

    ``frames`` is a count (numbered from 1, like character.amb) or the frame numbers.
    """
    nums = np.arange(1, int(frames) + 1) if isinstance(frames, (int, np.integer)) else \
        np.asarray(list(frames), dtype=np.int64)
    F, B, D = len(nums), bnc.num_bones, bnc.num_dummies
    rng = np.random.default_rng(seed)
    f = nums.astype(np.float64)[:, None]
    rest = bnc.rotations.astype(np.float64)
    rest = rest / np.linalg.norm(rest, axis=1, keepdims=True)
    axes = rng.normal(size=(B, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    phase = rng.uniform(0, 2 * np.pi, size=B)
    freq = rng.uniform(0.05, 0.2, size=B)
    ang = amplitude * np.sin(f * freq + phase)                     # (F,B)
    delta = np.concatenate([np.cos(ang / 2)[..., None], np.sin(ang / 2)[..., None] * axes], axis=-1)
    rot = quat.mul(rest[None, :B], delta)
    root = np.repeat(bnc.translations[None, 0] if B else np.zeros((1, 3)), F, axis=0).astype(np.float64)
    if B:
        root[:, 2] += 0.3 * np.sin(f[:, 0] * 0.2)
    dpos = np.repeat(bnc.translations[None, B:], F, axis=0)
    drot = np.repeat(rest[None, B:], F, axis=0)
    names = bnc.dummy_names
    if "d_base" in names:
        k = names.index("d_base")
        dpos[:, k, 0] += speed * nums
    tags = [r if len(r.encode()) <= 5 else "NULL" for r in bnc.parent_refs[B:]]
    return AmbFile.from_arrays(fps=fps, frame_numbers=nums, root_positions=root, rotations=rot,
                               dummy_parents=np.array(tags, dtype="S5") if D else np.zeros(0, "S5"),
                               dummy_positions=dpos.reshape(F, D, 3), dummy_rotations=drot.reshape(F, D, 4))


def write_shared_amb(bnc: BncFile, path: Union[str, os.PathLike], frames: int = SHARED_AMB_FRAMES,
                     **kw) -> Path:
    """Write a synthetic ``character.amb`` for ``bnc``'s skeleton to ``path``."""
    return write(synthetic_amb(bnc, frames, **kw), path)


def make_game_folder(src: Union[str, os.PathLike], dst: Union[str, os.PathLike], *,
                     characters: Iterable[int] = (0, 1), shared_frames: Optional[int] = SHARED_AMB_FRAMES,
                     layout: str = "flat") -> Path:
    """A game folder in ``dst`` built from the real files in ``src`` (a meteor-data folder
    with ``characters/`` and ``textures/``) re-written by our writers, plus a synthetic
    ``character.amb`` of ``shared_frames`` frames (None: leave it out).

    ``layout="game"`` mimics an installed game: mixed letter case and subfolders.
    """
    src, dst = Path(src), Path(dst)
    chars = src / "characters" if (src / "characters").is_dir() else src
    tex = src / "textures"
    dst.mkdir(parents=True, exist_ok=True)
    model_dir = dst / ("Model" if layout == "game" else "")
    model_dir.mkdir(parents=True, exist_ok=True)
    first_bnc = None
    for n in characters:
        for p in sorted(chars.iterdir()):
            low = p.name.lower()
            if not (low.startswith(f"p{n}.") or low.startswith(f"p{n}_")):
                continue
            name = p.name.upper() if (layout == "game" and low.endswith(".pos")) else p.name
            obj = read(p)
            write(obj, model_dir / name)
            if low.endswith(".bnc") and first_bnc is None:
                first_bnc = obj
    if tex.is_dir():
        tdir = dst / ("Texture" if layout == "game" else "textures")
        tdir.mkdir(exist_ok=True)
        for t in tex.iterdir():
            shutil.copyfile(t, tdir / (t.name.upper() if layout == "game" else t.name))
    table = next((p for p in sorted(chars.iterdir()) if p.name.lower() == "characteract"), None)
    if table is not None:                  # the combo table, re-written by our writer too
        write(read(table), model_dir / ("CharacterAct" if layout == "game" else "characteract"))
    if shared_frames and first_bnc is not None:
        write_shared_amb(first_bnc, dst / ("Character.amb" if layout == "game" else "character.amb"),
                         shared_frames)
    return dst
