"""A small, hardened HTTP server for the browser viewer (stdlib only).

The viewer serves a handful of fixed byte strings (the page, its scripts, three.js) and
models built on first use.  So the server never maps a URL onto the filesystem: a request
target is looked up *verbatim* in an in-memory table, or handed whole to a resolver that
matches it against exact patterns; anything else is a 404.  Traversal (``/../``,
``%2e%2e``, backslashes, NUL, overlong UTF-8, absolute URLs) is impossible by construction.

DNS rebinding (a page on another site whose host name is made to resolve to 127.0.0.1)
is refused by the ``Host`` check: only ``127.0.0.1:PORT``, ``localhost:PORT`` and the
``--host`` given are answered; any other ``Host`` (or none) gets 421.

The rest of the hardening is about not letting one client hurt the others:

* the request head is read straight from the socket under one *total* deadline (a
  slowloris client trickling a byte at a time is dropped when it expires) and a shorter
  one for its first byte (an idle socket is closed after ``idle_timeout``), with the
  request line capped (414) and the header block capped (431);
* only GET and HEAD (405 + ``Allow``); a request body is never read beyond a small bound
  (413 above it); POST only to the editor of ``view --edit`` (``post=``), from the viewer's
  own page (``Origin`` and ``Sec-Fetch-Site``: a foreign page gets 403), with the run's token,
  and a body of at most ``MAX_POST_BYTES`` read under the request deadline;
* requests that make the server work (models, previews: anything not in the fixed table)
  are refused with 403 when the browser says another site's page sent them;
* a cap on concurrent connections (excess get a 503 and are closed at once);
* every response carries ``nosniff``, a strict CSP and ``Cache-Control: no-store``;
  the connection is closed after each response (no idle keep-alive threads).
"""
from __future__ import annotations

import http.client
import io
import ipaddress
import socket
import socketserver
import sys
import threading
import time
from dataclasses import dataclass
from http import HTTPStatus
from http.server import ThreadingHTTPServer
from typing import Any, Callable, Dict, Mapping, Optional, Tuple

__all__ = ["Resource", "ViewerServer", "is_loopback", "MAX_REQUEST_LINE", "MAX_HEADER_BYTES", "MAX_BODY_BYTES",
           "MAX_POST_BYTES", "PostHandler",
           "DEFAULT_TIMEOUT", "DEFAULT_IDLE_TIMEOUT", "DEFAULT_MAX_CONNECTIONS", "Resolver"]

#: longest request line accepted (bytes, CRLF included) -> 414 beyond
MAX_REQUEST_LINE = 8192
#: largest header block accepted (bytes, after the request line) -> 431 beyond
MAX_HEADER_BYTES = 8192
#: a GET/HEAD body up to this size is drained and ignored; larger -> 413
MAX_BODY_BYTES = 4096
#: seconds a client has to send its whole request head
DEFAULT_TIMEOUT = 5.0
#: seconds a connection may stay silent before its first byte
DEFAULT_IDLE_TIMEOUT = 2.0
#: seconds a client has to take the whole response
DEFAULT_WRITE_TIMEOUT = 60.0
#: connections handled at once: well above what slow clients can pin in the time they are
#: given (32 silent sockets hold 32 slots for at most DEFAULT_IDLE_TIMEOUT)
DEFAULT_MAX_CONNECTIONS = 128
ALLOWED_METHODS = ("GET", "HEAD")


@dataclass(frozen=True)
class Resource:
    """One servable entry of the fixed route table."""

    body: bytes
    content_type: str


#: a callable answering request paths that are not in the fixed table (None = 404)
Resolver = Callable[[str], Optional["Resource"]]
#: a callable answering a POST: (path, body) -> (status, resource); only for the editor
PostHandler = Callable[[str, bytes], Tuple[int, "Resource"]]
#: largest POST body read (the editor's requests; refused with 413 above)
MAX_POST_BYTES = 64 * 1024


