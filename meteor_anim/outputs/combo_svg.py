"""One weapon's combo tree as an SVG picture, laid out by Graphviz (``dot``).

Nodes are the moves (id and Chinese name; idle at the top), edges the key sequences that
pick the next move (solid on the ground, blue in the air; dashed grey: a link of the table
that no key of this weapon picks, because another link answers its keys first).  The layout
is Graphviz's (the ``graphviz`` package writes the graph and runs ``dot``, which must be
installed: Debian's ``graphviz``); nothing here places a node by hand.
"""
from __future__ import annotations

import os
import shutil
import unicodedata
from typing import Any, Dict, Set, Tuple, Union

from .._atomic import atomic_write_bytes
from ..errors import MeteorError, OutputError

__all__ = ["combo_graph_source", "write_combo_svg", "FONT"]

#: font list for the names (the SVG names it; the viewer ships Noto Sans SC)
FONT = "Noto Sans SC, Noto Sans CJK SC, Microsoft YaHei, PingFang SC, sans-serif"
_PT = 12.0


def _width_in(text: str) -> float:
    """Inches a label needs at 12 pt: Graphviz measures CJK text with a Latin font's
    widths (too narrow); wide characters count as one em each."""
    em = sum(1.0 if unicodedata.east_asian_width(c) in "WF" else 0.6 for c in text)
    return (em * _PT + 18.0) / 72.0


def combo_graph_source(report: Dict[str, Any]) -> Any:
    """The ``graphviz.Digraph`` of a ``combos`` report (one weapon's moves)."""
    try:
        import graphviz
    except ImportError as err:   # a dependency: say how to get it
        raise MeteorError(f"--svg needs the graphviz package (pip install graphviz): {err}") from None
    g = graphviz.Digraph("combos", graph_attr={"rankdir": "LR", "fontname": FONT, "nodesep": "0.12",
                                               "ranksep": "0.6", "bgcolor": "white",
                                               "label": f"{report.get('weapon') or 'all'} combos (character "
                                                        f"{report.get('character')})", "labelloc": "t"},
                         node_attr={"shape": "box", "style": "rounded,filled", "fillcolor": "#f4f1ea",
                                    "fontname": FONT, "fontsize": str(_PT), "height": "0.3"},
                         edge_attr={"fontname": FONT, "fontsize": "10", "arrowsize": "0.6"})
    names: Dict[int, str] = {}
    for e in report["poses"]:
        names[int(e["pose"])] = e.get("name", "")
        for m in e["moves"]:
            names[int(m["pose"])] = m.get("name", "")
    names[0] = names.get(0) or "待机 (idle)"
    drawn: Set[int] = set()
    edges: Set[Tuple[int, int]] = set()
    weapon = report.get("weapon")

    def node(p: int) -> str:
        key = str(p)
        if p not in drawn:
            drawn.add(p)
            label = f"{p} {names.get(p, '')}".strip()
            g.node(key, label=label, width=f"{_width_in(label):.2f}",
                   **({"fillcolor": "#dfe8f5", "shape": "ellipse"} if p == 0 else {}))
        return key

    for e in report["poses"]:
        s = int(e["pose"])
        # the weapon's tree: from idle and the weapon's own moves (a pose outside every row, such
        # as 573, when all it leads to is the weapon's); not the weapon-changing poses (412,
        # 413) that lead into every weapon
        if s != 0 and weapon is not None and weapon not in e.get("weapons", ()) and not (
                e.get("row") is None and e.get("only_weapon") == weapon):
            continue
        for m in e["moves"]:
            t = int(m["pose"])
            if (s, t) in edges:
                continue
            edges.add((s, t))
            ground, air = list(m["picked_by"]), list(m["picked_in_air_by"])
            attrs: Dict[str, str] = {}
            if ground or air:
                attrs["label"] = " ".join(ground + [f"air {k}" for k in air])
                if air and not ground:
                    attrs.update(color="#2a5db0", fontcolor="#2a5db0")
            else:
                attrs.update(style="dashed", color="#9a9a9a")
            g.edge(node(s), node(t), **attrs)
    return g


def write_combo_svg(report: Dict[str, Any], path: Union[str, os.PathLike], *, overwrite: bool = False) -> int:
    """Lay out and write the SVG (atomically); returns the number of nodes."""
    if shutil.which("dot") is None:
        raise MeteorError("--svg needs Graphviz's dot program (Debian/Ubuntu: apt-get install graphviz; "
                          "macOS: brew install graphviz)")
    g = combo_graph_source(report)
    try:
        svg = g.pipe(format="svg", engine="dot")
    except Exception as err:   # graphviz.ExecutableNotFound / CalledProcessError: one line, not a traceback
        raise OutputError(f"{path}: Graphviz failed: {str(err)[:300]}") from None
    atomic_write_bytes(path, svg, overwrite=overwrite)
    return sum(1 for line in g.body if "->" not in line and "[" in line)
