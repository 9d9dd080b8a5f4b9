"""A scripted user annotates a simulated sequence in the browser (issue 19's targets).

It simulates a sequence (default: 500 frames of ``walk``), opens it in ``tirdtrack annotate``
with the shipped model, and in headless Chromium draws the first frame's box, then corrects the
worst frame (lowest IoU with the simulator's truth, not yet a keyframe) round after round, until
95 % of the visible frames reach IoU ≥ 0.7 or ``--max-corrections`` is spent. Every round is one
mouse drag (Shift+drag of the true box, clipped to the image).

Measured beside it: propagation speed in the app (frames tracked / seconds the worker was busy
with the first keyframe's runs) against the bare tracker over the same frames (``track_sequence``,
same threads), and how quickly the page is answered while the tracker runs (fetch latency of
``/api/progress`` and of a frame image, timed in the page every 100 ms).

Usage (repository root)::

    PYTHONPATH=src:. python -m benchmarks.annotate_user [--frames 500] [--scenario walk]
        [--seed 3] [--max-corrections 10] [--threads 1] [--screenshots docs/img] [--json out.json]

Prints Markdown. Needs Playwright and Debian's Chromium (see docs/annotate.md).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np


def _bare_tracker_fps(folder: Path, model: Path) -> tuple[float, float]:
    """(frames/s of the whole loop: load + track, as ``tirdtrack track`` runs; frames/s of the
    tracker calls alone) over the sequence, without the app."""
    from tirdtrack.io import open_sequence
    from tirdtrack.track import TrackerSpec, build_tracker, track_sequence

    seq = open_sequence(folder)
    tracker = build_tracker(TrackerSpec("net", model))
    t0 = time.perf_counter()
    res = track_sequence(tracker, seq)
    wall = time.perf_counter() - t0
    assert res.time_s is not None
    return (len(seq) - 1) / wall, (len(seq) - 1) / float(np.sum(res.time_s[1:]))


_LATENCY_JS = """
async (ms) => {
  const out = {progress: [], image: []};
  const t_end = performance.now() + ms;
  let i = 0;
  while (performance.now() < t_end) {
    let t = performance.now();
    await fetch('/api/progress');
    out.progress.push(performance.now() - t);
    t = performance.now();
    const f = (i * 37) % window.tirdAnnotate.state.info.n_frames;
    await fetch(`/api/seq/0/frame/${f}/depth.png?lat=${i}`);
    out.image.push(performance.now() - t);
    i++;
    await new Promise((r) => setTimeout(r, 100));
  }
  return out;
}
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=500)
    ap.add_argument("--scenario", default="walk")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--max-corrections", type=int, default=10)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--model", type=Path, default=None)
    ap.add_argument("--workdir", type=Path, default=None, help="keep the sequences here")
    ap.add_argument("--screenshots", type=Path, default=None, help="write page screenshots here")
    ap.add_argument("--json", type=Path, default=None, help="write the figures as JSON")
    args = ap.parse_args()

    import torch
    from tests.annotate.browser import AnnotatorPage, Running, chromium_page, scripted_user

    from tirdtrack.demo import shipped_model
    from tirdtrack.io import open_sequence
    from tirdtrack.sim.writer import simulate_sequence

    torch.set_num_threads(args.threads)
    model = args.model or shipped_model("tird_fast")
    work = args.workdir or Path(tempfile.mkdtemp(prefix="annotate_user_"))
    source = work / f"{args.scenario}_{args.seed}_{args.frames}"
    if not (source / "meta.json").is_file():
        simulate_sequence(source, args.scenario, args.seed, args.frames)
    seq_dir = work / "annotated"
    shutil.rmtree(seq_dir, ignore_errors=True)
    shutil.copytree(source, seq_dir)
    gt = open_sequence(source).gt_xywh.copy()
    load_before = os.getloadavg()

    bare, bare_calls = _bare_tracker_fps(source, model)
    app = Running(seq_dir, model=model)
    figures: dict[str, object] = {
        "frames": args.frames,
        "scenario": args.scenario,
        "seed": args.seed,
        "threads": args.threads,
        "model": str(model),
        "bare_tracker_fps": bare,
    }
    try:
        with chromium_page(work / "profile") as page:
            annot = AnnotatorPage(page, app.url, app.settled)
            annot.open()
            if args.screenshots:
                args.screenshots.mkdir(parents=True, exist_ok=True)
            # the first box, with the page timed while the tracker fills in the sequence
            first = int(np.flatnonzero(np.isfinite(gt[:, 0]))[0])
            before = app.ann.session.progress()["frames_tracked"]
            t0 = time.monotonic()
            annot.set_box(first, gt[first])
            lat = page.evaluate(_LATENCY_JS, 4000)
            if args.screenshots:
                page.screenshot(path=str(args.screenshots / "annotate_tracking.png"))
            annot.wait_settled(3600)
            dt = time.monotonic() - t0
            tracked = app.ann.session.progress()["frames_tracked"] - before
            figures.update(
                app_fps=tracked / dt,
                app_frames=tracked,
                progress_ms_median=float(np.median(lat["progress"])),
                progress_ms_p95=float(np.percentile(lat["progress"], 95)),
                image_ms_median=float(np.median(lat["image"])),
                image_ms_p95=float(np.percentile(lat["image"], 95)),
            )
            # the scripted user from here (its first round is the box already drawn)
            t1 = time.monotonic()
            run = scripted_user(annot, gt, max_corrections=args.max_corrections, draw_first=False)
            figures.update(
                history=run.history,
                corrected=run.corrected,
                corrections=run.corrections,
                user_seconds=time.monotonic() - t1,
            )
            if args.screenshots:
                annot.seek(run.corrected[0] if run.corrected else first)
                page.screenshot(path=str(args.screenshots / "annotate_page.png"))
                page.keyboard.press("?")
                page.screenshot(path=str(args.screenshots / "annotate_help.png"))
                page.keyboard.press("Escape")
    finally:
        app.stop()
    figures["load_before"] = load_before
    figures["load_after"] = os.getloadavg()

    print(f"## scripted user, {args.scenario} seed {args.seed}, {args.frames} frames\n")
    print("| corrections | frames IoU ≥ 0.7 | AO | seconds |")
    print("|---:|---:|---:|---:|")
    for h in figures["history"]:  # type: ignore[union-attr]
        print(
            f"| {h['corrections']} | {100 * h['fraction']:.1f} % | {h['ao']:.3f} | "
            f"{h['seconds']:.0f} |"
        )
    print(
        f"\npropagation in the app: {figures['app_fps']:.1f} frames/s over {tracked} frames; "
        f"bare loop (load + track) {bare:.1f} frames/s, tracker calls alone {bare_calls:.1f} "
        f"frames/s ({args.threads} thread(s))\n"
        f"page while tracking: /api/progress {figures['progress_ms_median']:.1f} ms median, "
        f"{figures['progress_ms_p95']:.1f} ms p95; frame image {figures['image_ms_median']:.1f} / "
        f"{figures['image_ms_p95']:.1f} ms\n"
        f"load average before {load_before[0]:.2f}, after {figures['load_after'][0]:.2f}"
    )
    if args.json:
        args.json.write_text(json.dumps(figures, indent=1) + "\n")


if __name__ == "__main__":
    main()
