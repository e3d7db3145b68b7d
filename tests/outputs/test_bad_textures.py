"""A corrupt texture in a character folder (issue 15, item 5): the exporter and the
renderer both draw the material without it and say so once, naming the file."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest


@pytest.fixture()
def bad_texture_folder(sample_folder: Path, tmp_path: Path) -> Path:
    folder = tmp_path / "g"
    shutil.copytree(sample_folder, folder)
    t = folder / "textures" / "sample01.tga"        # the character's (the sample's sword has its own)
    t.write_bytes(t.read_bytes()[:5000])           # truncated TGA
    return folder


def test_export_with_a_corrupt_texture_warns_once_and_embeds_nothing(bad_texture_folder: Path) -> None:
    from meteor_anim.model import load_character
    from meteor_anim.outputs.gltf import build_gltf
    ch = load_character(bad_texture_folder, 0)
    b = build_gltf(ch, [], scale=1.0)
    tex_warn = [w for w in b.warnings if "texture" in w]
    assert len(tex_warn) == 1, b.warnings
    assert "sample01.tga" in tex_warn[0] and "cannot decode" in tex_warn[0] and "BytesIO" not in tex_warn[0]
    assert not b.gltf.images


def test_render_with_a_corrupt_texture_draws_and_notes(bad_texture_folder: Path) -> None:
    from meteor_anim.model import load_character
    from meteor_anim.outputs.preview import PreviewOptions, render
    ch = load_character(bad_texture_folder, 0)
    img = render(ch, options=PreviewOptions(width=64, height=64, supersample=1), rest=True)
    assert img.shape == (64, 64, 4)
    notes = [n for n in ch.notes if "texture" in n]
    assert len(notes) == 1 and "sample01.tga" in notes[0] and "drawn without it" in notes[0]
