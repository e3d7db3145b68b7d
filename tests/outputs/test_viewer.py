"""The browser viewer: its routes on the real data folder and the hardening of its server
(the page itself runs in headless Chromium in test_viewer_browser.py).

Every server here listens on 127.0.0.1 port 0 (the one 0.0.0.0 server is closed at once),
every socket has a timeout, and every server is stopped in teardown.
"""
from __future__ import annotations

import io
import json
import os
import select
import shutil
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Iterator, List, Optional, Tuple

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from meteor_anim.outputs.viewer import (
    CDN_ORIGIN,
    Site,
    build_site,
    make_server,
)
from meteor_anim.outputs.viewer.server import (
    MAX_HEADER_BYTES,
    MAX_REQUEST_LINE,
    Resource,
    ViewerServer,
    is_loopback,
)

IO_TIMEOUT = 5.0


# ---------------------------------------------------------------------------------------
# fixtures and a raw HTTP client
# ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def site(data_dir: Path) -> Site:
    return build_site(data_dir, 0)


@pytest.fixture(scope="module")
def server(site: Site) -> Iterator[ViewerServer]:
    srv = make_server(site, "127.0.0.1", 0, timeout=2.0)
    srv.start()
    try:
        yield srv
    finally:
        srv.stop()


def raw(srv: ViewerServer, data: bytes, *, timeout: float = IO_TIMEOUT) -> bytes:
    """Send ``data`` and read the whole answer (the server closes after each response)."""
    with socket.create_connection((srv.host, srv.port), timeout=timeout) as s:
        s.sendall(data)
        chunks = []
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                c = s.recv(65536)
            except ConnectionResetError:
                break
            if not c:
                break
            chunks.append(c)
        return b"".join(chunks)


def split(resp: bytes) -> Tuple[int, dict, bytes]:
    head, _, body = resp.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    code = int(lines[0].split(" ")[1])
    headers = {}
    for ln in lines[1:]:
        k, _, v = ln.partition(":")
        headers[k.strip().lower()] = v.strip()
    return code, headers, body


def host(srv: ViewerServer) -> str:
    return f"127.0.0.1:{srv.port}"


def get(srv: ViewerServer, target: str, method: str = "GET", extra: str = "",
        host_header: Optional[str] = None) -> Tuple[int, dict, bytes]:
    h = host(srv) if host_header is None else host_header
    req = f"{method} {target} HTTP/1.1\r\n{'Host: ' + h + chr(13) + chr(10) if h else ''}{extra}\r\n"
    return split(raw(srv, req.encode("latin-1")))


# ---------------------------------------------------------------------------------------
# routes and content
# ---------------------------------------------------------------------------------------
def test_routes_serve_the_right_content(server: ViewerServer, site: Site) -> None:
    code, h, body = get(server, "/")
    assert code == 200 and h["content-type"].startswith("text/html")
    assert b'type="importmap"' in body and b'src="/boot.js"' in body and b'href="/favicon.ico"' in body
    code, h, js = get(server, "/viewer.js")
    assert code == 200 and h["content-type"].startswith("text/javascript")
    assert b"GLTFLoader" in js and b"window.meteorViewer" in js and b"OrbitControls" in js
    for name in ("/boot.js", "/blend.js", "/timeline.js"):
        assert get(server, name, method="HEAD")[0] == 200, name
    code, h, ico = get(server, "/favicon.ico")
    assert code == 200 and h["content-type"] == "image/x-icon" and ico[:4] == b"\0\0\1\0"
    code, h, lj = get(server, "/api/characters.json")
    listing = json.loads(lj)
    assert code == 200 and [c["number"] for c in listing["characters"]] == [0, 1] and listing["default"] == 0
    assert listing["three"] == {"version": "0.187.0", "cdn": False}
    code, h, pj = get(server, "/api/p0.json")
    assert code == 200 and h["content-type"].startswith("application/json")
    table = json.loads(pj)
    assert table["glb"] == "/models/p0.glb" and table["character"] == 0
    code, h, glb = get(server, "/models/p0.glb")
    assert code == 200 and h["content-type"] == "model/gltf-binary"
    magic, version, total = struct.unpack("<4sII", glb[:12])
    assert magic == b"glTF" and version == 2 and total == len(glb) == int(h["content-length"])
    doc = json.loads(glb[20:20 + struct.unpack("<I", glb[12:16])[0]])
    assert doc["skins"] and doc["animations"] and doc["meshes"]
    shown = [p for p in table["poses"] if p["shown"]]
    assert len(shown) == len(doc["animations"]) > 0
    for p in shown:
        assert doc["animations"][p["animation"]]["extras"]["meteor_anim"]["id"] == p["id"] and p["duration"] > 0
        assert p["why"] is None and p["entry"]["time"] >= 0 and "blend_out" in p
    hidden = [p for p in table["poses"] if not p["shown"]]
    assert hidden and all(p["why"] for p in hidden)        # the real folder has no character.amb
    assert any("character.amb" in p["why"] for p in hidden)
    # the query string is ignored, the path is not
    assert get(server, "/api/p0.json?x=1")[0] == 200
    assert get(server, "/models/p1_300.glb", method="HEAD")[0] == 200


