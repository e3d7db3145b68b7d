"""load_character on the real files, with and without the shared character.amb."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from meteor_anim.errors import MissingDataError
from meteor_anim.model import load_character
from meteor_anim.model.clip import SOURCE_OWN, SOURCE_SHARED


def test_real_folder_reports_missing_shared_amb(data_dir: Path):
    ch = load_character(data_dir, 0)
    assert ch.sources[SOURCE_SHARED] is None and ch.sources[SOURCE_OWN] is not None
    assert "character 0: 471 of 574 poses need character.amb, not found" in ch.notes
    # 471, not the 470 a line grep finds: pose 446 opens with "{  source 0" on the brace line
    playable = ch.playable_poses()
    assert playable and all(p.source == SOURCE_OWN for p in playable)
    # a source-0 pose cannot be played, with a clear message
    src0 = next(p for p in ch.poses if p.source == SOURCE_SHARED)
    assert not ch.is_playable(src0)
    with pytest.raises(MissingDataError, match="character.amb"):
        ch.clip(src0.id)


def test_mesh_and_textures_resolved(data_dir: Path):
    ch = load_character(data_dir, 0)
    m = ch.mesh
    assert m.num_vertices == 1290
    assert np.allclose(m.weights.sum(axis=1), 1, atol=1e-5)
    assert all(mm.texture_path is not None and mm.texture_path.exists() for mm in m.materials)
    assert {mm.texture_path.name for mm in m.materials} == {"nm001b01.tga", "nm001f01.JPG"}
    # joints are node indices of bones
    bones = {i for i, k in enumerate(ch.skeleton.kinds) if k == "bone"}
    assert set(np.unique(m.joints[m.weights > 0])) <= bones


def test_lods(data_dir: Path):
    full = load_character(data_dir, 1, lod="full").mesh.num_vertices
    l800 = load_character(data_dir, 1, lod="800").mesh.num_vertices
    l300 = load_character(data_dir, 1, lod="300").mesh.num_vertices
    assert full > l800 > l300
    with pytest.raises(MissingDataError):
        load_character(data_dir, 1, lod="500")


def test_synthetic_shared_amb_makes_source0_playable(synth_folder: Path):
    ch = load_character(synth_folder, 0)
    assert ch.sources[SOURCE_SHARED] is not None
    assert not any("character.amb" in n for n in ch.notes)
    non_empty = [p for p in ch.poses if p.source is not None]
    assert len(ch.playable_poses()) == sum(1 for p in non_empty if ch.is_playable(p)) > 400
    clip = ch.clip(24)                          # Blend/Action/Blend, speed 2, loop 1673..1673
    assert clip.loop == (1673, 1673)
    assert clip.duration == pytest.approx(30 / 60)    # 30 steps at speed 2
