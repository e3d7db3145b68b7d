#!/usr/bin/env python3
"""Refresh the CJK web font the viewer ships (meteor_anim/outputs/viewer/static/vendor/fonts).

    python tools/viewer/fonts.py [--version 5.3.0] [--tgz fontsource-noto-sans-sc-5.3.0.tgz]

Pose names are Chinese (Big5 or GBK in the files).  On a machine without CJK fonts -- a
fresh Linux box, a container, headless Chromium -- the viewer drew them as empty boxes, so
the package ships Noto Sans SC (SIL Open Font License), regular weight, as the
@fontsource/noto-sans-sc npm package cuts it: ~100 WOFF2 files of a few thousand glyphs
each, every one with the ``unicode-range`` it covers, so the browser fetches only those
that the names on screen need.  Only the files covering CJK (ideographs, radicals, kana,
CJK and full-width punctuation) are kept; Latin text stays in the system font.

Without --tgz it runs ``npm pack @fontsource/noto-sans-sc@VERSION`` (the npm registry,
through npm) in a temporary folder.  It writes ``meteor-cjk.css`` (the @font-face rules,
family "Meteor CJK", URLs relative to the stylesheet), the WOFF2 files, LICENSE, VERSION and
``SHA256SUMS``; ``tests/outputs/test_viewer_vendor.py`` checks the copy against the manifest.
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import List, Tuple

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _npm import package_files, write_pinned  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DEST = ROOT / "meteor_anim" / "outputs" / "viewer" / "static" / "vendor" / "fonts"
PACKAGE = "@fontsource/noto-sans-sc"
FAMILY = "Meteor CJK"
#: the blocks a face must touch to be kept: CJK radicals .. CJK unified ideographs,
#: compatibility ideographs, vertical/compatibility forms, half- and full-width forms,
#: the supplementary ideograph planes
CJK = ((0x2E80, 0x9FFF), (0xF900, 0xFAFF), (0xFE10, 0xFE1F), (0xFE30, 0xFE4F), (0xFF00, 0xFFEF),
       (0x20000, 0x3FFFF))
FACE = re.compile(r"@font-face\s*\{(.*?)\}", re.DOTALL)
SRC = re.compile(r"url\(\./files/([A-Za-z0-9_.-]+\.woff2)\)")
RANGE = re.compile(r"unicode-range:\s*([^;]+);")


def ranges(text: str) -> List[Tuple[int, int]]:
    out = []
    for part in text.split(","):
        part = part.strip()
        if not part.upper().startswith("U+"):
            raise SystemExit(f"unexpected unicode-range item {part!r}")
        a, _, b = part[2:].partition("-")
        out.append((int(a, 16), int(b or a, 16)))
    return out


def touches_cjk(rs: List[Tuple[int, int]]) -> bool:
    return any(a <= hi and lo <= b for a, b in rs for lo, hi in CJK)


def main(argv: List[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--version", default="5.3.0")
    ap.add_argument("--tgz", type=Path, default=None, help="an already packed fontsource-noto-sans-sc-VERSION.tgz")
    args = ap.parse_args(argv)
    files = package_files(f"{PACKAGE}@{args.version}", f"fontsource-noto-sans-sc-{args.version}.tgz", args.version,
                          args.tgz)
    css = files["400.css"].decode("utf-8")
    rules: List[str] = []
    chosen: List[str] = []
    for body in FACE.findall(css):
        src, rng = SRC.search(body), RANGE.search(body)
        if src is None or rng is None or "font-style: normal" not in body:
            raise SystemExit(f"unexpected @font-face in 400.css: {body.strip()[:120]}")
        if not touches_cjk(ranges(rng.group(1))):
            continue
        name = src.group(1)
        chosen.append(name)
        rules.append("@font-face {\n"
                     f"  font-family: '{FAMILY}';\n  font-style: normal;\n  font-display: swap;\n"
                     f"  font-weight: 400;\n  src: url({name}) format('woff2');\n"
                     f"  unicode-range: {rng.group(1).strip()};\n}}\n")
    head = (f"/* {PACKAGE} {args.version} (Noto Sans SC, SIL Open Font License 1.1: LICENSE), "
            f"the faces covering CJK, as '{FAMILY}'; made by tools/viewer/fonts.py */\n")
    out_files = {"meteor-cjk.css": (head + "\n".join(rules)).encode("utf-8"), "LICENSE": files["LICENSE"]}
    for name in chosen:
        out_files[name] = files["files/" + name]
    total = write_pinned(DEST, out_files, out_files, args.version)
    print(f"{PACKAGE} {args.version}: {len(chosen)} faces, {total / 1e6:.2f} MB -> {DEST.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
