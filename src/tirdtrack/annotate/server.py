"""The annotator's HTTP server (standard library ``ThreadingHTTPServer``, no dependencies).

It serves exactly these routes and nothing else (no file system paths, no directory listing):

=======  ==========================================  ============================================
method   path                                        answer
=======  ==========================================  ============================================
GET      ``/``                                       the page
GET      ``/static/app.js``, ``/static/app.css``     its script and style (package data)
GET      ``/api/dataset``                            the sequences, the tracker, the status codes
GET      ``/api/progress``                           tracking progress, save state (polled)
GET      ``/api/seq/<id>``                           keyframes, one box/score/status per frame
GET      ``/api/seq/<id>/frame/<n>/<view>.png``      frame ``n`` as shown (tir, rgb or depth)
POST     ``/api/seq/<id>/keyframe``                  ``{"frame": n, "box_xywh": [x,y,w,h]}`` or
                                                     ``{"frame": n, "absent": true}``
POST     ``/api/seq/<id>/keyframe/delete``           ``{"frame": n}``
POST     ``/api/save``                               ``{}`` (all) or ``{"seq": id}``
=======  ==========================================  ============================================

Bad requests get a 4xx status with ``{"error": "<what is wrong>"}``. Bound to a loopback address
the server also refuses ``Host`` headers other than its own address (a page of another site cannot
reach it through DNS rebinding), and POSTs must be ``application/json`` from its own origin (a
form on another site cannot post to it).
"""

from __future__ import annotations

import contextlib
import ipaddress
import json
import logging
import re
import socket
import threading
from collections.abc import Callable, Mapping, Sequence
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any

from .render import FrameRenderer
from .session import AnnotationSession
from .state import STATUS_CODES

__all__ = ["MAX_BODY_BYTES", "AnnotateServer", "make_server"]

log = logging.getLogger(__name__)

#: the largest request body accepted (an edit is under 200 bytes)
MAX_BODY_BYTES = 64 * 1024
_STATIC = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/static/app.js": ("app.js", "text/javascript; charset=utf-8"),
    "/static/app.css": ("app.css", "text/css; charset=utf-8"),
}
_INT = r"(0|[1-9][0-9]{0,8})"
_SEQ = re.compile(rf"^/api/seq/{_INT}$")
_FRAME = re.compile(rf"^/api/seq/{_INT}/frame/{_INT}/(tir|rgb|depth)\.png$")
_KEYFRAME = re.compile(rf"^/api/seq/{_INT}/keyframe$")
_DELETE = re.compile(rf"^/api/seq/{_INT}/keyframe/delete$")
_CSP = (
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self'; "
    "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"
)


class HttpError(Exception):
    """A request refused with ``status`` and a message for the JSON body."""

    def __init__(self, status: HTTPStatus, message: str) -> None:
        super().__init__(message)
        self.status = status


def _load_static() -> dict[str, bytes]:
    pkg = resources.files("tirdtrack.annotate") / "static"
    return {name: (pkg / name).read_bytes() for name, _ in _STATIC.values()}


def is_loopback(host: str) -> bool:
    """Whether ``host`` names this machine only (``localhost``, 127.0.0.0/8, ``::1``)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _fields(body: Mapping[str, Any], allowed: Sequence[str], required: Sequence[str]) -> None:
    unknown = sorted(set(body) - set(allowed))
    if unknown:
        raise HttpError(
            HTTPStatus.BAD_REQUEST,
            f"unknown field(s) {', '.join(unknown)}; expected {', '.join(allowed)}",
        )
    missing = [k for k in required if k not in body]
    if missing:
        raise HttpError(HTTPStatus.BAD_REQUEST, f"missing field(s) {', '.join(missing)}")


class AnnotateServer(ThreadingHTTPServer):
    """``ThreadingHTTPServer`` holding the session, the renderers and the page's files."""

    daemon_threads = True
    allow_reuse_address = True

    def __init__(
        self,
        address: tuple[str, int],
        session: AnnotationSession,
        renderers: Sequence[FrameRenderer],
    ) -> None:
        self.session = session
        self.renderers = list(renderers)
        self.static = _load_static()
        self.loopback = is_loopback(address[0])
        self._conns: set[Any] = set()
        self._conn_lock = threading.Lock()
        # read by TCPServer.__init__ when it creates the socket
        self.address_family = socket.AF_INET6 if ":" in address[0] else socket.AF_INET
        super().__init__(address, _Handler)

    # keep-alive connections would go on being served by their handler threads after the
    # listening socket closed: track them so that closing the server really ends it
    def process_request(self, request: Any, client_address: Any) -> None:
        with self._conn_lock:
            self._conns.add(request)
        super().process_request(request, client_address)

    def shutdown_request(self, request: Any) -> None:
        with self._conn_lock:
            self._conns.discard(request)
        super().shutdown_request(request)

    def server_close(self) -> None:
        super().server_close()
        with self._conn_lock:
            conns = list(self._conns)
        for conn in conns:
            with contextlib.suppress(OSError):
                conn.shutdown(socket.SHUT_RDWR)

    @property
    def url(self) -> str:
        host, port = self.server_address[:2]
        shown = host if ":" not in str(host) else f"[{host}]"
        return f"http://{shown}:{port}/"

    def allowed_hosts(self) -> set[str]:
        port = self.server_address[1]
        return {
            f"127.0.0.1:{port}",
            f"localhost:{port}",
            f"[::1]:{port}",
            f"{self.server_address[0]}:{port}",
        }

    def serve_in_thread(self) -> threading.Thread:
        """Serve from a daemon thread (tests, benchmarks); stop with ``shutdown()``."""
        t = threading.Thread(target=self.serve_forever, name="annotate-http", daemon=True)
        t.start()
        return t


