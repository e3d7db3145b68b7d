"""The three.js the viewer ships: pinned release, its license, every file matching the
manifest, and every module the page imports (and they import) present."""
from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

import pytest

from meteor_anim.errors import MeteorError
from meteor_anim.outputs.viewer import THREE_VERSION, vendor_files

VENDOR = Path(__file__).resolve().parents[2] / "meteor_anim" / "outputs" / "viewer" / "static" / "vendor" / "three"
IMPORT = re.compile(r"""(?:\bfrom\s*|\bimport\s*\(?\s*)(['"])([^'"\s]+)\1""")


def test_pinned_version_and_license() -> None:
    assert THREE_VERSION == "0.187.0"
    assert (VENDOR / "VERSION").read_text().strip() == THREE_VERSION
    lic = (VENDOR / "LICENSE").read_text()
    assert "MIT License" in lic and "three.js authors" in lic
    assert f"REVISION = '{THREE_VERSION.split('.')[1]}'" in (VENDOR / "build" / "three.core.js").read_text()


def test_every_file_matches_the_manifest_and_nothing_is_unlisted() -> None:
    listed = {}
    for line in (VENDOR / "SHA256SUMS").read_text().splitlines():
        digest, rel = line.split("  ", 1)
        listed[rel] = digest
    on_disk = {p.relative_to(VENDOR).as_posix() for p in VENDOR.rglob("*") if p.is_file()}
    assert on_disk == set(listed) | {"SHA256SUMS", "VERSION"}
    for rel, digest in listed.items():
        assert hashlib.sha256((VENDOR / rel).read_bytes()).hexdigest() == digest, rel
    assert set(vendor_files()) == set(listed)


def test_the_import_closure_of_the_page_is_shipped() -> None:
    files = vendor_files()
    page = Path(__file__).resolve().parents[2] / "meteor_anim" / "outputs" / "viewer" / "static"
    wanted = set()
    for js in page.glob("*.js"):
        for m in IMPORT.finditer(js.read_text()):
            spec = m.group(2)
            if spec == "three":
                wanted.add("build/three.module.js")
            elif spec.startswith("three/addons/"):
                wanted.add("examples/jsm/" + spec[len("three/addons/"):])
    assert "examples/jsm/loaders/GLTFLoader.js" in wanted
    todo = list(wanted)
    while todo:
        rel = todo.pop()
        assert rel in files, f"{rel} is imported but not shipped"
        base = rel.rsplit("/", 1)[0]
        for m in IMPORT.finditer(files[rel].decode()):
            if m.group(2).startswith("."):
                dep = os.path.normpath(f"{base}/{m.group(2)}").replace(os.sep, "/")
                if dep not in wanted:
                    wanted.add(dep)
                    todo.append(dep)


def test_an_altered_file_is_refused(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import shutil

    import meteor_anim.outputs.viewer.site as site
    pkg = tmp_path / "viewer"
    shutil.copytree(VENDOR.parents[2], pkg)
    core = pkg / "static" / "vendor" / "three" / "build" / "three.core.js"
    core.write_bytes(core.read_bytes()[:-10])

    class _Files:
        @staticmethod
        def files(_name: str) -> Path:
            return pkg
    monkeypatch.setattr(site, "resources", _Files)
    with pytest.raises(MeteorError, match=r"three.core.js does not match its SHA-256"):
        site.vendor_files()
    core.unlink()
    with pytest.raises(MeteorError, match=r"three.core.js is missing"):
        site.vendor_files()


# --------------------------------------------------------------------------------------
# the CJK web font (static/vendor/fonts, made by tools/viewer/fonts.py)
# --------------------------------------------------------------------------------------
FONTS = VENDOR.parent / "fonts"


def test_the_font_is_pinned_licensed_and_matches_its_manifest() -> None:
    from meteor_anim.outputs.viewer import FONT_VERSION, font_files
    assert (FONTS / "VERSION").read_text().strip() == FONT_VERSION
    assert "SIL OPEN FONT LICENSE Version 1.1" in (FONTS / "LICENSE").read_text()
    listed = dict(reversed(line.split("  ", 1)) for line in (FONTS / "SHA256SUMS").read_text().splitlines())
    on_disk = {p.name for p in FONTS.iterdir() if p.is_file()}
    assert on_disk == set(listed) | {"SHA256SUMS", "VERSION"}
    for rel, digest in listed.items():
        assert hashlib.sha256((FONTS / rel).read_bytes()).hexdigest() == digest, rel
    assert set(font_files()) == set(listed)


def test_the_stylesheet_names_every_shipped_piece_with_its_cjk_range() -> None:
    """Each @font-face is the family the page asks for, points at a shipped WOFF2 (a file
    next to the stylesheet) and covers part of the CJK blocks; every WOFF2 is used, and
    together they cover the common hanzi (GB2312, both levels) and the pose names of the
    generated sample, which are Big5."""
    css = (FONTS / "meteor-cjk.css").read_text()
    faces = re.findall(r"@font-face\s*\{(.*?)\}", css, flags=re.DOTALL)
    woff2 = {p.name for p in FONTS.glob("*.woff2")}
    used, covered = set(), set()
    for body in faces:
        assert "font-family: 'Meteor CJK';" in body
        name = re.search(r"src: url\(([^)]+)\) format\('woff2'\);", body).group(1)
        assert name in woff2 and "/" not in name
        assert (FONTS / name).read_bytes()[:4] == b"wOF2"
        used.add(name)
        for part in re.search(r"unicode-range: ([^;]+);", body).group(1).split(","):
            a, _, b = part.strip()[2:].partition("-")
            covered.update(range(int(a, 16), int(b or a, 16) + 1))
    assert used == woff2 and len(faces) == len(woff2)
    gb2312 = set()
    for hi in range(0xB0, 0xF8):
        for lo in range(0xA1, 0xFF):
            try:
                gb2312.add(ord(bytes([hi, lo]).decode("gb2312")))
            except UnicodeDecodeError:
                pass
    assert len(gb2312) == 6763 and len(gb2312 - covered) < 50
    from meteor_anim.synthetic import POSES
    names = "".join(p.name for p in POSES)
    assert any(ord(c) > 0x2E80 for c in names) and all(ord(c) in covered for c in names if ord(c) > 0x2E80)
