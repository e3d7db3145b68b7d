"""What commands print: plain-text tables for people, JSON for scripts."""
from __future__ import annotations

import json
import sys
from typing import Any, Dict, List, Sequence


def emit(obj: Any, as_json: bool, human: str) -> None:
    """Print JSON (one document) or the human-readable text."""
    if as_json:
        # an stdout that cannot hold every character (cp1252, ASCII) gets \u escapes: valid JSON
        enc = (getattr(sys.stdout, "encoding", None) or "").lower().replace("-", "").replace("_", "")
        json.dump(obj, sys.stdout, ensure_ascii=enc not in ("utf8", "utf8sig"))
        sys.stdout.write("\n")
    else:
        sys.stdout.write(human.rstrip("\n") + "\n")


def _cell(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3f}"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (list, tuple)):
        return "..".join(_cell(x) for x in v) if len(v) == 2 else ", ".join(_cell(x) for x in v)
    return str(v)


#: widest a cell may be in a table (JSON output is never cut)
MAX_CELL = 32


def _clip(s: str, width: int = MAX_CELL) -> str:
    if _width(s) <= width:
        return s
    out, w = "", 0
    for ch in s:
        cw = _width(ch)
        if w + cw > width - 1:
            break
        out, w = out + ch, w + cw
    return out + "…"


def render(rows: List[Dict[str, Any]], columns: Sequence[str], clip: Sequence[str] = ("name",)) -> str:
    """Left-aligned columns, CJK-aware widths; over-long cells of ``clip`` columns cut with an ellipsis."""
    cells = [[_clip(_cell(r.get(c))) if c in clip else _cell(r.get(c)) for c in columns] for r in rows]
    widths = [max([len(c)] + [_width(row[i]) for row in cells]) for i, c in enumerate(columns)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(columns, widths)).rstrip()]
    lines.append("  ".join("-" * w for w in widths))
    for row in cells:
        lines.append("  ".join(_pad(v, w) for v, w in zip(row, widths)).rstrip())
    return "\n".join(lines)


def _width(s: str) -> int:
    # CJK characters take two columns in a terminal
    import unicodedata
    return sum(2 if unicodedata.east_asian_width(ch) in "WF" else 1 for ch in s)


def _pad(s: str, w: int) -> str:
    return s + " " * max(0, w - _width(s))
