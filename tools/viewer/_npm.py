"""What tools/viewer/vendor.py and fonts.py share: an npm package's files, and a pinned copy
written with its manifest."""
from __future__ import annotations

import hashlib
import shutil
import subprocess
import tarfile
import tempfile
from pathlib import Path
from typing import Dict, Iterable, Optional


def package_files(spec: str, tgz_name: str, version: str, tgz: Optional[Path] = None) -> Dict[str, bytes]:
    """The files of npm package ``spec`` (``name@version``; path under ``package/`` ->
    bytes), from ``tgz`` or from ``npm pack`` in a temporary folder; checked to be ``version``."""
    with tempfile.TemporaryDirectory() as tmp:
        if tgz is None:
            subprocess.run(["npm", "pack", spec, "--silent"], cwd=tmp, check=True)
            tgz = Path(tmp) / tgz_name
        files: Dict[str, bytes] = {}
        with tarfile.open(tgz) as tar:
            for m in tar.getmembers():
                if m.isfile() and m.name.startswith("package/"):
                    f = tar.extractfile(m)
                    assert f is not None
                    files[m.name[len("package/"):]] = f.read()
    if f'"version": "{version}"'.encode() not in files.get("package.json", b""):
        raise SystemExit(f"the package is not {spec}")
    return files


def write_pinned(dest: Path, files: Dict[str, bytes], names: Iterable[str], version: str) -> int:
    """``dest`` replaced by ``names`` of ``files``, ``VERSION`` and ``SHA256SUMS``
    (``sha256sum`` format); the bytes written."""
    if dest.exists():
        shutil.rmtree(dest)
    lines, total = [], 0
    for rel in sorted(names):
        out = dest / rel
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(files[rel])
        lines.append(f"{hashlib.sha256(files[rel]).hexdigest()}  {rel}\n")
        total += len(files[rel])
    (dest / "VERSION").write_text(version + "\n", encoding="ascii")
    (dest / "SHA256SUMS").write_text("".join(lines), encoding="ascii")
    return total
