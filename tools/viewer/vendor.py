#!/usr/bin/env python3
"""Refresh the pinned copy of three.js the viewer ships (meteor_anim/outputs/viewer/static/vendor/three).

    python tools/viewer/vendor.py [--version 0.187.0] [--tgz three-0.187.0.tgz]

Without --tgz it runs ``npm pack three@VERSION`` (the npm registry, through npm) in a
temporary folder.  From the package it copies only the modules the page imports and the
files they import (relative imports followed), plus LICENSE, and writes ``SHA256SUMS``
(``sha256sum`` format) and ``VERSION``.  ``tests/outputs/test_viewer_vendor.py`` checks the
copy against that manifest, so an edited or truncated file fails the tests.
"""
from __future__ import annotations

import argparse
import os
import re
import sys
from pathlib import Path
from typing import Dict, List

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _npm import package_files, write_pinned  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DEST = ROOT / "meteor_anim" / "outputs" / "viewer" / "static" / "vendor" / "three"
ENTRIES = ("build/three.module.js", "examples/jsm/loaders/GLTFLoader.js", "examples/jsm/controls/OrbitControls.js")
IMPORT = re.compile(r"""(?:\bfrom\s*|\bimport\s*\(?\s*)(['"])(\.{1,2}/[^'"\s]+)\1""")


def closure(files: Dict[str, bytes]) -> List[str]:
    """ENTRIES and every file they import by relative path, sorted."""
    seen: List[str] = []
    todo = list(ENTRIES)
    while todo:
        rel = todo.pop()
        if rel in seen:
            continue
        if rel not in files:
            raise SystemExit(f"three.js package: {rel} is missing")
        seen.append(rel)
        base = rel.rsplit("/", 1)[0]
        for m in IMPORT.finditer(files[rel].decode("utf-8", "replace")):
            todo.append(os.path.normpath(f"{base}/{m.group(2)}").replace(os.sep, "/"))
    return sorted(seen)


def main(argv: List[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--version", default="0.187.0")
    ap.add_argument("--tgz", type=Path, default=None, help="an already packed three-VERSION.tgz")
    args = ap.parse_args(argv)
    files = package_files(f"three@{args.version}", f"three-{args.version}.tgz", args.version, args.tgz)
    chosen = closure(files) + ["LICENSE"]
    total = write_pinned(DEST, files, chosen, args.version)
    print(f"three {args.version}: {len(chosen)} files, {total / 1e6:.2f} MB -> {DEST.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