def test_every_response_has_the_security_headers(server: ViewerServer, site: Site) -> None:
    for target in ("/", "/models/p0.glb", "/nope", "/../x"):
        _, h, _ = get(server, target)
        assert h["x-content-type-options"] == "nosniff"
        assert h["cache-control"] == "no-store"
        csp = h["content-security-policy"]
        assert "default-src 'none'" in csp and "'unsafe-inline'" not in csp and "'unsafe-eval'" not in csp
        assert "frame-ancestors 'none'" in csp
        assert h["connection"] == "close"
    _, h, _ = get(server, "/", method="POST")
    assert h["x-content-type-options"] == "nosniff"


def test_csp_allows_exactly_the_inline_blocks_of_the_page(site: Site) -> None:
    import base64
    import hashlib
    import re
    html = site.routes["/"].body.decode()
    for kind, body in re.findall(r"<(script|style)\b[^>]*>(.*?)</\1>", html, flags=re.DOTALL):
        if body.strip():
            digest = base64.b64encode(hashlib.sha256(body.encode()).digest()).decode()
            assert f"'sha256-{digest}'" in site.csp.split(f"{kind}-src", 1)[1].split(";", 1)[0]


def test_shipped_three_is_served(server: ViewerServer, site: Site) -> None:
    assert not site.cdn and CDN_ORIGIN not in site.csp and "https:" not in site.csp
    code, h, body = get(server, "/vendor/three/build/three.module.js")
    assert code == 200 and h["content-type"].startswith("text/javascript") and b"three.core.js" in body
    for rel in ("build/three.core.js", "examples/jsm/loaders/GLTFLoader.js",
                "examples/jsm/controls/OrbitControls.js", "examples/jsm/utils/BufferGeometryUtils.js",
                "examples/jsm/utils/SkeletonUtils.js", "LICENSE"):
        assert get(server, "/vendor/three/" + rel, method="HEAD")[0] == 200, rel
    assert b"/vendor/three/build/three.module.js" in site.routes["/"].body


def test_the_cjk_font_is_served_with_its_types_in_both_modes(site: Site, data_dir: Path) -> None:
    """Pose names are Chinese: the page links the shipped font's stylesheet, the WOFF2
    pieces are served as font/woff2 (in --cdn mode too: they are ours), and the CSP lets
    fonts come from this origin only."""
    from meteor_anim.outputs.viewer import font_files
    html = site.routes["/"].body.decode("utf-8")
    assert '<link rel="stylesheet" href="/vendor/fonts/meteor-cjk.css">' in html and '"Meteor CJK"' in html
    for s in (site, build_site(data_dir, 0, cdn=True)):
        assert s.routes["/vendor/fonts/meteor-cjk.css"].content_type.startswith("text/css")
        pieces = [r for r in font_files() if r.endswith(".woff2")]
        assert len(pieces) > 50
        for rel in pieces:
            res = s.routes["/vendor/fonts/" + rel]
            assert res.content_type == "font/woff2" and res.body[:4] == b"wOF2"
        assert "font-src 'self';" in s.csp


