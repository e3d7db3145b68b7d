"""The add-on's numbers without Blender: pose-bone channels and back, the zip's layout,
and the library with numba and Pillow absent (as in Blender's Python) giving the same
poses as with them."""
from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import meteor_anim as ma
from meteor_anim.blender import rig
from meteor_anim.blender.build import ADDON_ID, build_addon
from meteor_anim.runtime import quat


@pytest.fixture(scope="module")
def skeleton(chars_dir: Path):
    return ma.model.Skeleton.from_bnc(ma.read(chars_dir / "P1.bnc"))


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_channels_and_back_are_the_identity(chars_dir, seed):
    sk = ma.model.Skeleton.from_bnc(ma.read(chars_dir / "P1.bnc"))
    g = np.random.default_rng(seed)
    q = np.asarray(quat.normalize(g.normal(size=(3, sk.num_nodes, 4))), np.float64)
    t = g.normal(scale=20, size=(3, sk.num_nodes, 3))
    qb, tb = rig.basis_from_local(sk, q, t)
    q2, t2 = rig.local_from_basis(sk, qb, tb)
    assert np.abs(np.abs(np.einsum("kni,kni->kn", q, q2)) - 1).max() < 1e-9
    assert np.abs(t - t2).max() < 1e-9
    assert (np.einsum("kni,kni->kn", qb[1:], qb[:-1]) >= 0).all()      # short way between keys


def test_rest_is_the_identity_channel(skeleton):
    qb, tb = rig.basis_from_local(skeleton, skeleton.rest_rotations[None].astype(np.float64),
                                  skeleton.rest_translations[None].astype(np.float64))
    assert np.abs(np.abs(qb[..., 0]) - 1).max() < 1e-6 and np.abs(tb).max() < 1e-6


def test_the_zip_is_an_extension_carrying_the_library(tmp_path):
    r = build_addon(tmp_path / "meteor_blade.zip")
    with zipfile.ZipFile(r["zip"]) as z:
        names = z.namelist()
        man = z.read("blender_manifest.toml").decode()
    assert f'id = "{ADDON_ID}"' in man and 'blender_version_min = "4.2.0"' in man
    assert "__init__.py" in names and "meteor_anim/blender/addon.py" in names
    assert "meteor_anim/inputs/importer.py" in names
    assert not any("__pycache__" in n or "viewer/static" in n for n in names)
    assert build_addon(tmp_path / "again.zip")["bytes"] == r["bytes"]     # the same package, the same zip
    with pytest.raises(ma.formats.OutputError):
        build_addon(tmp_path / "meteor_blade.zip")


_BLOCKED = r'''
import json, sys
class Absent:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("numba", "llvmlite", "PIL"):
            raise ImportError(name + " is absent")
sys.meta_path.insert(0, Absent())
from meteor_anim.model.character import load_character
from meteor_anim.play.character import sample_world
from meteor_anim.runtime import get_backend
ch = load_character(sys.argv[1], 1)
rot, pos = sample_world(ch, pose=140, time=0.7)
print(json.dumps({"backend": get_backend(), "pos": pos.tolist(), "mesh": ch.mesh.num_vertices,
                  "numba": "numba" in sys.modules, "pil": "PIL" in sys.modules}))
'''


def test_the_library_runs_without_numba_and_pillow(data_dir):
    r = subprocess.run([sys.executable, "-c", _BLOCKED, str(data_dir)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["backend"] == "numpy" and not out["numba"] and not out["pil"] and out["mesh"] > 1000
    from meteor_anim.model.character import load_character
    from meteor_anim.play.character import sample_world
    from meteor_anim.runtime import use_backend
    with use_backend("numba"):
        _, pos = sample_world(load_character(data_dir, 1), pose=140, time=0.7)
    assert np.abs(np.asarray(out["pos"]) - pos).max() < 1e-4      # the same pose (float32 rounding apart)
