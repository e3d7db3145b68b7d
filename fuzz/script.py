"""The fuzz target of the ``simulate`` script reader (``meteor_anim.play.script``), run by
``python -m fuzz.cover script``.  Seeds are scripts written here (the issue's example and
small variations), so no game data is involved.

Property (:func:`check_script_bytes`):

* the reader returns a Script or raises :class:`~meteor_anim.play.script.ScriptError` with a
  one-line message; no other exception; at most ``harness.TIME_LIMIT`` s of CPU;
* a script it accepts (of at most :data:`RUN_TICKS` ticks) runs through ``simulate`` on the
  generated sample character (the command's own path, character motion included) raising
  nothing but MeteorError, and the output holds only finite numbers (strict JSON).
"""
from __future__ import annotations

import json
from typing import Any, Dict, List

from fuzz import harness

#: accepted scripts longer than this are read but not simulated (keeps the loop fast)
RUN_TICKS = 120

SEEDS: List[Dict[str, Any]] = [
    {"dt": 0.0333, "duration": 3.0, "start": {"position": [0, 0, 0], "facing_deg": 0},
     "commands": [{"t": 0, "play": 140, "blend": 0.1, "mode": "freeze"}, {"t": 0.5, "queue": 295},
                  {"t": 1.5, "face_deg": 90}]},
    {"dt": 0.05, "duration": 2.0, "commands": [{"t": 0, "play": 295, "mode": "inertialize", "blend": 0.2},
                                               {"t": 0.6, "queue": 296, "mode": "crossfade"},
                                               {"t": 1.2, "play": 144}]},
    {"dt": 0.1, "duration": 1.0, "start": {"position": [10.5, -3, 0], "facing_deg": -45},
     "commands": [{"t": 0, "play": 151}, {"t": 0.2, "jump": 368.8}, {"t": 0.4, "target": [50, 0, 0]},
                  {"t": 0.8, "target": None}]},
    {"dt": 1.0, "duration": 0},
]

_CHAR: Dict[str, Any] = {}


def seeds() -> List[harness.Seed]:
    return [harness.Seed(f"script{i}.json", json.dumps(d, indent=1).encode()) for i, d in enumerate(SEEDS)]


def _character() -> Any:
    ch = _CHAR.get("sample")
    if ch is None:
        import tempfile
        from meteor_anim.model.character import load_character
        from meteor_anim.synthetic import make_sample_folder
        ch = _CHAR["sample"] = load_character(make_sample_folder(tempfile.mkdtemp(prefix="meteor-fuzz-script-")), 0,
                                              with_mesh=False)
    return ch


def _read(data: bytes) -> object:
    from meteor_anim.errors import MeteorError
    from meteor_anim.play.script import ScriptError, parse_script
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise harness.FormatError("not UTF-8", "fuzz.json") from None
    try:
        script = parse_script(text, "fuzz.json")
    except ScriptError as e:
        if "\n" in str(e):
            raise AssertionError(f"a script error of more than one line: {str(e)[:200]!r}") from None
        raise harness.FormatError(str(e), "fuzz.json") from None
    if script.num_ticks > RUN_TICKS:
        return script
    try:
        from meteor_anim.motion.simulate import simulate
    except ImportError:   # before character motion: the player's own runner
        from meteor_anim.play.simulate import simulate  # type: ignore[no-redef]
    try:
        out = simulate(_character(), script)
    except MeteorError:
        return script
    json.dumps(out, allow_nan=False)       # ValueError (a failure) on NaN or infinity
    return script


def check_script_bytes(data: bytes) -> harness.Outcome:
    return harness.judge("script", _read, data)[0]