def test_cdn_is_an_explicit_opt_in_pinned_and_named_in_page_and_csp(data_dir: Path) -> None:
    s = build_site(data_dir, cdn=True)
    assert s.cdn and not any(r.startswith("/vendor/three/") for r in s.routes)   # the font is ours: still served
    html = s.routes["/"].body.decode()
    assert "https://cdn.jsdelivr.net/npm/three@0.187.0/build/three.module.js" in html
    assert "from https://cdn.jsdelivr.net" in html
    script_src = s.csp.split("script-src", 1)[1].split(";", 1)[0]
    assert CDN_ORIGIN in script_src and "*" not in s.csp


def test_head_has_headers_but_no_body(server: ViewerServer) -> None:
    for target in ("/", "/models/p0.glb", "/api/p0.json", "/missing"):
        g_code, g_h, g_body = get(server, target)
        code, h, body = get(server, target, method="HEAD")
        assert code == g_code and body == b""
        assert h["content-length"] == g_h["content-length"] == str(len(g_body))


# ---------------------------------------------------------------------------------------
# traversal
# ---------------------------------------------------------------------------------------
TRAVERSALS = [
    "/../etc/passwd", "/../../../../../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/%2E%2E/etc/passwd",
    "/.%2e/etc/passwd", "/%252e%252e/%252e%252e/etc/passwd", "/..%5c..%5cetc%5cpasswd", "/..\\..\\etc\\passwd",
    "/\\etc\\passwd", "/models/p0.glb%00", "/p0.glb", "/poses.json", "/api/p00.json", "/api/p2.json",
    "/api/p0.json/", "/api/p-1.json", "/api/p0.JSON", "/models/p00.glb", "/models/p0_999.glb", "/models/p0_.glb",
    "/models/../api/p0.json", "/models/p0.glb/..", "/api/p99999.json", "/models/%70%30.glb", "/api/characters.json/",
    "/%00", "/viewer.js%00.html", "/%c0%ae%c0%ae/%c0%ae%c0%ae/etc/passwd",
    "/%c0%af", "/%e0%80%ae%e0%80%ae/etc/passwd", "http://127.0.0.1/etc/passwd", "http://127.0.0.1:1/",
    "//etc/passwd", "//127.0.0.1/p0.glb", "/%2fetc%2fpasswd", "/%2F", "/./viewer.js", "/viewer.js/",
    "/viewer.js/.", "/VIEWER.JS", "/viewer.js%20", "/%76iewer.js", "/static/index.html", "/index.html",
    "/static/viewer.js", "/pyproject.toml", "/meteor_anim/outputs/viewer/server.py", "/P0.bnc",
    "/characters/P0.bnc", "/p1.glb", "/p00.glb", "/models/P0.glb", "/vendor/three/VERSION", "/vendor/three/package.json", "/vendor/three/SHA256SUMS",
    "/vendor/three/../../../../etc/passwd", "/vendor/three/build/../package.json",
    "/vendor/three/build/three.module.js/../../package.json", "/vendor/three/src/Three.js",
    "/vendor/three/examples/jsm/loaders/OBJLoader.js", "/vendor/three/examples/jsm/loaders/../../../package.json",
    "*", "/proc/self/environ", "/.git/config", "/..;/etc/passwd", "/;/../etc/passwd",
]


@pytest.mark.parametrize("target", TRAVERSALS)
def test_traversal_attempts_are_404_and_leak_nothing(server: ViewerServer, target: str) -> None:
    code, h, body = get(server, target)
    assert code == 404, target
    assert body == b"not found\n"
    assert h["content-type"].startswith("text/plain")


