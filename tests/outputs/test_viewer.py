"""The browser viewer: its fixed routes on the real P0 and the hardening of its server.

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
from typing import Iterator, List, Tuple

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from meteor_anim.outputs.viewer import (
    CDN_ORIGIN,
    Site,
    build_routes,
    build_site,
    find_three_dir,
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


def get(srv: ViewerServer, target: str, method: str = "GET", extra: str = "") -> Tuple[int, dict, bytes]:
    req = f"{method} {target} HTTP/1.1\r\nHost: 127.0.0.1\r\n{extra}\r\n".encode("latin-1")
    return split(raw(srv, req))


# ---------------------------------------------------------------------------------------
# routes and content
# ---------------------------------------------------------------------------------------
def test_routes_serve_the_right_content(server: ViewerServer, site: Site) -> None:
    code, h, body = get(server, "/")
    assert code == 200 and h["content-type"].startswith("text/html")
    assert b'type="importmap"' in body and b'src="/viewer.js"' in body and b"p0" in body
    code, h, js = get(server, "/viewer.js")
    assert code == 200 and h["content-type"].startswith("text/javascript")
    assert b"GLTFLoader" in js and b"AnimationMixer" in js and b"OrbitControls" in js
    code, h, glb = get(server, "/p0.glb")
    assert code == 200 and h["content-type"] == "model/gltf-binary"
    magic, version, total = struct.unpack("<4sII", glb[:12])
    assert magic == b"glTF" and version == 2 and total == len(glb) == int(h["content-length"])
    doc = json.loads(glb[20:20 + struct.unpack("<I", glb[12:16])[0]])
    assert doc["skins"] and doc["animations"] and doc["meshes"]
    code, h, pj = get(server, "/poses.json")
    assert code == 200 and h["content-type"].startswith("application/json")
    table = json.loads(pj)
    assert table["glb"] == "/p0.glb" and table["character"] == 0
    assert len(table["poses"]) == len(doc["animations"]) > 0
    for i, p in enumerate(table["poses"]):
        assert set(p) >= {"id", "name", "duration", "loop"} and p["animation"] == i and p["duration"] > 0
    # the query string is ignored, the path is not
    assert get(server, "/poses.json?x=1")[0] == 200


def test_every_response_has_the_security_headers(server: ViewerServer, site: Site) -> None:
    for target in ("/", "/p0.glb", "/nope", "/../x"):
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


def test_local_three_is_served_when_present(server: ViewerServer, site: Site) -> None:
    if find_three_dir() is None:
        pytest.skip("no local three.js (npm ci in tools/viewer); the CDN test covers the fallback")
    assert not site.cdn and CDN_ORIGIN not in site.csp and "https:" not in site.csp
    code, h, body = get(server, "/vendor/three/build/three.module.js")
    assert code == 200 and h["content-type"].startswith("text/javascript") and b"three.core.js" in body
    for rel in ("build/three.core.js", "examples/jsm/loaders/GLTFLoader.js",
                "examples/jsm/controls/OrbitControls.js", "examples/jsm/utils/BufferGeometryUtils.js"):
        assert get(server, "/vendor/three/" + rel, method="HEAD")[0] == 200
    assert b"/vendor/three/build/three.module.js" in site.routes["/"].body


def test_cdn_fallback_is_pinned_and_named_in_page_and_csp() -> None:
    s = build_routes(b"glTF" + b"\0" * 8, 3, [], three_dir=None)
    assert s.cdn and not any(r.startswith("/vendor/") for r in s.routes)
    html = s.routes["/"].body.decode()
    assert "https://cdn.jsdelivr.net/npm/three@0.187.0/build/three.module.js" in html
    assert "loaded from https://cdn.jsdelivr.net" in html
    script_src = s.csp.split("script-src", 1)[1].split(";", 1)[0]
    assert CDN_ORIGIN in script_src and "*" not in s.csp
    assert set(s.routes) == {"/", "/viewer.js", "/p3.glb", "/poses.json"}


def test_head_has_headers_but_no_body(server: ViewerServer) -> None:
    for target in ("/", "/p0.glb", "/poses.json", "/missing"):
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
    "/\\etc\\passwd", "/p0.glb%00", "/%00", "/viewer.js%00.html", "/%c0%ae%c0%ae/%c0%ae%c0%ae/etc/passwd",
    "/%c0%af", "/%e0%80%ae%e0%80%ae/etc/passwd", "http://127.0.0.1/etc/passwd", "http://127.0.0.1:1/",
    "//etc/passwd", "//127.0.0.1/p0.glb", "/%2fetc%2fpasswd", "/%2F", "/./viewer.js", "/viewer.js/",
    "/viewer.js/.", "/VIEWER.JS", "/viewer.js%20", "/%76iewer.js", "/static/index.html", "/index.html",
    "/static/viewer.js", "/pyproject.toml", "/meteor_anim/outputs/viewer/server.py", "/P0.bnc",
    "/characters/P0.bnc", "/p1.glb", "/p00.glb", "/vendor/three/package.json",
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
        code, _, body = split(raw(server, line + b"\r\nHost: x\r\n\r\n"))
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
    code, h, _ = split(raw(server, b"POST /p0.glb HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\n\r\nhello"))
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
    code, _, body = split(raw(server, b"GET /poses.json HTTP/1.1\r\nHost: x\r\nContent-Length: 11\r\n\r\nhello world"))
    assert code == 200 and json.loads(body)["character"] == 0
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
            assert get(srv, "/poses.json")[0] == 200                # others are served meanwhile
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
            s.sendall(b"GET /poses.json HTTP/1.1\r\nHost: x\r\n\r\n")
            data = b""
            while True:
                c = s.recv(65536)
                if not c:
                    break
                data += c
        code, _, body = split(data)
        assert code == 200 and all(q["id"] <= 30 for q in json.loads(body)["poses"])
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=10)
        assert p.returncode == 0, err
        assert "viewer stopped" in err and "Traceback" not in err
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate(timeout=5)


@pytest.mark.skipif(not Path("/usr/bin/chromium").exists(), reason="/usr/bin/chromium not installed")
def test_headless_chromium_shows_the_canvas(server: ViewerServer, tmp_path: Path) -> None:
    exe = shutil.which("chromium") or "/usr/bin/chromium"
    # software WebGL (SwiftShader) must be allowed explicitly; no network beyond loopback
    r = subprocess.run([exe, "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader",
                        "--enable-unsafe-swiftshader", "--disable-quic", "--no-first-run",
                        "--disable-background-networking", "--disable-component-update", "--disable-sync",
                        f"--user-data-dir={tmp_path / 'chromium'}",
                        "--virtual-time-budget=8000", "--dump-dom", server.url],
                       check=False, capture_output=True, text=True, timeout=60)
    assert "<canvas" in r.stdout, r.stderr[-2000:]
