"""Per-stage latency of the tracker, eager PyTorch vs ONNX Runtime, 1 and 2 threads, one run.

The shipped TIR-D (``tirdtrack/assets/tird_fast.safetensors``) is exported to ONNX in a temporary
folder; a simulated sequence (256×192 TIR + VLP-16 depth, 25 fps) is tracked by the real
``NetTracker`` with each backend, and the tracker's own calls are timed in place (the functions
``net_tracker`` imports are wrapped with timers; nothing else changes):

* decode — reading the frame from disk (PNG decode, depth PNG → metres);
* crop — the search-crop geometry and ``crop_modalities`` (+ the depth window's cell shares);
* encode — ``core.modality.encode`` of each crop;
* network — ``forward_search`` (torch) / the search session (+ centre-head decode);
* map-back — ``box_from_crop``, ``clip_box_margin`` and the range/bearing/depth-follow
  ``localize`` calls;
* publish — one frame into a Foxglove MCAP recording (image, depth, annotations, poses, JSON).

Backends and thread counts are interleaved round by round, so every column saw the same load.
Prints Markdown; ``--int8`` adds dynamic and static int8 ONNX rows and their accuracy (AO over the
sequences) beside fp32.

Usage: ``python -m benchmarks.onnx_speed [--frames 100] [--rounds 3] [--threads 1 2] [--int8]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

import tirdtrack.track.net_tracker as nt
from tirdtrack.demo import shipped_model
from tirdtrack.io.dataset import open_sequence
from tirdtrack.track.registry import TrackerSpec, build_tracker

STAGES = ("decode", "crop", "encode", "network", "map-back", "publish")


class Timers:
    """Seconds per stage for the current frame."""

    def __init__(self) -> None:
        self.frame: dict[str, float] = defaultdict(float)

    def wrap(self, stage: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.frame[stage] += time.perf_counter() - t0

        return timed


def _instrument(timers: Timers) -> None:
    """Wrap the functions NetTracker calls by module-global name (idempotent per process)."""
    if getattr(nt, "_bench_wrapped", False):
        return
    for name, stage in (
        ("crop_params", "crop"),
        ("crop_modalities", "crop"),
        ("crop_mask", "crop"),
        ("encode", "encode"),
        ("box_from_crop", "map-back"),
        ("clip_box_margin", "map-back"),
        ("localize", "map-back"),
    ):
        setattr(nt, name, timers.wrap(stage, getattr(nt, name)))
    nt.NetTracker._depth_weights = timers.wrap("crop", nt.NetTracker._depth_weights)
    import tirdtrack.track.base as base

    base.localize = timers.wrap("map-back", base.localize)
    nt._bench_wrapped = True


def _track(tracker: Any, seq: Any, timers: Timers, publisher: Any) -> dict[str, list[float]]:
    from tirdtrack.live.pose import robot_from_camera, target_xyz_cam
    from tirdtrack.live.publish import FrameOutput, StreamInfo

    T, _ = robot_from_camera(seq.meta)
    publisher.start(StreamInfo(seq.meta.width, seq.meta.height, seq.meta.camera, T, "b", "net"))
    wanted = ("tir", "depth")
    out: dict[str, list[float]] = defaultdict(list)
    gt = seq.gt_xywh
    k = int(np.flatnonzero(np.all(np.isfinite(gt), axis=1))[0])
    for i in range(k, len(seq)):
        t0 = time.perf_counter()
        frame = seq.frame(i, wanted)
        decode = time.perf_counter() - t0
        timers.frame.clear()
        res = tracker.initialize(frame, gt[k], seq.meta) if i == k else tracker.track(frame)
        xyz = target_xyz_cam(res.box_xywh, res.range_m, seq.meta.camera)
        fo = FrameOutput(
            i,
            frame.t_ns,
            res.box_xywh,
            res.score,
            res.range_m,
            res.bearing_rad,
            xyz,
            T.apply(xyz[None])[0],
            frame.tir,
            frame.depth_m,
            0.0,
        )
        t1 = time.perf_counter()
        publisher.publish(fo)
        pub = time.perf_counter() - t1
        if i == k:
            continue
        out["decode"].append(decode)
        out["network"].append(tracker.last_net_time_s)
        for stage in ("crop", "encode", "map-back"):
            out[stage].append(timers.frame.get(stage, 0.0))
        out["publish"].append(pub)
        out["total"].append(
            decode
            + tracker.last_net_time_s
            + pub
            + sum(timers.frame.get(s, 0.0) for s in ("crop", "encode", "map-back"))
        )
    publisher.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--scenario", default="crossing")
    ap.add_argument("--int8", action="store_true", help="also time and score int8 exports")
    args = ap.parse_args()

    from tirdtrack.live.foxglove_out import FoxglovePublisher
    from tirdtrack.models import load_safetensors
    from tirdtrack.models.checkpoint import safetensors_track_config
    from tirdtrack.models.onnx_export import export_onnx, quantize_onnx
    from tirdtrack.sim.writer import simulate_sequence

    model = shipped_model("tird_fast")
    assert model is not None, "the shipped tird_fast model is missing"
    tmp = Path(tempfile.mkdtemp(prefix="onnx_speed_"))
    torch.set_num_threads(1)
    seq_dir = simulate_sequence(tmp / "seq", args.scenario, 20261213, args.frames, name="bench")
    seq = open_sequence(seq_dir)
    net, cfg = load_safetensors(model)
    onnx_path = export_onnx(tmp / "tird_fast.onnx", net, cfg, safetensors_track_config(model))
    backends: dict[str, Path] = {"eager PyTorch": model, "ONNX Runtime": onnx_path.search}
    if args.int8:
        from tirdtrack.track.calibration import record_feeds

        backends["ORT int8 dynamic"] = quantize_onnx(
            onnx_path.search, tmp / "dyn.onnx", "dynamic"
        ).search
        calib_dir = simulate_sequence(tmp / "calib", "walk", 7, 60, name="calib")
        feeds = record_feeds(onnx_path.search, [open_sequence(calib_dir)], 100)
        backends["ORT int8 static"] = quantize_onnx(
            onnx_path.search, tmp / "sta.onnx", "static", feeds
        ).search
    timers = Timers()
    _instrument(timers)
    results: dict[tuple[str, int], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    boxes: dict[str, np.ndarray] = {}
    load0 = os.getloadavg()
    for _ in range(args.rounds):
        for threads in args.threads:
            torch.set_num_threads(threads)
            for label, path in backends.items():
                opts = {"threads": threads} if path.suffix == ".onnx" else {}
                tracker = build_tracker(TrackerSpec("net", path, options=opts))
                pub = FoxglovePublisher(tmp / "pub.mcap")
                for stage, vals in _track(tracker, seq, timers, pub).items():
                    results[(label, threads)][stage].extend(vals)
                if threads == args.threads[0]:
                    from tirdtrack.track.runner import track_sequence

                    boxes[label] = track_sequence(tracker, seq).boxes_xywh
    load1 = os.getloadavg()
    print(
        f"\n{args.frames} frames × {args.rounds} rounds, median ms per frame; load average "
        f"{load0[0]:.2f} before, {load1[0]:.2f} after; torch {torch.__version__}, "
        f"onnxruntime {__import__('onnxruntime').__version__}\n"
    )
    print("| backend | threads | " + " | ".join(STAGES) + " | total |")
    print("|---|---|" + "---|" * (len(STAGES) + 1))
    for (label, threads), stages in results.items():
        cells = [f"{np.median(stages[s]) * 1e3:.2f}" for s in (*STAGES, "total")]
        print(f"| {label} | {threads} | " + " | ".join(cells) + " |")
    print()
    for threads in args.threads:
        t_eager = np.median(results[("eager PyTorch", threads)]["network"])
        t_ort = np.median(results[("ONNX Runtime", threads)]["network"])
        print(f"network speed-up ONNX Runtime / eager, {threads} thread(s): {t_eager / t_ort:.2f}×")
    if args.int8:
        from tirdtrack.core.boxes import box_iou

        print("\n| backend | AO vs ground truth | mean IoU vs fp32 ONNX |")
        print("|---|---|---|")
        gt = seq.gt_xywh
        vis = np.all(np.isfinite(gt), axis=1)
        for label, b in boxes.items():
            ao = float(np.mean(box_iou(b[vis], gt[vis])))
            agree = float(np.mean(box_iou(b, boxes["ONNX Runtime"])))
            print(f"| {label} | {ao:.3f} | {agree:.3f} |")


if __name__ == "__main__":
    main()