def test_raw_non_ascii_and_nul_in_the_request_line_are_refused(server: ViewerServer) -> None:
    for line in (b"GET /\xc0\xae\xc0\xae/etc/passwd HTTP/1.1", b"GET /\x00 HTTP/1.1", b"GET /\xff HTTP/1.1",
                 b"GET  / HTTP/1.1", b"GET / HTTP/1.1 extra", b"GET /", b"get / HTTP/1.1", b"GET / FTP/1.0"):
        code, _, body = split(raw(server, line + b"\r\nHost: " + host(server).encode() + b"\r\n\r\n"))
        assert code in (400, 404), line
        assert b"root:" not in body and len(body) < 100


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=60))
def test_lookup_answers_only_exact_table_keys(target: str) -> None:
    routes = {"/": Resource(b"a", "text/plain"), "/viewer.js": Resource(b"b", "text/plain")}
    srv = ViewerServer.__new__(ViewerServer)   # lookup needs no socket
    srv.routes = routes
    res = srv.lookup(target)
    path = target.split("?", 1)[0].split("#", 1)[0]
    if res is not None:
        assert path in routes and routes[path] is res and target.startswith("/") and not target.startswith("//")


# ---------------------------------------------------------------------------------------
# methods, limits, bodies
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["POST", "PUT", "DELETE", "OPTIONS", "PATCH", "TRACE", "CONNECT", "PROPFIND"])
def test_other_methods_are_405_with_allow(server: ViewerServer, method: str) -> None:
    code, h, _ = get(server, "/", method=method)
    assert code == 405 and h["allow"] == "GET, HEAD"


def test_post_with_a_small_body_is_405(server: ViewerServer) -> None:
    code, h, _ = split(raw(server, f"POST /models/p0.glb HTTP/1.1\r\nHost: {host(server)}\r\nContent-Length: 5\r\n"
                                   f"\r\nhello".encode()))
    assert code == 405 and h["allow"] == "GET, HEAD"


def test_oversized_request_line_is_414(server: ViewerServer) -> None:
    code, _, _ = get(server, "/" + "a" * MAX_REQUEST_LINE)
    assert code == 414
    # without any newline at all, the server stops reading at the cap
    assert split(raw(server, b"GET /" + b"a" * (4 * MAX_REQUEST_LINE)))[0] == 414
    # just under the cap is an ordinary 404
    assert get(server, "/" + "a" * (MAX_REQUEST_LINE - 100))[0] == 404


def test_oversized_headers_are_431(server: ViewerServer) -> None:
    big = "".join(f"X-Pad-{i}: {'v' * 500}\r\n" for i in range(20))
    assert get(server, "/", extra=big)[0] == 431
    assert get(server, "/", extra=f"X-One: {'v' * (MAX_HEADER_BYTES + 10)}\r\n")[0] == 431
    many = "".join(f"X-{i}: 1\r\n" for i in range(150))    # small, but more than http.client allows
    assert get(server, "/", extra=many)[0] == 431
    assert get(server, "/", extra="X-Ok: 1\r\n" * 10)[0] == 200


def test_body_on_get_is_ignored_or_refused(server: ViewerServer) -> None:
    code, _, body = split(raw(server, f"GET /api/characters.json HTTP/1.1\r\nHost: {host(server)}\r\n"
                                      f"Content-Length: 11\r\n\r\nhello world".encode()))
    assert code == 200 and json.loads(body)["default"] == 0
    t0 = time.monotonic()   # a huge declared body is refused without waiting for it
    assert get(server, "/", extra="Content-Length: 1000000000\r\n")[0] == 413
    assert time.monotonic() - t0 < 1.5
    assert get(server, "/", extra="Transfer-Encoding: chunked\r\n")[0] == 413
    assert get(server, "/", extra="Content-Length: -1\r\n")[0] == 400
    assert get(server, "/", extra="Content-Length: lots\r\n")[0] == 400


