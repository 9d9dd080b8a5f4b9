"""``tirdtrack annotate``: bad input exits 2 with a message; it serves, and SIGTERM saves."""

from __future__ import annotations

import http.client
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tirdtrack.cli.main import EXIT_BAD_INPUT, main
from tirdtrack.io import read_groundtruth

from ..annotate.conftest import write_tiny


@pytest.mark.parametrize(
    ("extra", "fault"),
    [
        (["--port", "70000"], "--port must be in 0..65535"),
        (["--tracker", "magic"], "unknown tracker 'magic'"),
        (["--model", "nope.safetensors"], "nope.safetensors: model not found"),
        (["--tracker", "hotblob", "--model", "x.pt"], "--model is for --tracker net"),
        (["--low-score", "2"], "low_score must be in [0, 1]"),
    ],
)
def test_bad_options_exit_2(tmp_path: Path, capsys, extra: list[str], fault: str) -> None:
    seq = write_tiny(tmp_path / "s", n=4)
    assert main(["annotate", str(seq), *extra]) == EXIT_BAD_INPUT
    assert fault in capsys.readouterr().err


def test_bad_datasets_exit_2(tmp_path: Path, capsys, shared_data: Path) -> None:
    assert main(["annotate", str(tmp_path / "missing"), "--tracker", "identity"]) == EXIT_BAD_INPUT
    assert "not a folder" in capsys.readouterr().err
    # a foreign layout: the annotator writes the project's files, so it asks for a conversion
    rgbt = shared_data / "rgbt234_diamond"
    assert main(["annotate", str(rgbt), "--tracker", "identity"]) == EXIT_BAD_INPUT
    assert "rgbt234 sequence; the annotator writes the project's format" in capsys.readouterr().err


def test_serves_and_saves_on_sigterm(tmp_path: Path) -> None:
    seq = write_tiny(tmp_path / "s", n=10)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "tirdtrack.cli.main",
            "annotate",
            str(seq),
            "--tracker",
            "identity",
            "--port",
            "0",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        m = re.search(r"1 sequence at http://127\.0\.0\.1:(\d+)/", line)
        assert m, line
        conn = http.client.HTTPConnection("127.0.0.1", int(m.group(1)), timeout=20)
        conn.request(
            "POST",
            "/api/seq/0/keyframe",
            json.dumps({"frame": 3, "box_xywh": [13, 10, 8, 20]}),
            {"Content-Type": "application/json"},
        )
        r = conn.getresponse()
        assert r.status == 200, r.read()
        r.read()
        for _ in range(400):  # the tracker fills the other frames in the background
            conn.request("GET", "/api/progress")
            if not json.loads(conn.getresponse().read())["tracking"]:
                break
            time.sleep(0.05)
        conn.close()
    finally:
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert "saved, stopped" in out
    gt = read_groundtruth(seq / "groundtruth.txt", 10)
    # the identity tracker repeats the keyframe's box both ways
    assert (gt == [13, 10, 8, 20]).all()
