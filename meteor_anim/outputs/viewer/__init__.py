"""The browser viewer: every character of a game folder in one offline three.js page,
served from memory by a hardened local HTTP server (see docs/viewer.md).

:mod:`.site` assembles the page, the shipped three.js and the CSP; :mod:`.models` builds
each character's GLB and pose table on first use, cached by file content;
:mod:`.server` answers only those; :mod:`.editor` is ``view --edit``'s pose-table editor.
"""
from .editor import Editor, EditSession
from .models import Catalogue, pose_clock, transition_fields, why_not_playable
from .server import Resource, ViewerServer, is_loopback
from .site import (CDN_BASE, CDN_ORIGIN, FONT_VERSION, THREE_VERSION, Site, build_routes, build_site, font_files,
                   make_server, vendor_files)

__all__ = ["THREE_VERSION", "FONT_VERSION", "font_files", "CDN_ORIGIN", "CDN_BASE", "Site", "Catalogue", "build_site", "build_routes",
           "make_server", "vendor_files", "pose_clock", "transition_fields", "why_not_playable", "Resource", "ViewerServer",
           "is_loopback", "Editor", "EditSession"]