# ---------------------------------------------------------------------------------------
# slow clients and the connection cap
# ---------------------------------------------------------------------------------------
def _closed_within(s: socket.socket, seconds: float) -> Tuple[bool, bytes]:
    """(server ended the connection within ``seconds``, what it sent)."""
    deadline = time.monotonic() + seconds
    got = b""
    while time.monotonic() < deadline:
        r, _, _ = select.select([s], [], [], max(0.0, deadline - time.monotonic()))
        if not r:
            break
        try:
            c = s.recv(4096)
        except (ConnectionResetError, OSError):
            return True, got
        if not c:
            return True, got
        got += c
    return False, got


def test_slowloris_is_dropped_while_normal_requests_succeed(site: Site) -> None:
    srv = make_server(site, "127.0.0.1", 0, timeout=0.6)
    srv.start()
    try:
        slow = socket.create_connection((srv.host, srv.port), timeout=IO_TIMEOUT)
        idle = socket.create_connection((srv.host, srv.port), timeout=IO_TIMEOUT)
        try:
            t0 = time.monotonic()
            slow.sendall(b"GET / HTTP/1.1\r\nHost: x\r\n")          # partial head, then silence
            assert get(srv, "/api/characters.json")[0] == 200                # others are served meanwhile
            closed, got = _closed_within(slow, 3.0)
            assert closed and time.monotonic() - t0 < 3.0
            assert got == b"" or got.startswith(b"HTTP/1.1 408")
            closed, got = _closed_within(idle, 3.0)                 # never sent a byte: just closed
            assert closed and got == b""
        finally:
            slow.close()
            idle.close()
    finally:
        srv.stop()


def test_trickling_client_is_dropped_at_the_total_deadline(site: Site) -> None:
    """One byte every 0.1 s keeps each recv short; the deadline is for the whole head."""
    srv = make_server(site, "127.0.0.1", 0, timeout=0.5)
    srv.start()
    try:
        with socket.create_connection((srv.host, srv.port), timeout=IO_TIMEOUT) as s:
            t0 = time.monotonic()
            closed = False
            payload = b"GET / HTTP/1.1\r\nX-Slow: " + b"a" * 1000
            for b in payload:
                try:
                    s.sendall(bytes([b]))
                except OSError:
                    closed = True
                    break
                closed, _ = _closed_within(s, 0.1)
                if closed or time.monotonic() - t0 > 4:
                    break
            assert closed and time.monotonic() - t0 < 2.5
    finally:
        srv.stop()


def test_connection_cap_refuses_the_excess_with_503(site: Site) -> None:
    srv = make_server(site, "127.0.0.1", 0, timeout=3.0, max_connections=2)
    srv.start()
    held: List[socket.socket] = []
    try:
        for _ in range(2):
            s = socket.create_connection((srv.host, srv.port), timeout=IO_TIMEOUT)
            s.sendall(b"GET / HTTP/1.1\r\n")
            held.append(s)
        time.sleep(0.3)   # let the accept loop hand both to their threads
        code, h, _ = get(srv, "/")
        assert code == 503 and h.get("retry-after") == "1"
        for s in held:
            s.close()
        deadline = time.monotonic() + 5     # the slots come back once the handlers notice
        while time.monotonic() < deadline:
            if get(srv, "/")[0] == 200:
                break
            time.sleep(0.1)
        else:
            pytest.fail("connection slots were not released")
    finally:
        for s in held:
            s.close()
        srv.stop()


# ---------------------------------------------------------------------------------------
# binding, warning, CLI, shutdown
# ---------------------------------------------------------------------------------------
def test_loopback_detection() -> None:
    for h in ("127.0.0.1", "127.1.2.3", "::1", "[::1]", "localhost", "LOCALHOST", "::ffff:127.0.0.1"):
        assert is_loopback(h), h
    for h in ("0.0.0.0", "::", "192.168.1.2", "10.0.0.1", "example.com", "", "127.0.0.1.example.com"):
        assert not is_loopback(h), h


