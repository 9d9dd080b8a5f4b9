"""Drive the annotation page in headless Chromium (Playwright), as a user would.

Shared by the browser tests and ``benchmarks/annotate_user.py``. Debian's ``chromium`` is
launched through Playwright's ``executable_path`` (Playwright's own browser download does not
work here) with a fresh profile and the flags that keep it off the network.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def chromium_path() -> str | None:
    """Debian's Chromium, or ``$TIRDTRACK_CHROMIUM``; ``None`` when neither exists."""
    for cand in (
        os.environ.get("TIRDTRACK_CHROMIUM"),
        "/usr/bin/chromium",
        shutil.which("chromium"),
    ):
        if cand and Path(cand).is_file():
            return cand
    return None


def browser_missing() -> str | None:
    """Why the browser tests cannot run here, or ``None`` when they can."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright (PyPI) is not installed: pip install 'playwright>=1.40,<2'"
    if chromium_path() is None:
        return "no Chromium at /usr/bin/chromium: apt-get install chromium (.ci/run does)"
    return None


@contextlib.contextmanager
def chromium_page(profile_dir: Path, width: int = 1400, height: int = 900) -> Iterator[Any]:
    """A page in a fresh headless Chromium (``profile_dir`` becomes its user-data-dir)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            user_data_dir=str(profile_dir),
            executable_path=chromium_path(),
            headless=True,
            args=CHROMIUM_FLAGS,
            viewport={"width": width, "height": height},
            # the page forbids eval (its CSP); Playwright's wait_for_function needs it
            bypass_csp=True,
        )
        try:
            page = ctx.pages[0] if ctx.pages else ctx.new_page()
            yield page
        finally:
            ctx.close()


def iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise IoU of ``(N, 4)`` xywh boxes; NaN rows score 0."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    ix = np.clip(
        np.minimum(a[:, 0] + a[:, 2], b[:, 0] + b[:, 2]) - np.maximum(a[:, 0], b[:, 0]), 0, None
    )
    iy = np.clip(
        np.minimum(a[:, 1] + a[:, 3], b[:, 1] + b[:, 3]) - np.maximum(a[:, 1], b[:, 1]), 0, None
    )
    inter = ix * iy
    union = a[:, 2] * a[:, 3] + b[:, 2] * b[:, 3] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        out = inter / union
    return np.nan_to_num(out, nan=0.0)


class Running:
    """The app as ``tirdtrack annotate`` runs it (shipped model), served from a thread."""

    def __init__(self, folder: Path, port: int = 0, model: Path | None = None) -> None:
        from tirdtrack.annotate.app import open_annotator
        from tirdtrack.annotate.server import make_server
        from tirdtrack.demo import shipped_model
        from tirdtrack.track.registry import TrackerSpec

        spec = TrackerSpec("net", model or shipped_model("tird_fast"))
        fallback = TrackerSpec("net", shipped_model("stark_t_fast"))
        self.ann = open_annotator(folder, spec, fallback)
        self.server = make_server(self.ann.session, self.ann.renderers, "127.0.0.1", port)
        self.server.serve_in_thread()
        self.ann.session.start()
        self.url = self.server.url

    def settled(self) -> int | None:
        p = self.ann.session.progress()
        return None if p["tracking"] or p["running"] is not None else p["version"]

    def stop(self) -> None:
        self.server.shutdown()
        self.server.server_close()
        self.ann.session.close()


