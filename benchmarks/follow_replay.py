"""``tirdtrack follow`` on a 25 Hz thermal + 10 Hz LiDAR replay with the shipped TIR-D.

A simulated sequence's raw sensor streams (16-bit thermal at 25 Hz, VLP-16 sweeps at 10 Hz) are
written into a ROS 2 bag (MCAP storage) with the project's bag writer; ``follow`` replays it at
recorded speed, projects each frame's latest sweep into depth with the calibration, tracks with
the shipped TIR-D (eager PyTorch, ONNX Runtime) and records the output MCAP, as a robot would.
Prints each run's JSON line and a Markdown table (frames, dropped, latency p50/p99, stages).

Usage: ``python -m benchmarks.follow_replay [--frames 150] [--threads 1 2]``.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from pathlib import Path

import torch

from tirdtrack.demo import shipped_model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--scenario", default="crossing")
    ap.add_argument("--no-eager", action="store_true", help="ONNX Runtime runs only")
    args = ap.parse_args()

    from tirdtrack.convert.build import folder_source
    from tirdtrack.io.bags import write_bag
    from tirdtrack.io.calibration import load_calibration
    from tirdtrack.io.dataset import open_sequence
    from tirdtrack.io.pointcloud import PointCloud
    from tirdtrack.live.foxglove_out import FoxglovePublisher
    from tirdtrack.live.loop import follow
    from tirdtrack.live.sources import BagSource
    from tirdtrack.models import load_safetensors
    from tirdtrack.models.checkpoint import safetensors_track_config
    from tirdtrack.models.onnx_export import export_onnx
    from tirdtrack.sim.writer import simulate_sequence
    from tirdtrack.track.registry import TrackerSpec, build_tracker

    model = shipped_model("tird_fast")
    assert model is not None
    tmp = Path(tempfile.mkdtemp(prefix="follow_replay_"))
    torch.set_num_threads(1)
    seq_dir = simulate_sequence(
        tmp / "seq", args.scenario, 20261213, args.frames, raw=True, name="replay"
    )
    seq = open_sequence(seq_dir)
    raw = folder_source(seq_dir / "raw")
    offset = 1_000_000_000  # bags store unsigned times; the first sweep starts before 0
    clouds = [
        PointCloud(c.xyz, c.intensity, c.ring, c.time_s, c.stamp_ns + offset) for c in raw.clouds()
    ]
    images = [(int(t) + offset, im) for t, im in zip(raw.frame_times_ns, raw.frames(), strict=True)]
    bag = write_bag(tmp / "replay_bag", clouds, images, ros_version=2, storage="mcap")
    calib = load_calibration(seq_dir / "raw" / "calibration.yaml")
    net, cfg = load_safetensors(model)
    onnx_path = export_onnx(tmp / "tird.onnx", net, cfg, safetensors_track_config(model)).search
    box0 = seq.gt_xywh[0]
    runs = []
    for threads in args.threads:
        torch.set_num_threads(threads)
        backends = [("ONNX Runtime", onnx_path)] + ([] if args.no_eager else [("eager", model)])
        for label, path in backends:
            opts = {"threads": threads} if path.suffix == ".onnx" else {}
            tracker = build_tracker(TrackerSpec("net", path, options=opts))
            source = BagSource(bag, calib, tir=seq.meta.tir)
            load0 = os.getloadavg()[0]
            summary = follow(source, tracker, [FoxglovePublisher(tmp / "out.mcap")], box0)
            line = summary.as_json()
            line.update(
                backend=label,
                threads=threads,
                load_before=round(load0, 2),
                load_after=round(os.getloadavg()[0], 2),
            )
            print(json.dumps(line))
            runs.append(line)
    lidar_hz = len(clouds) / (len(images) / 25.0)
    print(f"\n{len(images)} thermal frames at 25 Hz + {len(clouds)} sweeps ({lidar_hz:.1f} Hz)\n")
    print(
        "| backend | threads | frames | dropped | latency p50 | p99 | decode | track | network "
        "| publish | load avg |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in runs:
        print(
            f"| {r['backend']} | {r['threads']} | {r['frames']} | {r['dropped']} | "
            f"{r['latency_ms_p50']} | {r['latency_ms_p99']} | {r['decode_ms_p50']} | "
            f"{r['track_ms_p50']} | {r['network_ms_p50']} | {r['publish_ms_p50']} | "
            f"{r['load_before']}–{r['load_after']} |"
        )


if __name__ == "__main__":
    main()
