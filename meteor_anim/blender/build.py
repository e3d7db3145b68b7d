"""``meteor-anim blender-addon``: the Blender extension zip, built offline from the
installed package.

The zip is a Blender 4.2+ extension (``blender_manifest.toml``, id ``meteor_blade``) whose
``__init__.py`` registers :mod:`meteor_anim.blender.addon`; the library rides along as the
sub-package ``meteor_blade.meteor_anim``, copied from this installation (never kept in the
repository), so Blender needs nothing else: the add-on runs on Blender's own numpy, with
numba and Pillow absent (the numpy backend; Blender loads the textures).  The viewer's
static files (three.js, fonts: 2.5 MB) are left out; Blender does not serve pages.
"""
from __future__ import annotations

import io
import os
import zipfile
from pathlib import Path
from typing import Dict, List, Union

__all__ = ["ADDON_ID", "BLENDER_MIN", "manifest", "build_addon", "addon_files"]

ADDON_ID = "meteor_blade"
#: the first Blender with extensions (blender_manifest.toml)
BLENDER_MIN = "4.2.0"
#: parts of the package the add-on never uses (served to browsers only)
_SKIP_DIRS = ("outputs/viewer/static",)
#: a fixed time for every member, so the same package gives the same zip
_DATE = (2024, 7, 16, 0, 0, 0)

_INIT = '''"""Meteor Blade characters in Blender: File > Import > Meteor Blade character, File >
Export > Meteor Blade move / mesh.  Built by `meteor-anim blender-addon`; the library is
the vendored sub-package meteor_anim (see its docs/blender.md)."""
from .meteor_anim.blender.addon import register, unregister  # noqa: F401
'''


def manifest(version: str) -> str:
    """The extension's ``blender_manifest.toml`` (schema 1.0.0)."""
    return "\n".join([
        'schema_version = "1.0.0"',
        f'id = "{ADDON_ID}"',
        f'version = "{version}"',
        'name = "Meteor Blade characters"',
        'tagline = "Open the characters of Meteor Blade and send moves and meshes back"',
        'maintainer = "meteor-anim"',
        'type = "add-on"',
        'tags = ["Import-Export", "Animation"]',
        f'blender_version_min = "{BLENDER_MIN}"',
        'license = ["SPDX:MIT"]',
        '',
        '[permissions]',
        'files = "Read and write the game\'s character files (.bnc, .skc, .amb, .pos) and textures"',
        ''])


def addon_files() -> Dict[str, bytes]:
    """Archive name -> bytes of every member (the vendored package from this installation)."""
    from .. import __version__
    pkg = Path(__file__).resolve().parents[1]
    out: Dict[str, bytes] = {"blender_manifest.toml": manifest(__version__).encode("utf-8"),
                             "__init__.py": _INIT.encode("utf-8")}
    for p in sorted(pkg.rglob("*")):
        rel = p.relative_to(pkg).as_posix()
        if not p.is_file() or "__pycache__" in p.parts or p.suffix in (".pyc", ".pyo"):
            continue
        if any(rel == d or rel.startswith(d + "/") for d in _SKIP_DIRS):
            continue
        out[f"meteor_anim/{rel}"] = p.read_bytes()
    return out


def build_addon(out: Union[str, "os.PathLike[str]"], *, force: bool = False) -> Dict[str, object]:
    """Write the zip atomically; returns a summary (path, files, bytes)."""
    from .._atomic import atomic_write_bytes
    from ..errors import MeteorError, OutputError
    out = Path(out)
    if out.suffix.lower() != ".zip":
        raise MeteorError(f"{out}: the add-on is a .zip file")
    if out.exists() and not force:
        raise OutputError(f"{out} exists; pass --force to replace it")
    files = addon_files()
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in files.items():
            info = zipfile.ZipInfo(name, _DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, data)
    data = buf.getvalue()
    atomic_write_bytes(out, data, overwrite=force)
    names: List[str] = list(files)
    return {"zip": str(out), "id": ADDON_ID, "files": len(names), "bytes": len(data),
            "blender_version_min": BLENDER_MIN}