def is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8, ::1 (and IPv4-mapped loopback) and ``localhost``."""
    h = host.strip().strip("[]").lower()
    if h == "localhost":
        return True
    try:
        ip = ipaddress.ip_address(h.split("%", 1)[0])
    except ValueError:
        return False
    if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped is not None:
        ip = ip.ipv4_mapped
    return ip.is_loopback


def _status_line(code: int) -> str:
    try:
        phrase = HTTPStatus(code).phrase
    except ValueError:
        phrase = ""
    return f"HTTP/1.1 {code} {phrase}\r\n"


class _HeadError(Exception):
    """The request head cannot be accepted; ``code`` is the status to answer (0 = just close)."""

    def __init__(self, code: int, reason: str) -> None:
        super().__init__(reason)
        self.code = code
        self.reason = reason


class _Handler(socketserver.BaseRequestHandler):
    """One connection, one request, one response, then close."""

    server: "ViewerServer"

    def handle(self) -> None:
        sock: socket.socket = self.request
        srv = self.server
        method = "-"
        target = "-"
        try:
            now = time.monotonic()
            head, rest = self._read_head(sock, now + srv.request_timeout, now + srv.idle_timeout)
            method, target, headers = self._parse_head(head)
        except _HeadError as e:
            if e.code:
                self._respond(sock, e.code, method, target, text=e.reason + "\n")
            else:
                srv.log(f"{self.client_address[0]} dropped: {e.reason}")
            return
        except OSError:
            return
        if not srv.host_allowed(headers.get("Host")):
            self._respond(sock, 421, method, target, text="misdirected request: this server answers only "
                          f"Host {srv.allowed_hosts[0]}\n")
            return
        if method == "POST" and srv.post is not None:
            self._post(sock, target, headers, rest)
            return
        if method not in ALLOWED_METHODS:
            self._respond(sock, 405, method, target, text="method not allowed\n",
                          extra={"Allow": ", ".join(ALLOWED_METHODS)})
            return
        if headers.get("Transfer-Encoding") is not None:
            self._respond(sock, 413, method, target, text="request bodies are not accepted\n")
            return
        length = headers.get("Content-Length")
        if length is not None:
            try:
                n = int(length.strip())
                if n < 0:
                    raise ValueError
            except ValueError:
                self._respond(sock, 400, method, target, text="bad Content-Length\n")
                return
            if n > MAX_BODY_BYTES:
                self._respond(sock, 413, method, target, text="request bodies are not accepted\n")
                return
            try:  # drain the small body so closing does not reset the connection
                self._drain(sock, n - len(rest), time.monotonic() + srv.request_timeout)
            except (OSError, _HeadError):
                return
        refused = srv.cross_site(target, headers)
        if refused is not None:      # work on demand (model builds, previews) only for the viewer's own page
            self._respond(sock, 403, method, target, text=f"forbidden: not a request of the viewer's own page "
                                                          f"({refused})\n")
            return
        try:
            res = srv.lookup(target)
        except Exception as e:  # noqa: BLE001  (a model that cannot be built: say why, keep serving)
            srv.log(f"{target[:200]!r}: {e}")
            self._respond(sock, 500, method, target, text=f"{' '.join(str(e).split())[:500]}\n")
            return
        if res is None:
            self._respond(sock, 404, method, target, text="not found\n")
            return
        self._respond(sock, 200, method, target, body=res.body, content_type=res.content_type)

    def _post(self, sock: socket.socket, target: str, headers: http.client.HTTPMessage, rest: bytes) -> None:
        """An editor request: from the viewer's own page (Origin / Sec-Fetch-Site), with the
        run's token, a bounded body read under the request deadline; then ``srv.post``."""
        srv = self.server
        assert srv.post is not None
        if not srv.origin_allowed(headers) or not srv.site_allowed(headers):
            self._respond(sock, 403, "POST", target, text="forbidden: not a request of the viewer's own page\n")
            return
        if srv.token_ok is not None and not srv.token_ok(headers.get("X-Meteor-Token")):
            self._respond(sock, 403, "POST", target, text="forbidden: missing or wrong X-Meteor-Token\n")
            return
        if headers.get("Transfer-Encoding") is not None:
            self._respond(sock, 411, "POST", target, text="send a Content-Length\n")
            return
        try:
            n = int((headers.get("Content-Length") or "").strip())
            if n < 0:
                raise ValueError
        except ValueError:
            self._respond(sock, 411, "POST", target, text="send a Content-Length\n")
            return
        if n > srv.max_post_bytes:
            self._respond(sock, 413, "POST", target, text=f"request body over {srv.max_post_bytes} bytes\n")
            return
        body = rest[:n]
        deadline = time.monotonic() + srv.request_timeout
        try:
            while len(body) < n:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise _HeadError(408, "request timeout")
                sock.settimeout(left)
                chunk = sock.recv(min(n - len(body), 65536))
                if not chunk:
                    return
                body += chunk
        except (socket.timeout, TimeoutError):
            self._respond(sock, 408, "POST", target, text="request timeout\n")
            return
        except _HeadError as e:
            self._respond(sock, e.code, "POST", target, text=e.reason + "\n")
            return
        except OSError:
            return
        path = target.split("?", 1)[0]
        try:
            code, res = srv.post(path, body)
        except Exception as e:  # noqa: BLE001  (say why, keep serving)
            srv.log(f"POST {target[:200]!r}: {e}")
            self._respond(sock, 500, "POST", target, text=f"{' '.join(str(e).split())[:500]}\n")
            return
        self._respond(sock, code, "POST", target, body=res.body, content_type=res.content_type)

    # reading -------------------------------------------------------------------------
    @staticmethod
    def _read_head(sock: socket.socket, deadline: float, first_byte: Optional[float] = None) -> Tuple[bytes, bytes]:
        """Bytes up to the blank line ending the head, and whatever followed it.

        Every recv is given only the time left until ``deadline`` (``first_byte`` while
        nothing has arrived), so trickling bytes does not extend it; the buffer never grows
        past the two caps plus one recv."""
        buf = b""
        while True:
            end = buf.find(b"\r\n\r\n")
            sep = 4
            alt = buf.find(b"\n\n")
            if alt != -1 and (end == -1 or alt < end):
                end, sep = alt, 2
            nl = buf.find(b"\n")
            line_len = len(buf) if nl == -1 else nl + 1
            if line_len > MAX_REQUEST_LINE:
                raise _HeadError(414, "request line too long")
            if end != -1:
                if end + sep - line_len > MAX_HEADER_BYTES:
                    raise _HeadError(431, "request header fields too large")
                return buf[:end + sep], buf[end + sep:]
            if nl != -1 and len(buf) - line_len > MAX_HEADER_BYTES:
                raise _HeadError(431, "request header fields too large")
            left = (deadline if buf or first_byte is None else min(deadline, first_byte)) - time.monotonic()
            if left <= 0:
                raise _HeadError(408 if buf else 0, "request timeout" if buf else "idle connection")
            sock.settimeout(left)
            try:
                chunk = sock.recv(4096)
            except (socket.timeout, TimeoutError):
                raise _HeadError(408 if buf else 0, "request timeout" if buf else "idle connection") from None
            if not chunk:
                raise _HeadError(0, "client closed the connection")
            buf += chunk

    @staticmethod
    def _drain(sock: socket.socket, n: int, deadline: float) -> None:
        while n > 0:
            left = deadline - time.monotonic()
            if left <= 0:
                raise _HeadError(0, "body timeout")
            sock.settimeout(left)
            chunk = sock.recv(min(n, 4096))
            if not chunk:
                return
            n -= len(chunk)

    @staticmethod
    def _parse_head(head: bytes) -> Tuple[str, str, http.client.HTTPMessage]:
        nl = head.find(b"\n")
        line = head[:nl].rstrip(b"\r")
        try:
            text = line.decode("ascii")
        except UnicodeDecodeError:
            raise _HeadError(400, "bad request line") from None
        words = text.split(" ")
        if len(words) != 3 or not all(words):
            raise _HeadError(400, "bad request line")
        method, target, version = words
        if not version.startswith("HTTP/1.") or not method.isalpha() or not method.isupper():
            raise _HeadError(400, "bad request line")
        try:
            headers = http.client.parse_headers(io.BytesIO(head[nl + 1:]))
        except http.client.HTTPException:
            raise _HeadError(431, "too many header fields") from None
        return method, target, headers

    # writing -------------------------------------------------------------------------
    def _respond(self, sock: socket.socket, code: int, method: str, target: str, *, body: bytes = b"",
                 text: Optional[str] = None, content_type: str = "text/plain; charset=utf-8",
                 extra: Optional[Mapping[str, str]] = None) -> None:
        srv = self.server
        if text is not None:
            body = text.encode("utf-8")
        lines = [_status_line(code)]
        hdrs: Dict[str, str] = {"Content-Type": content_type, "Content-Length": str(len(body)),
                                **srv.security_headers, "Connection": "close", **(extra or {})}
        lines += [f"{k}: {v}\r\n" for k, v in hdrs.items()]
        lines.append("\r\n")
        data = "".join(lines).encode("latin-1")
        if method != "HEAD":
            data += body
        srv.log(f"{self.client_address[0]} {method} {target[:200]!r} {code} {len(body)}")
        try:
            # since Python 3.5 the timeout bounds the whole sendall, not each send
            sock.settimeout(srv.write_timeout)
            sock.sendall(data)
        except OSError:
            pass