def test_non_loopback_bind_prints_a_warning() -> None:
    routes = {"/": Resource(b"x", "text/plain")}
    err = io.StringIO()
    srv = ViewerServer(routes, "0.0.0.0", 0, stderr=err)
    srv.server_close()          # never served: it stays up only for the constructor
    assert "WARNING" in err.getvalue() and "not a loopback" in err.getvalue()
    err = io.StringIO()
    ViewerServer(routes, "127.0.0.1", 0, stderr=err).server_close()
    assert err.getvalue() == ""


def test_cli_serves_and_stops_cleanly_on_ctrl_c(data_dir: Path) -> None:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, "-m", "meteor_anim.cli.main", "view", str(data_dir), "-c", "0",
                          "--port", "0", "--no-browser", "--poses", "0-30"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True)
    try:
        line = ""
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and "http://" not in line:
            r, _, _ = select.select([p.stdout], [], [], 1.0)
            if r:
                line = p.stdout.readline()
                if not line:
                    break
        assert "http://127.0.0.1:" in line, (line, p.poll())
        url = line.split("http://", 1)[1].split()[0].rstrip("/")
        host, port = url.split(":")
        with socket.create_connection((host, int(port)), timeout=IO_TIMEOUT) as s:
            s.sendall(f"GET /api/p0.json HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n".encode())
            data = b""
            while True:
                c = s.recv(65536)
                if not c:
                    break
                data += c
        code, _, body = split(data)
        assert code == 200 and all(q["id"] <= 30 for q in json.loads(body)["poses"] if q["shown"])
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=10)
        assert p.returncode == 0, err
        assert "viewer stopped" in err and "Traceback" not in err
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate(timeout=5)


# ---------------------------------------------------------------------------------------
# Host check (DNS rebinding), idle clients, the model cache
# ---------------------------------------------------------------------------------------
def test_foreign_host_gets_421(server: ViewerServer) -> None:
    port = server.port
    for h in ("evil.example", f"evil.example:{port}", f"127.0.0.1:{port + 1}", "127.0.0.1", f"127.0.0.2:{port}",
              f"localhost.evil.example:{port}", f"127.0.0.1:{port}.evil.example", f"[::1]:{port}", "", " "):
        code, hdrs, body = get(server, "/api/characters.json", host_header=h or None) if h else \
            split(raw(server, b"GET /api/characters.json HTTP/1.1\r\n\r\n"))
        assert code == 421, h
        assert b"characters" not in body and hdrs["x-content-type-options"] == "nosniff"
    for h in (f"127.0.0.1:{port}", f"localhost:{port}", f"LOCALHOST:{port}"):
        assert get(server, "/api/characters.json", host_header=h)[0] == 200, h
    # the 421 comes before anything else is looked at
    assert get(server, "/nope", method="DELETE", host_header="evil.example")[0] == 421


def test_the_host_given_is_answered(site: Site) -> None:
    srv = make_server(site, "localhost", 0)
    srv.start()
    try:
        assert f"localhost:{srv.port}" in srv.allowed_hosts
        assert get(srv, "/", host_header=f"localhost:{srv.port}")[0] == 200
        assert get(srv, "/", host_header=f"attacker.test:{srv.port}")[0] == 421
    finally:
        srv.stop()


def test_32_slow_clients_do_not_lock_others_out(site: Site) -> None:
    srv = make_server(site, "127.0.0.1", 0)       # the defaults, as `meteor-anim view` runs it
    srv.start()
    held: List[socket.socket] = []
    try:
        for i in range(32):
            s = socket.create_connection((srv.host, srv.port), timeout=IO_TIMEOUT)
            if i % 2:
                s.sendall(b"GET / HTTP/1.1\r\nHost: ")     # half a head, then silence
            held.append(s)
        time.sleep(0.3)
        for _ in range(5):                                  # others are served at once
            assert get(srv, "/api/characters.json")[0] == 200
        t0 = time.monotonic()                               # and the silent ones are let go
        for s in held[::2]:
            closed, got = _closed_within(s, 10.0)
            assert closed and got == b""
        assert time.monotonic() - t0 < srv.idle_timeout + 2.0
    finally:
        for s in held:
            s.close()
        srv.stop()


