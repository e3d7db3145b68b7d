"""Files the import tests start from: P0 pose 0 exported by the project's own writers."""
from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def p0_exports(data_dir: Path, tmp_path_factory) -> dict:
    """P0 pose 0 (real data, frames 1..65 of p0.amb) as GLB and as BVH (+ sidecar)."""
    from meteor_anim.outputs import ExportOptions
    from meteor_anim.outputs.batch import export_character
    out = tmp_path_factory.mktemp("p0_pose0")
    glb = export_character(data_dir, 0, out, ExportOptions(format="glb", poses=[0])).paths[0]
    bvh = export_character(data_dir, 0, out, ExportOptions(format="bvh", poses=[0])).paths[0]
    return {"glb": Path(glb), "bvh": Path(bvh)}


@pytest.fixture(scope="session")
def p0_bnc(data_dir: Path) -> Path:
    return data_dir / "characters" / "P0.bnc"


@pytest.fixture(scope="session")
def p0_amb(data_dir: Path) -> Path:
    return data_dir / "characters" / "p0.amb"


@pytest.fixture(scope="session")
def p0_all_exports(data_dir: Path, tmp_path_factory) -> dict:
    """Every playable pose of the real P0 (its own 9) as one GLB and one BVH."""
    from meteor_anim.outputs import ExportOptions
    from meteor_anim.outputs.batch import export_character
    out = tmp_path_factory.mktemp("p0_all")
    glb = export_character(data_dir, 0, out, ExportOptions(format="glb")).paths[0]
    bvh = export_character(data_dir, 0, out, ExportOptions(format="bvh")).paths[0]
    return {"glb": Path(glb), "bvh": Path(bvh)}
