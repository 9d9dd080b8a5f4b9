"""The annotator in a real browser (headless Chromium through Playwright).

Loads the page, draws a box with the mouse, lets the shipped model propagate it, corrects a
frame, marks the target absent, deletes a keyframe, saves with the keyboard, reloads the page and
restarts the server, and checks the files on disk each time. Skipped, with the reason, only where
Playwright or Chromium cannot be installed (``.ci/run`` installs Chromium).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.io import open_sequence, read_groundtruth

from .browser import AnnotatorPage, Running, browser_missing, chromium_page, iou, scripted_user

pytestmark = pytest.mark.skipif(browser_missing() is not None, reason=str(browser_missing()))

N = 36


@pytest.fixture(scope="module")
def sim_source(tmp_path_factory) -> Path:
    from tirdtrack.sim.writer import simulate_sequence

    return simulate_sequence(tmp_path_factory.mktemp("sim") / "walk", "walk", 1, N)


@pytest.fixture
def seq_dir(sim_source: Path, tmp_path: Path) -> Path:
    import shutil

    dst = tmp_path / "walk"
    shutil.copytree(sim_source, dst)
    return dst


@pytest.mark.slow
def test_draw_propagate_correct_save_in_the_browser(seq_dir: Path, tmp_path: Path) -> None:
    gt = open_sequence(seq_dir).gt_xywh.copy()  # the simulator's truth, before we overwrite it
    app = Running(seq_dir)
    try:
        with chromium_page(tmp_path / "profile") as page:
            ap = AnnotatorPage(page, app.url, app.settled)
            ap.open()
            assert (
                page.locator("#view-tir").is_visible() and page.locator("#view-depth").is_visible()
            )
            assert ap.status() == "-" * N

            # draw the target's box on frame 0; the tracker fills in every other frame
            ap.set_box(0, gt[0])
            ap.wait_settled()
            status = ap.status()
            assert status[0] == "K" and set(status[1:]) <= {"t", "l"}
            boxes = ap.boxes()
            np.testing.assert_allclose(boxes[0], gt[0], atol=0.5)  # drawn with the mouse
            assert np.isfinite(boxes).all()
            tracked = app.ann.session.progress()["frames_tracked"]
            assert tracked == N - 1

            # correct frame 24: only its neighbouring spans are tracked again (24 → 1 backward,
            # 24 → 35 forward); 0 → 23 is the prefix of the first run
            ap.set_box(24, gt[24])
            ap.wait_settled()
            assert app.ann.session.progress()["frames_tracked"] - tracked == 23 + 11
            after = ap.boxes()
            np.testing.assert_allclose(after[24], gt[24], atol=0.5)
            assert ap.status()[24] == "K"
            assert iou(after[24:25], gt[24:25])[0] > 0.9

            # drag the bottom-right handle of the keyframe's box 3 px right and down
            x, y, w, h = after[24]
            ap.drag("depth", (x + w, y + h), (x + w + 3, y + h + 3))
            ap.wait_settled()
            np.testing.assert_allclose(ap.boxes()[24], [x, y, w + 3, h + 3], atol=0.5)
            # and move it back by its inside: the same box as drawn
            ap.drag("tir", (x + w / 2, y + h / 2), (x + w / 2 - 1.5, y + h / 2 - 1.5))
            ap.wait_settled()
            np.testing.assert_allclose(ap.boxes()[24], [x - 1.5, y - 1.5, w + 3, h + 3], atol=0.5)
            ap.set_box(24, gt[24])
            ap.wait_settled()
            after = ap.boxes()

            # the target leaves at frame 32 (keyboard: A), saved with S
            ap.seek(32)
            ap.key("a")
            ap.wait_settled()
            assert ap.status()[32:] == "X" + "a" * (N - 33)
            ap.key("s")
            page.wait_for_function("document.body.dataset.saved === '1'", timeout=60_000)
            on_disk = read_groundtruth(seq_dir / "groundtruth.txt", N)
            np.testing.assert_allclose(on_disk[[0, 24]], after[[0, 24]], atol=1e-3)
            assert np.isnan(on_disk[32:]).all() and np.isfinite(on_disk[:32]).all()
            keys = json.loads((seq_dir / "keyframes.json").read_text())["keyframes"]
            assert [k["frame"] for k in keys] == [0, 24, 32] and keys[2] == {
                "frame": 32,
                "absent": True,
            }
            assert (seq_dir / "groundtruth.orig.txt").is_file()

            # Delete removes the keyframe again; ] and [ walk the keyframes
            ap.key("Delete")
            ap.wait_settled()
            assert ap.status()[32] in "tl"
            ap.seek(2)
            ap.key("]")
            page.wait_for_function("document.body.dataset.frame === '24'")
            ap.key("[")
            page.wait_for_function("document.body.dataset.frame === '0'")

            # a closed tab loses nothing: a new page shows the server's state
            page.reload()
            page.wait_for_function("document.body.dataset.ready === '1'")
            ap.wait_settled()
            assert [
                k["frame"] for k in page.evaluate("window.tirdAnnotate.state.ann.keyframes")
            ] == [
                0,
                24,
            ]
            port = app.server.server_address[1]
            # the server stops (saving) and starts again: the page notices and reads it all again
            app.stop()
            app = Running(seq_dir, port)
            page.wait_for_function(
                f"window.tirdAnnotate.state.session === {json.dumps(app.ann.session.token)}",
                timeout=60_000,
            )
            ap.settled = app.settled
            ap.wait_settled()
            assert ap.status()[0] == "K" and ap.status()[24] == "K"
            # the runs came from the cache: nothing was tracked again
            assert app.ann.session.progress()["frames_tracked"] == 0
    finally:
        app.stop()


@pytest.mark.slow
def test_scripted_user_corrects_the_worst_frame(seq_dir: Path, tmp_path: Path) -> None:
    """The CI-sized version of the benchmark (benchmarks/annotate_user.py runs 500 frames)."""
    gt = open_sequence(seq_dir).gt_xywh.copy()
    app = Running(seq_dir)
    try:
        with chromium_page(tmp_path / "profile") as page:
            ap = AnnotatorPage(page, app.url, app.settled)
            ap.open()
            run = scripted_user(ap, gt, max_corrections=3)
    finally:
        app.stop()
    assert len(run.history) == run.corrections + 1 and run.corrections <= 3
    # every corrected frame is a keyframe holding the drawn box from then on
    saved = read_groundtruth(seq_dir / "groundtruth.txt", N)
    for f in run.corrected:
        assert iou(saved[f : f + 1], gt[f : f + 1])[0] > 0.9
    assert len(set(run.corrected)) == run.corrections  # never the same frame twice
