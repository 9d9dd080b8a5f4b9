"""The HTTP server: only its routes, clear 4xx errors, loopback checks, concurrent requests."""

from __future__ import annotations

import http.client
import json
import threading
from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np
import pytest

from tirdtrack.annotate.render import FrameRenderer
from tirdtrack.annotate.server import MAX_BODY_BYTES, make_server

from .conftest import idle, wait_until


@pytest.fixture
def server(tiny, make_session):
    session = make_session(tiny)
    srv = make_server(session, [FrameRenderer(session.sequence(0))], "127.0.0.1", 0)
    srv.serve_in_thread()
    yield srv
    srv.shutdown()
    srv.server_close()


def request(srv, method, path, body=None, headers=None):
    conn = http.client.HTTPConnection("127.0.0.1", srv.server_address[1], timeout=20)
    hdrs = dict(headers or {})
    data = None
    if body is not None:
        data = body if isinstance(body, bytes) else json.dumps(body).encode()
        hdrs.setdefault("Content-Type", "application/json")
    conn.request(method, path, body=data, headers=hdrs)
    r = conn.getresponse()
    payload = r.read()
    conn.close()
    return r, payload


def error_of(payload: bytes) -> str:
    return json.loads(payload)["error"]


def test_the_page_and_its_files(server) -> None:
    r, body = request(server, "GET", "/")
    assert r.status == 200 and b"tirdtrack annotate" in body
    assert "script-src 'self'" in r.getheader("Content-Security-Policy")
    assert r.getheader("X-Content-Type-Options") == "nosniff"
    for path, ctype in (("/static/app.js", "text/javascript"), ("/static/app.css", "text/css")):
        r, body = request(server, "GET", path)
        assert r.status == 200 and r.getheader("Content-Type").startswith(ctype) and body


@pytest.mark.parametrize(
    "path",
    [
        "/static/",
        "/static/../store.py",
        "/static/%2e%2e/store.py",
        "/../../etc/passwd",
        "/api/seq/0/frame/0/../../meta.json",
        "/api/seq/0/frame/00/tir.png",
        "/api/seq/0/frame/0/meta.png",
        "/groundtruth.txt",
        "/api/",
    ],
)
def test_nothing_but_the_routes_is_served(server, path) -> None:
    r, body = request(server, "GET", path)
    assert r.status == 404 and "error" in json.loads(body)


def test_frames_are_pngs_of_the_sequence(server) -> None:
    r, body = request(server, "GET", "/api/seq/0/frame/3/tir.png?v=x")
    assert r.status == 200 and r.getheader("Content-Type") == "image/png"
    assert cv2.imdecode(np.frombuffer(body, np.uint8), cv2.IMREAD_UNCHANGED).shape == (48, 64)
    r, body = request(server, "GET", "/api/seq/0/frame/3/depth.png")
    assert r.status == 200
    r, body = request(server, "GET", "/api/seq/0/frame/20/tir.png")
    assert r.status == 404 and "frame 20 out of range 0..19" in error_of(body)
    r, body = request(server, "GET", "/api/seq/0/frame/3/rgb.png")
    assert r.status == 400 and "no rgb view" in error_of(body)
    r, body = request(server, "GET", "/api/seq/4")
    assert r.status == 404 and "sequence 4 does not exist" in error_of(body)


def test_edit_round_trip(server, tiny) -> None:
    r, body = request(
        server, "POST", "/api/seq/0/keyframe", {"frame": 4, "box_xywh": [14, 10, 8, 20]}
    )
    assert r.status == 200 and json.loads(body)["revision"] == 1
    wait_until(idle(server.session))
    r, body = request(server, "GET", "/api/seq/0")
    ann = json.loads(body)
    assert ann["keyframes"] == [{"frame": 4, "box_xywh": [14.0, 10.0, 8.0, 20.0]}]
    assert ann["status"] == "ttttK" + "t" * 15 and ann["boxes"][7] == [17.0, 10.0, 8.0, 20.0]
    r, body = request(server, "POST", "/api/save", {})
    assert r.status == 200 and json.loads(body)["saved"] == [str(tiny / "groundtruth.txt")]
    r, body = request(server, "POST", "/api/seq/0/keyframe/delete", {"frame": 4})
    assert r.status == 200 and json.loads(body)["revision"] == 2