class ViewerServer(ThreadingHTTPServer):
    """Serves ``routes`` (exact path -> :class:`Resource`), what ``resolve`` answers for
    other paths, and nothing else.

    ``timeout`` bounds the time a client has to send its request head, ``idle_timeout``
    the time before its first byte (slow and silent clients are dropped),
    ``max_connections`` the connections handled at once (excess get a 503).  Only requests
    whose ``Host`` names this server (``127.0.0.1:PORT``, ``localhost:PORT``, the ``host``
    given) are answered, others get 421.  A warning goes to ``stderr`` when the bound
    address is not loopback.
    """

    daemon_threads = True
    block_on_close = False
    resolve: Optional[Resolver] = None
    request_queue_size = 64
    allow_reuse_address = True

    def __init__(self, routes: Mapping[str, Resource], host: str = "127.0.0.1", port: int = 8000, *,
                 timeout: float = DEFAULT_TIMEOUT, write_timeout: float = DEFAULT_WRITE_TIMEOUT,
                 idle_timeout: Optional[float] = None,
                 max_connections: int = DEFAULT_MAX_CONNECTIONS, csp: Optional[str] = None,
                 resolve: Optional[Resolver] = None, post: Optional[PostHandler] = None,
                 token_ok: Optional[Callable[[Optional[str]], bool]] = None,
                 max_post_bytes: int = MAX_POST_BYTES,
                 log: Optional[Callable[[str], None]] = None, stderr: Any = None) -> None:
        idle = min(DEFAULT_IDLE_TIMEOUT, timeout) if idle_timeout is None else idle_timeout
        if timeout <= 0 or write_timeout <= 0 or idle <= 0 or max_connections < 1:
            raise ValueError("timeouts must be positive and max_connections at least 1")
        self.routes: Dict[str, Resource] = dict(routes)
        self.resolve = resolve
        self.post = post
        self.token_ok = token_ok
        self.max_post_bytes = int(max_post_bytes)
        self.request_timeout = float(timeout)
        self.idle_timeout = float(idle)
        self.write_timeout = float(write_timeout)
        self.max_connections = int(max_connections)
        self._slots = threading.BoundedSemaphore(self.max_connections)
        self._log = log
        self.security_headers: Dict[str, str] = {
            "X-Content-Type-Options": "nosniff",
            "Content-Security-Policy": csp or "default-src 'none'; frame-ancestors 'none'; base-uri 'none'",
            "Cache-Control": "no-store",
            "Referrer-Policy": "no-referrer",
            "X-Frame-Options": "DENY",
            "Cross-Origin-Opener-Policy": "same-origin",
            "Cross-Origin-Resource-Policy": "same-origin",
        }
        bind_host = host.strip("[]")
        infos = socket.getaddrinfo(bind_host, port, 0, socket.SOCK_STREAM, 0, socket.AI_PASSIVE)
        self.address_family = infos[0][0]
        super().__init__((str(infos[0][4][0]), port), _Handler)
        self.host = str(self.server_address[0])
        self.port = int(self.server_address[1])
        self.allowed_hosts = self._allowed_hosts(host)
        if not is_loopback(str(self.host)):
            print(f"meteor-anim: WARNING: the viewer is listening on {self.host}:{self.port}, which is not a "
                  f"loopback address: anyone who can reach this machine on that port can load the character. "
                  f"Use --host 127.0.0.1 to keep it local.", file=stderr or sys.stderr, flush=True)
        self._thread: Optional[threading.Thread] = None

    def server_bind(self) -> None:
        # HTTPServer.server_bind also does a reverse DNS lookup (getfqdn) we do not need
        socketserver.TCPServer.server_bind(self)
        self.server_name, self.server_port = str(self.server_address[0]), int(self.server_address[1])

    def _allowed_hosts(self, given: str) -> Tuple[str, ...]:
        """``Host`` values answered (lower case): the loopback names and the address given,
        with the port (and without it when the port is 80, as browsers send it)."""
        names = ["127.0.0.1", "localhost"]
        for h in (given.strip().lower(), self.host.lower()):
            h = h.strip("[]")
            if h:
                names.append(f"[{h}]" if ":" in h else h)
        out = [f"{n}:{self.port}" for n in dict.fromkeys(names)]
        if self.port == 80:
            out += list(dict.fromkeys(names))
        return tuple(out)

    def origin_allowed(self, headers: Any) -> bool:
        """No ``Origin`` (not a browser's cross-site request: a script with the token) or one
        naming this server (``http://`` + an allowed Host)."""
        origin = headers.get("Origin")
        if origin is None:
            return True
        o = origin.strip().lower()
        return o.startswith("http://") and o[7:] in self.allowed_hosts

    @staticmethod
    def site_allowed(headers: Any) -> bool:
        """A browser's ``Sec-Fetch-Site`` is ``same-origin`` (the page) or ``none`` (typed in
        the address bar); a request another site's page makes is ``cross-site``/``same-site``."""
        v = headers.get("Sec-Fetch-Site")
        return v is None or v.strip().lower() in ("same-origin", "none")

    def host_allowed(self, value: Optional[str]) -> bool:
        """Whether a request's ``Host`` header names this server (DNS-rebinding guard)."""
        return value is not None and value.strip().lower() in self.allowed_hosts

    @property
    def url(self) -> str:
        h = str(self.host)
        if ":" in h:
            h = f"[{h}]"
        if h in ("0.0.0.0", "[::]"):
            h = "127.0.0.1" if h == "0.0.0.0" else "[::1]"
        return f"http://{h}:{self.port}/"

    def cross_site(self, target: str, headers: Any) -> Optional[str]:
        """Why a request that would do work (anything the resolver answers: model builds) is
        refused as coming from another site, or None.  ``Host`` stops DNS rebinding; this stops
        any web page the user has open from making the viewer build every model and LOD (80
        concurrent model requests once took 566 MB): ``Sec-Fetch-Site`` (sent by every current
        browser) must be ``same-origin`` or ``none`` (typed or bookmarked), and an ``Origin``
        must be this server's.  The fixed pages stay reachable from anywhere (a link to the
        viewer is fine); only the work is refused."""
        path = target.split("?", 1)[0].split("#", 1)[0]
        if path in self.routes:
            return None
        if not self.site_allowed(headers):
            return f"Sec-Fetch-Site {headers.get('Sec-Fetch-Site', '').strip()[:40]!r}"
        if not self.origin_allowed(headers):
            return f"Origin {headers.get('Origin', '').strip()[:80]!r} is not this server"
        return None

    def lookup(self, target: str) -> Optional[Resource]:
        """The resource for a request target: its path (query dropped) looked up verbatim.
        No decoding, no normalisation, no filesystem -- anything unexpected is None."""
        if not target.startswith("/") or target.startswith("//"):
            return None
        path = target.split("?", 1)[0].split("#", 1)[0]
        res = self.routes.get(path)
        if res is None and self.resolve is not None:
            res = self.resolve(path)
        return res

    def log(self, msg: str) -> None:
        if self._log is not None:
            self._log(msg)

    # connection cap ------------------------------------------------------------------
    def process_request(self, request: Any, client_address: Any) -> None:
        if not self._slots.acquire(blocking=False):
            self._refuse(request)
            return
        try:
            super().process_request(request, client_address)
        except BaseException:
            self._slots.release()
            raise

    def process_request_thread(self, request: Any, client_address: Any) -> None:
        try:
            super().process_request_thread(request, client_address)
        finally:
            self._slots.release()

    def _refuse(self, request: socket.socket) -> None:
        """503 without reading anything, then close (runs on the accept thread: bounded)."""
        body = b"too many connections\n"
        head = _status_line(503) + "".join(f"{k}: {v}\r\n" for k, v in {
            "Content-Type": "text/plain; charset=utf-8", "Content-Length": str(len(body)),
            "Retry-After": "1", **self.security_headers, "Connection": "close"}.items()) + "\r\n"
        try:
            request.settimeout(0.5)
            request.sendall(head.encode("latin-1") + body)
        except OSError:
            pass
        self.log("refused a connection: too many at once")
        self.shutdown_request(request)

    # running -------------------------------------------------------------------------
    def start(self) -> threading.Thread:
        """Serve on a background thread (tests, embedding); :meth:`stop` ends it."""
        t = threading.Thread(target=self.serve_forever, kwargs={"poll_interval": 0.1}, daemon=True,
                             name="meteor-anim-viewer")
        t.start()
        self._thread = t
        return t

    def stop(self) -> None:
        if self._thread is not None:
            self.shutdown()
            self._thread.join(timeout=5)
            self._thread = None
        self.server_close()