class AnnotatorPage:
    """The page at ``url``, with ``settled`` telling when the server has nothing left to do."""

    def __init__(self, page: Any, url: str, settled: Callable[[], int | None]) -> None:
        self.page = page
        self.url = url
        #: the server's state version once it is idle (no tracking, nothing unsaved), else None
        self.settled = settled
        self.width = 0
        self.height = 0

    def open(self) -> None:
        self.page.goto(self.url)
        self.page.wait_for_function("document.body.dataset.ready === '1'", timeout=60_000)
        info = self.page.evaluate("window.tirdAnnotate.state.info")
        self.width, self.height = int(info["width"]), int(info["height"])

    def seek(self, frame: int) -> None:
        self.page.fill("#frame-input", str(frame))
        self.page.press("#frame-input", "Enter")
        self.page.wait_for_function(f"document.body.dataset.frame === '{frame}'")

    def key(self, key: str) -> None:
        self.page.locator("body").press(key)

    def _screen(self, view: str, x: float, y: float) -> tuple[float, float]:
        bb = self.page.locator(f"#view-{view}").bounding_box()
        return bb["x"] + x * bb["width"] / self.width, bb["y"] + y * bb["height"] / self.height

    def drag(self, view: str, a: tuple[float, float], b: tuple[float, float]) -> None:
        m = self.page.mouse
        m.move(*self._screen(view, *a))
        m.down()
        for t in (0.25, 0.5, 0.75, 1.0):
            m.move(*self._screen(view, a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
        m.up()

    def scale(self, view: str = "tir") -> float:
        return self.page.locator(f"#view-{view}").bounding_box()["width"] / self.width

    def set_box(self, frame: int, target: np.ndarray, view: str = "tir") -> None:
        """Draw the ``target`` box (clipped to the image) on ``frame`` with Shift+drag from its
        top-left to its bottom-right corner: one drag, one keyframe edit."""
        self.seek(frame)
        x0, y0 = max(0.0, float(target[0])), max(0.0, float(target[1]))
        x1 = min(float(self.width), float(target[0] + target[2]))
        y1 = min(float(self.height), float(target[1] + target[3]))
        self.page.keyboard.down("Shift")
        try:
            self.drag(view, (x0, y0), (x1, y1))
        finally:
            self.page.keyboard.up("Shift")

    def wait_pending(self, timeout_s: float = 60.0) -> None:
        self.page.wait_for_function(
            "(document.body.dataset.pending || '0') === '0'", timeout=timeout_s * 1000
        )

    def wait_settled(self, timeout_s: float = 600.0) -> None:
        """Until the server tracked everything and the page shows that final state."""
        self.wait_pending(timeout_s)
        end = time.monotonic() + timeout_s
        while True:
            version = self.settled()
            if version is not None:
                shown = self.page.evaluate("Number(document.body.dataset.version || -1)")
                if shown >= version:
                    return
            if time.monotonic() > end:
                raise TimeoutError("the annotator did not settle")
            time.sleep(0.1)

    def boxes(self) -> np.ndarray:
        """The boxes the page shows, ``(N, 4)``, NaN where it shows none."""
        rows = self.page.evaluate("window.tirdAnnotate.state.ann.boxes")
        return np.array([r if r is not None else [math.nan] * 4 for r in rows], dtype=np.float64)

    def status(self) -> str:
        return str(self.page.evaluate("window.tirdAnnotate.state.ann.status"))


@dataclass
class UserRun:
    """What the scripted user did: rows of (corrections, fraction ≥ τ, AO) and its choices."""

    history: list[dict[str, float]] = field(default_factory=list)
    corrected: list[int] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def corrections(self) -> int:
        return len(self.corrected)


def scripted_user(
    ap: AnnotatorPage,
    gt_xywh: np.ndarray,
    max_corrections: int = 10,
    iou_threshold: float = 0.7,
    target_fraction: float = 0.95,
    on_round: Callable[[int], None] | None = None,
    draw_first: bool = True,
) -> UserRun:
    """Draw the first visible frame's box (unless ``draw_first`` is False: already drawn), then
    correct the worst frame until ``target_fraction`` of the visible frames reach
    ``iou_threshold`` against ``gt_xywh`` (or ``max_corrections``)."""
    t0 = time.monotonic()
    gt = np.asarray(gt_xywh, dtype=np.float64)
    visible = np.all(np.isfinite(gt), axis=1)
    # a box the user can draw: at least 2 px of it inside the image
    drawable = visible & (np.minimum(gt[:, 0] + gt[:, 2], ap.width) - np.maximum(gt[:, 0], 0) >= 2)
    drawable &= np.minimum(gt[:, 1] + gt[:, 3], ap.height) - np.maximum(gt[:, 1], 0) >= 2
    first = int(np.flatnonzero(drawable)[0])
    run = UserRun()
    if draw_first:
        ap.set_box(first, gt[first])
    ap.wait_settled()
    keyed = {first}
    while True:
        scores = iou(ap.boxes(), np.where(visible[:, None], gt, 0.0))[visible]
        frac = float(np.mean(scores >= iou_threshold))
        run.history.append(
            {
                "corrections": run.corrections,
                "fraction": frac,
                "ao": float(np.mean(scores)),
                "seconds": time.monotonic() - t0,
            }
        )
        if on_round is not None:
            on_round(run.corrections)
        if frac >= target_fraction or run.corrections >= max_corrections:
            break
        full = iou(ap.boxes(), np.where(visible[:, None], gt, 0.0))
        full[~drawable] = np.inf
        full[list(keyed)] = np.inf
        worst = int(np.argmin(full))
        if not math.isfinite(full[worst]):
            break
        ap.set_box(worst, gt[worst])
        ap.wait_settled()
        keyed.add(worst)
        run.corrected.append(worst)
    run.seconds = time.monotonic() - t0
    return run