class _Handler(BaseHTTPRequestHandler):
    server: AnnotateServer
    protocol_version = "HTTP/1.1"
    server_version = "tirdtrack-annotate"
    sys_version = ""
    timeout = 60

    # -- plumbing ----------------------------------------------------------------------------
    def log_message(self, format: str, *args: Any) -> None:
        log.debug("%s %s", self.address_string(), format % args)

    def _send(
        self,
        status: HTTPStatus,
        body: bytes,
        content_type: str,
        extra: Mapping[str, str] | None = None,
    ) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Referrer-Policy", "no-referrer")
        self.send_header("X-Frame-Options", "DENY")
        self.send_header("Cross-Origin-Resource-Policy", "same-origin")
        for k, v in (extra or {"Cache-Control": "no-store"}).items():
            self.send_header(k, v)
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, obj: Any, status: HTTPStatus = HTTPStatus.OK) -> None:
        body = json.dumps(obj, separators=(",", ":"), allow_nan=False).encode()
        self._send(status, body, "application/json")

    def _error(self, status: HTTPStatus, message: str) -> None:
        self._json({"error": message}, status)

    def _path(self) -> str:
        return self.path.split("?", 1)[0].split("#", 1)[0]

    def _check_host(self) -> None:
        if not self.server.loopback:
            return  # served on purpose beyond this machine (--host): no name to check against
        host = (self.headers.get("Host") or "").strip().lower()
        if host not in self.server.allowed_hosts():
            raise HttpError(
                HTTPStatus.FORBIDDEN,
                f"Host {host!r} is not this server's address; open {self.server.url}",
            )

    def _dispatch(self, handler: Callable[[], None]) -> None:
        try:
            self._check_host()
            handler()
        except HttpError as exc:
            self._error(exc.status, str(exc))
        except KeyError as exc:  # unknown sequence id
            self._error(HTTPStatus.NOT_FOUND, str(exc.args[0]) if exc.args else "not found")
        except ValueError as exc:  # bad frame, box, view (the session's message)
            status = (
                HTTPStatus.CONFLICT if "is not a keyframe" in str(exc) else HTTPStatus.BAD_REQUEST
            )
            self._error(status, str(exc))
        except (BrokenPipeError, ConnectionResetError):
            pass  # the page went away mid-answer
        except Exception:
            log.exception("annotate: %s %s failed", self.command, self.path)
            self._error(HTTPStatus.INTERNAL_SERVER_ERROR, "internal error (see the server log)")

    # -- methods -----------------------------------------------------------------------------
    def do_GET(self) -> None:
        self._dispatch(self._get)

    def do_HEAD(self) -> None:
        self._dispatch(self._get)

    def do_POST(self) -> None:
        self._dispatch(self._post)

    def _refuse(self) -> None:
        self._dispatch(self._not_allowed)

    do_PUT = do_DELETE = do_PATCH = do_OPTIONS = _refuse  # noqa: N815

    def _not_allowed(self) -> None:
        raise HttpError(HTTPStatus.METHOD_NOT_ALLOWED, f"method {self.command} not allowed")

    def _get(self) -> None:
        path = self._path()
        session = self.server.session
        if path in _STATIC:
            name, ctype = _STATIC[path]
            extra = {"Cache-Control": "no-cache"}
            if name == "index.html":
                extra["Content-Security-Policy"] = _CSP
            self._send(HTTPStatus.OK, self.server.static[name], ctype, extra)
            return
        if path == "/api/dataset":
            seqs = session.describe()
            for d, r in zip(seqs, self.server.renderers, strict=True):
                d["views"] = list(r.views)
            self._json({"session": session.token, "sequences": seqs, "status_codes": STATUS_CODES})
            return
        if path == "/api/progress":
            self._json(session.progress())
            return
        m = _SEQ.match(path)
        if m:
            self._json(session.annotation(int(m.group(1))))
            return
        m = _FRAME.match(path)
        if m:
            index, frame, view = int(m.group(1)), int(m.group(2)), m.group(3)
            seq = session.sequence(index)
            if frame >= len(seq):
                raise HttpError(
                    HTTPStatus.NOT_FOUND,
                    f"{seq.name}: frame {frame} out of range 0..{len(seq) - 1}",
                )
            png = self.server.renderers[index].png(view, frame)
            # a frame never changes while the server runs; the page adds the session token
            self._send(HTTPStatus.OK, png, "image/png", {"Cache-Control": "private, max-age=86400"})
            return
        if path.startswith("/api/"):
            raise HttpError(HTTPStatus.NOT_FOUND, f"no such resource {path!r}")
        raise HttpError(HTTPStatus.NOT_FOUND, f"not found: {path!r}")

    def _body(self) -> dict[str, Any]:
        ctype = (self.headers.get("Content-Type") or "").split(";", 1)[0].strip().lower()
        if ctype != "application/json":
            raise HttpError(
                HTTPStatus.UNSUPPORTED_MEDIA_TYPE,
                f"Content-Type must be application/json, got {ctype or 'none'!r}",
            )
        origin = self.headers.get("Origin")
        if origin is not None and self.server.loopback:
            host = (self.headers.get("Host") or "").strip().lower()
            if origin.lower() != f"http://{host}":
                raise HttpError(HTTPStatus.FORBIDDEN, f"cross-origin request from {origin!r}")
        raw_len = self.headers.get("Content-Length")
        if raw_len is None or not raw_len.isdigit():
            raise HttpError(HTTPStatus.LENGTH_REQUIRED, "Content-Length required")
        length = int(raw_len)
        if length > MAX_BODY_BYTES:
            raise HttpError(
                HTTPStatus.REQUEST_ENTITY_TOO_LARGE,
                f"body of {length} bytes exceeds {MAX_BODY_BYTES}",
            )
        raw = self.rfile.read(length)
        try:
            body = json.loads(raw.decode("utf-8")) if raw.strip() else {}
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise HttpError(HTTPStatus.BAD_REQUEST, f"body is not JSON: {exc}") from None
        if not isinstance(body, dict):
            raise HttpError(HTTPStatus.BAD_REQUEST, "body must be a JSON object")
        return body

    def _post(self) -> None:
        path = self._path()
        session = self.server.session
        body = self._body()
        m = _KEYFRAME.match(path)
        if m:
            _fields(body, ("frame", "box_xywh", "absent"), ("frame",))
            absent = body.get("absent", False)
            if not isinstance(absent, bool):
                raise HttpError(HTTPStatus.BAD_REQUEST, "absent must be true or false")
            if absent == ("box_xywh" in body):
                raise HttpError(
                    HTTPStatus.BAD_REQUEST, 'give either box_xywh or "absent": true (not both)'
                )
            box = None if absent else body["box_xywh"]
            if box is not None and not isinstance(box, list):
                raise HttpError(HTTPStatus.BAD_REQUEST, "box_xywh must be a list of 4 numbers")
            self._json(session.set_keyframe(int(m.group(1)), body["frame"], box))
            return
        m = _DELETE.match(path)
        if m:
            _fields(body, ("frame",), ("frame",))
            self._json(session.delete_keyframe(int(m.group(1)), body["frame"]))
            return
        if path == "/api/save":
            _fields(body, ("seq",), ())
            seq = body.get("seq")
            if seq is not None and (not isinstance(seq, int) or isinstance(seq, bool)):
                raise HttpError(HTTPStatus.BAD_REQUEST, "seq must be a sequence id")
            files = session.save(seq)
            self._json({"saved": [str(p) for p in files], "progress": session.progress()})
            return
        raise HttpError(HTTPStatus.NOT_FOUND, f"no such resource {path!r} for POST")


def make_server(
    session: AnnotationSession,
    renderers: Sequence[FrameRenderer],
    host: str = "127.0.0.1",
    port: int = 8765,
) -> AnnotateServer:
    """Bind the server (``port`` 0: any free port; see ``server.url``).

    Raises:
        OSError: the address is in use or cannot be bound.
    """
    return AnnotateServer((host, port), session, renderers)
