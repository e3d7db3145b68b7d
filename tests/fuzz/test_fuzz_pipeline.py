"""End-to-end fuzzing: mutated sample-character folders through export, sample and render
in-process (see fuzz/pipeline.py for the property).  Needs no game data."""
from __future__ import annotations

from pathlib import Path

import pytest

from fuzz import pipeline


def test_pipeline_property_is_not_vacuous(tmp_path: Path) -> None:
    import numpy as np
    from meteor_anim.formats import amb
    base = pipeline.base_files()
    assert pipeline.check_folder(base, tmp_path).status == "ok"
    files = dict(base)
    files["P0.bnc"] = b"garbage"
    assert pipeline.check_folder(files, tmp_path).status == "rejected"
    # a NaN in the frames is refused (issue 15), not written into the GLB
    a = amb.parse(base["p0.amb"])
    rec = a.records.copy()
    rec["rotations"][2, 3, 1] = np.nan
    files = dict(base)
    files["p0.amb"] = amb.serialize(amb.AmbFile(a.num_bones, a.num_dummies, a.fps, rec))
    assert pipeline.check_folder(files, tmp_path).status == "rejected"


def test_glb_check_finds_nan() -> None:
    import json
    import struct
    doc = {"asset": {"version": "2.0"}, "buffers": [{"byteLength": 8}],
           "bufferViews": [{"buffer": 0, "byteLength": 8}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 2, "type": "SCALAR"}]}
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    blob = struct.pack("<2f", 1.0, float("nan"))
    glb = (b"glTF" + struct.pack("<II", 2, 12 + 8 + len(js) + 8 + len(blob)) + struct.pack("<I", len(js)) + b"JSON"
           + js + struct.pack("<I", len(blob)) + b"BIN\x00" + blob)
    with pytest.raises(pipeline.Broken, match="NaN"):
        pipeline._glb_floats_finite(glb)
