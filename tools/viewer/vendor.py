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
import hashlib
import os
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path
from typing import Dict, List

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
    with tempfile.TemporaryDirectory() as tmp:
        tgz = args.tgz
        if tgz is None:
            subprocess.run(["npm", "pack", f"three@{args.version}", "--silent"], cwd=tmp, check=True)
            tgz = Path(tmp) / f"three-{args.version}.tgz"
        files: Dict[str, bytes] = {}
        with tarfile.open(tgz) as tar:
            for m in tar.getmembers():
                if m.isfile() and m.name.startswith("package/"):
                    f = tar.extractfile(m)
                    assert f is not None
                    files[m.name[len("package/"):]] = f.read()
    pkg = files.get("package.json", b"")
    if f'"version": "{args.version}"'.encode() not in pkg:
        raise SystemExit(f"the package is not three {args.version}")
    chosen = closure(files) + ["LICENSE"]
    if DEST.exists():
        shutil.rmtree(DEST)
    lines = []
    for rel in sorted(chosen):
        out = DEST / rel
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(files[rel])
        lines.append(f"{hashlib.sha256(files[rel]).hexdigest()}  {rel}\n")
    (DEST / "VERSION").write_text(args.version + "\n", encoding="ascii")
    (DEST / "SHA256SUMS").write_text("".join(lines), encoding="ascii")
    total = sum(len(files[r]) for r in chosen)
    print(f"three {args.version}: {len(chosen)} files, {total / 1e6:.2f} MB -> {DEST.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