@pytest.mark.parametrize(
    ("path", "body", "headers", "status", "fault"),
    [
        ("/api/seq/0/keyframe", {"frame": 99, "box_xywh": [1, 2, 3, 4]}, None, 400, "out of range"),
        ("/api/seq/0/keyframe", {"frame": 1, "box_xywh": [1, 2, 3]}, None, 400, "4 numbers"),
        ("/api/seq/0/keyframe", {"frame": 1, "box_xywh": "1,2,3,4"}, None, 400, "list of 4"),
        ("/api/seq/0/keyframe", {"frame": 1}, None, 400, "either box_xywh or"),
        (
            "/api/seq/0/keyframe",
            {"frame": 1, "absent": True, "box_xywh": [1, 2, 3, 4]},
            None,
            400,
            "not both",
        ),
        ("/api/seq/0/keyframe", {"box_xywh": [1, 2, 3, 4]}, None, 400, "missing field(s) frame"),
        (
            "/api/seq/0/keyframe",
            {"frame": 1, "absent": True, "colour": 1},
            None,
            400,
            "unknown field(s) colour",
        ),
        ("/api/seq/0/keyframe/delete", {"frame": 3}, None, 409, "frame 3 is not a keyframe"),
        ("/api/seq/2/keyframe", {"frame": 1, "absent": True}, None, 404, "sequence 2"),
        ("/api/seq/0/keyframe", b"[1, 2", None, 400, "not JSON"),
        ("/api/seq/0/keyframe", b"[1, 2]", None, 400, "must be a JSON object"),
        (
            "/api/seq/0/keyframe",
            b"frame=1",
            {"Content-Type": "application/x-www-form-urlencoded"},
            415,
            "must be application/json",
        ),
        (
            "/api/seq/0/keyframe",
            {"frame": 1, "absent": True},
            {"Origin": "http://evil.example"},
            403,
            "cross-origin",
        ),
        ("/api/save", {"seq": "all"}, None, 400, "seq must be"),
        ("/api/nothing", {}, None, 404, "no such resource"),
    ],
)
def test_bad_requests_get_a_4xx_naming_the_fault(server, path, body, headers, status, fault):
    r, payload = request(server, "POST", path, body, headers)
    assert r.status == status and fault in error_of(payload)
    assert r.getheader("Content-Type") == "application/json"


def test_size_host_and_method_limits(server) -> None:
    big = json.dumps({"frame": 1, "absent": True, "pad": "x" * MAX_BODY_BYTES}).encode()
    r, body = request(server, "POST", "/api/seq/0/keyframe", big)
    assert r.status == 413
    r, body = request(server, "GET", "/api/dataset", headers={"Host": "attacker.example:80"})
    assert r.status == 403 and "not this server's address" in error_of(body)
    for method in ("PUT", "DELETE", "PATCH", "OPTIONS"):
        r, body = request(server, method, "/api/seq/0")
        assert r.status == 405 and method in error_of(body)


def test_concurrent_requests(server) -> None:
    paths = [f"/api/seq/0/frame/{i % 20}/{'tir' if i % 2 else 'depth'}.png" for i in range(60)]
    statuses: list[int] = []
    lock = threading.Lock()

    def get(path: str) -> None:
        r, _ = request(server, "GET", path)
        with lock:
            statuses.append(r.status)

    def post(k: int) -> None:
        r, _ = request(
            server, "POST", "/api/seq/0/keyframe", {"frame": k, "box_xywh": [k, 5, 8, 8]}
        )
        with lock:
            statuses.append(r.status)

    with ThreadPoolExecutor(8) as pool:
        for i, p in enumerate(paths):
            pool.submit(get, p)
            if i % 6 == 0:
                pool.submit(post, i // 6)
            pool.submit(get, "/api/progress")
    assert len(statuses) == 130 and set(statuses) == {200}
    assert server.session.progress()["sequences"][0]["revision"] == 10
