"""Bugs planted on purpose, to measure how fast a fuzzer finds one (benchmarks/bench_fuzz.py);
never used by the test suite's slice or a campaign unless ``--bug`` names one.

Each bug wraps a reader: after the real parse accepts a file, a condition on what it read
raises IndexError (what an unchecked table index would).  The conditions are the kinds a
reader gets wrong: a field beyond what the game writes (``bnc-children4``: a bone with more
than three children), at one value it never writes (``bnc-children7``, ``amb-fps25``), and a
structure larger than the seed's (``bnc-nodes37``: one node more).
The predicates are instrumented when atheris is present (their comparisons guide it, as
the reader's own would); the blind engine runs them as they are.
"""
from __future__ import annotations

import importlib
from typing import Any, Callable, Dict, Tuple

import numpy as np


def _children_over3(obj: Any) -> bool:
    return bool((np.asarray(obj.children) > 3).any())


def _children7(obj: Any) -> bool:
    return bool((np.asarray(obj.children) == 7).any())


def _fps25(obj: Any) -> bool:
    return int(obj.fps) == 25


def _nodes37(obj: Any) -> bool:
    return int(obj.num_nodes) >= 37


#: name -> (reader module, predicate on an accepted file)
BUGS: Dict[str, Tuple[str, Callable[[Any], bool]]] = {
    "bnc-children4": ("meteor_anim.formats.bnc", _children_over3),
    "bnc-children7": ("meteor_anim.formats.bnc", _children7),
    "amb-fps25": ("meteor_anim.formats.amb", _fps25),
    "bnc-nodes37": ("meteor_anim.formats.bnc", _nodes37),
}


def plant(name: str) -> None:
    """Wrap the reader ``BUGS[name]`` names so the condition raises IndexError."""
    mod_name, pred = BUGS[name]
    try:
        import atheris
        pred = atheris.instrument_func(pred)
    except ImportError:
        pass
    mod = importlib.import_module(mod_name)
    real = mod.parse

    def parse(data: bytes, path: Any = None) -> Any:
        obj = real(data, path)
        if pred(obj):
            raise IndexError(f"planted bug {name}")
        return obj

    mod.parse = parse