def test_models_are_built_once_and_rebuilt_when_a_file_changes(synth_folder: Path, tmp_path: Path) -> None:
    from meteor_anim.outputs.viewer import Catalogue
    folder = tmp_path / "game"
    shutil.copytree(synth_folder, folder)
    cat = Catalogue(folder, poses=[0, 1, 2])
    a = cat.resolve("/models/p1.glb")
    assert a is not None and cat.builds == 1
    assert cat.resolve("/api/p1.json") is not None and cat.resolve("/models/p1.glb") is a and cat.builds == 1
    assert cat.resolve("/models/p1_300.glb") is not None and cat.builds == 2      # another LOD, another model
    pos = next((folder / "Model").glob("P1.POS"))
    pos.write_bytes(pos.read_bytes() + b"\n")               # same poses, different bytes
    b = cat.resolve("/models/p1.glb")
    assert b is not None and b is not a and cat.builds == 3
    assert cat.resolve("/models/p7.glb") is None and cat.resolve("/api/p7.json") is None


def test_pose_rows_carry_the_games_entry_frames_and_blend_times(synth_folder: Path) -> None:
    """Entry frames and blend times come from the game's clock rules (model.timing), with the
    entry frame's time on the exported clip's own clock."""
    from meteor_anim.model.character import load_character
    from meteor_anim.model.timing import CUT_IN, NATURAL_END, PoseTiming, blend_time
    from meteor_anim.outputs.viewer import Catalogue
    cat = Catalogue(synth_folder)
    table = cat.pose_table(0)
    ch = load_character(synth_folder, 0, with_mesh=False)
    by_id = ch.poses.by_id()
    checked = {"blend_first": 0, "after_attack_differs": 0, "next_pose": 0}
    for row in table["poses"]:
        if not row["shown"]:
            continue
        p = by_id[row["id"]]
        pt = PoseTiming.from_pose(p, fps=ch.sources[p.source].fps)
        tl = ch.timing(p)
        for tag, after in (("entry", False), ("entry_after_attack", True)):
            assert row[tag]["frame"] == pt.entry(after)
            assert row[tag]["time"] == round(float(tl.key_times[row[tag]["frame"] - p.start]), 6)
        assert row["blend_out"] == {"cut_in": round(blend_time(pt, CUT_IN), 6),
                                    "natural_end": round(blend_time(pt, NATURAL_END), 6)}
        assert row["is_attack"] == bool(p.attacks)
        if p.segments and p.segments[0].kind == "blend" and not (p.loop_start and p.loop_end):
            assert row["entry"]["frame"] == max(p.segments[0].start, p.start)   # a Blend: its start
            checked["blend_first"] += 1
        if row["entry"]["frame"] != row["entry_after_attack"]["frame"]:
            checked["after_attack_differs"] += 1
        if p.next_poses and (p.next_poses[-1].time or 0) > 0.01:
            assert row["blend_out"]["cut_in"] == round(p.next_poses[-1].time, 6)   # the NextPose Time
            checked["next_pose"] += 1
        elif not p.next_poses:
            assert row["blend_out"] == {"cut_in": 0.0, "natural_end": 0.1}
    assert all(checked.values()), checked


def test_served_models_use_mask_unless_blend_is_asked(data_dir: Path) -> None:
    from meteor_anim.outputs.viewer import Catalogue
    for alpha, want in (("mask", ("MASK", 0.5)), ("blend", ("BLEND", None))):
        glb = Catalogue(data_dir, alpha=alpha, poses=[0]).glb(0)
        doc = json.loads(glb[20:20 + struct.unpack("<I", glb[12:16])[0]])
        modes = {(m.get("alphaMode", "OPAQUE"), m.get("alphaCutoff")) for m in doc["materials"]}
        assert modes == {want, ("OPAQUE", None)}, (alpha, modes)
