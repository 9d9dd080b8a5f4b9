"""Runner overhead beyond the network: frame loading, crop, encode, map back, localisation and
result writing, per frame (issue 7: ≤ 5 ms per frame on this CPU).

The network is replaced by a stub with the ``TrackerNet`` interface that returns a fixed box and
score, so what is timed is exactly the tracker and runner code around the network. A 256×192
TIR (uint16) + sparse depth sequence is written to a temporary folder with the project's writer
and read back through ``tirdtrack.io``, as ``tirdtrack track`` does.

Usage: ``python -m benchmarks.runner_overhead [--frames 100] [--threads 1]``. Prints Markdown.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch

from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.modality import InputEncoding
from tirdtrack.core.sequence import SequenceMeta, TirEncoding
from tirdtrack.io.dataset import open_sequence
from tirdtrack.io.results import write_results
from tirdtrack.io.sequence_folder import write_sequence
from tirdtrack.models.output import SearchOutput
from tirdtrack.track.baselines import HotBlob
from tirdtrack.track.net_tracker import NetTracker
from tirdtrack.track.runner import track_sequence

W, H = 256, 192


class StubNet(torch.nn.Module):
    """The ``TrackerNet`` interface at zero cost: a centred box and a confident score."""

    modalities = ("tir", "depth")

    def __init__(self, template_size: int, search_size: int) -> None:
        super().__init__()
        self.template_size, self.search_size = template_size, search_size
        self.template_factor, self.search_factor = 2.0, 5.0
        self.num_templates = 2
        self.stride, self.feature_size = 16, search_size // 16
        self.dynamic_slot: int | None = 1

    def encode_template(self, template, mask=None):
        return SimpleNamespace(tokens=(template,))

    def update_template(self, cache, slot, template, mask=None):
        return cache

    def search(self, cache, search, mask=None):
        box = torch.tensor([[0.4, 0.3, 0.6, 0.7]])
        return SearchOutput(boxes_xyxy=box, score_logits=torch.tensor([3.0]))


class StubCenterNet(StubNet):
    """A centre-head stub: a flat heat map, so the tracker builds and applies its windows."""

    def __init__(self, template_size: int, search_size: int) -> None:
        super().__init__(template_size, search_size)
        self.num_templates, self.dynamic_slot = 1, None

    def search(self, cache, search, mask=None):
        side = self.feature_size
        return SearchOutput(
            center_logits=torch.zeros(1, side, side),
            size_map=torch.full((1, 2, side, side), 0.2),
            offset_map=torch.full((1, 2, side, side), 0.5),
        )


def make_sequence(root: Path, n: int) -> Path:
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:H, 0:W]
    gt, tir, depth = [], [], []
    for i in range(n):
        cx, cy = 80 + i % 100, 96.0
        body = (np.abs(xx - cx) < 12) & (np.abs(yy - cy) < 30)
        img = 7000 + 30 * rng.standard_normal((H, W)) + 600 * body
        d = np.where((yy % 10) == 0, np.where(body, 3.0, 7.0), 0.0).astype(np.float32)
        gt.append([cx - 12, cy - 30, 24, 60])
        tir.append(img.astype(np.uint16))
        depth.append(d)
    cam = PinholeCamera(200.0, 200.0, W / 2 - 0.5, H / 2 - 0.5, W, H)
    # a linear counts → °C calibration (0.005 °C per count) so celsius-encoded models run too
    tir_enc = TirEncoding(16, "raw", 0.005, 0.0)
    meta = SequenceMeta("bench", n, W, H, tir=tir_enc, camera=cam)
    return write_sequence(root / "bench", meta, np.array(gt, float), tir, depth)


def time_tracker(tracker, seq) -> dict[str, float]:
    """Per-frame ms: frame loading, tracker.track (minus the network), result writing."""
    load = np.empty(len(seq))
    step = np.empty(len(seq))
    net = np.zeros(len(seq))
    wanted = tuple(m for m in (*tracker.modalities, "depth") if seq.has(m))
    tracker.initialize(seq.frame(0, wanted), seq.gt_xywh[0], seq.meta)
    for i in range(1, len(seq)):
        t0 = time.perf_counter()
        frame = seq.frame(i, wanted)
        t1 = time.perf_counter()
        tracker.track(frame)
        t2 = time.perf_counter()
        load[i], step[i] = t1 - t0, t2 - t1
        net[i] = getattr(tracker, "last_net_time_s", 0.0)
    res = track_sequence(tracker, seq)
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        write_results(d, seq.name, res)
        write_ms = (time.perf_counter() - t0) * 1e3 / len(seq)
    load, step, net = load[1:] * 1e3, step[1:] * 1e3, net[1:] * 1e3
    return {
        "load": float(np.median(load)),
        "track": float(np.median(step - net)),
        "net": float(np.median(net)),
        "write": write_ms,
        "total": float(np.median(load + step - net)) + write_ms,
    }


def best(tracker, seq, args) -> dict[str, float]:
    runs = [time_tracker(tracker, seq) for _ in range(args.repeats)]
    return min(runs, key=lambda r: r["total"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3, help="best of N runs (shared machines)")
    ap.add_argument(
        "--model-config",
        default="configs/models/tird_fast.yaml",
        help="also time a real (untrained) network of this model config; '' to skip",
    )
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    with tempfile.TemporaryDirectory() as tmp:
        seq = open_sequence(make_sequence(Path(tmp), args.frames))
        rows = []
        enc = InputEncoding(tir_min=6000.0, tir_max=9000.0)
        for label, zt, xs in (("paper 128/320", 128, 320), ("fast 64/160", 64, 160)):
            tracker = NetTracker(StubNet(zt, xs), enc, "cpu", update_interval=10)
            rows.append((f"net tracker, stub network, crops {label}", best(tracker, seq, args)))
        for label, depth_window in (("off", 0.0), ("1 m", 1.0)):
            tracker = NetTracker(StubCenterNet(64, 160), enc, "cpu", depth_window_m=depth_window)
            rows.append(
                (f"centre-head stub 64/160, depth window {label}", best(tracker, seq, args))
            )
        rows.append(("HotBlob (whole tracker, no network)", best(HotBlob(), seq, args)))
        if args.model_config:
            from tirdtrack.config import load_config
            from tirdtrack.models import build_model

            cfg = load_config(args.model_config, []).model
            tracker = NetTracker(build_model(cfg), cfg.encoding, "cpu")
            label = f"net tracker, {cfg.name} (untrained, real network)"
            rows.append((label, best(tracker, seq, args)))
    print(
        f"Per-frame runner cost beyond the network, {W}×{H} TIR + sparse depth, "
        f"{args.frames} frames, torch threads {args.threads}, median ms (best of {args.repeats} "
        "runs)\n"
    )
    print(
        "| tracker | load frame (PNG) | crop+encode+map back+localise | write results | "
        "overhead total | network |"
    )
    print("|---|---|---|---|---|---|")
    for label, r in rows:
        print(
            f"| {label} | {r['load']:.2f} | {r['track']:.2f} | {r['write']:.3f} | "
            f"{r['total']:.2f} | {r['net']:.2f} |"
        )


if __name__ == "__main__":
    main()
