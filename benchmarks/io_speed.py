"""Time the dataset format: PNG decode per frame, sequence open, write, and the contact sheet.

Usage: ``python -m benchmarks.io_speed [--frames 50] [--repeats 200]``. Prints a Markdown table of
the fastest of 5 block means per operation (the write is timed once).
Frames are thermal-sized (256×192): uint16 raw TIR (smooth scene + sensor noise), sparse LiDAR-like
depth (≈5 % of pixels with a return, as a projected VLP-16 scan) and completed dense depth.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from tirdtrack.core.sequence import SequenceMeta
from tirdtrack.io.images import read_image
from tirdtrack.io.preview import contact_sheet
from tirdtrack.io.sequence_folder import read_sequence, write_sequence

W, H = 256, 192


def make_frames(
    n: int, seed: int = 0
) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:H, 0:W]
    tir, sparse, dense = [], [], []
    for i in range(n):
        scene = (
            28000 + 40 * xx + 20 * yy + 3000 * np.exp(-((xx - 100 - i) ** 2 + (yy - 90) ** 2) / 400)
        )
        tir.append((scene + rng.normal(0, 30, (H, W))).astype(np.uint16))
        d = (2.0 + 6.0 * yy / H + 0.5 * np.sin(xx / 20)).astype(np.float32)
        dense.append(np.round(d, 3).astype(np.float32))
        mask = rng.random((H, W)) < 0.05
        sparse.append(np.where(mask, np.round(d, 3), 0).astype(np.float32))
    return tir, sparse, dense


def _time(fn, repeats: int, blocks: int = 5) -> float:
    """ms per call: the fastest of ``blocks`` block means (robust to other jobs on a shared CPU)."""
    fn()
    per_block = max(1, repeats // blocks)
    best = float("inf")
    for _ in range(blocks):
        t0 = time.perf_counter()
        for _ in range(per_block):
            fn()
        best = min(best, (time.perf_counter() - t0) / per_block)
    return best * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=50)
    ap.add_argument("--repeats", type=int, default=200)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    n = args.frames
    tir, sparse, dense = make_frames(n)
    gt = np.tile([100.0, 60.0, 30.0, 80.0], (n, 1))
    rows: list[tuple[str, float]] = []
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        meta = SequenceMeta("bench", n, W, H)
        t0 = time.perf_counter()
        write_sequence(root / "sparse", meta, gt, tir, sparse)
        rows.append(
            (
                f"write_sequence, {n} frames tir+depth (per frame)",
                (time.perf_counter() - t0) / n * 1e3,
            )
        )
        write_sequence(root / "dense", meta, gt, tir, dense)
        write_sequence(root / "level0", meta, gt, tir, sparse, png_compression=0)
        seq = read_sequence(root / "sparse")
        seq_dense = read_sequence(root / "dense")
        rows.append(
            (
                "read_image tir uint16 PNG 256×192",
                _time(lambda: read_image(root / "sparse/tir/000007.png"), args.repeats),
            )
        )
        rows.append(
            (
                "read_image tir uint16 PNG 256×192, png_compression=0",
                _time(lambda: read_image(root / "level0/tir/000007.png"), args.repeats),
            )
        )
        rows.append(
            (
                "read_image sparse depth uint16 PNG 256×192",
                _time(lambda: read_image(root / "sparse/depth/000007.png"), args.repeats),
            )
        )
        rows.append(
            (
                "read_image dense depth uint16 PNG 256×192",
                _time(lambda: read_image(root / "dense/depth/000007.png"), args.repeats),
            )
        )
        rows.append(
            (
                "cv2.imread same sparse depth PNG (reference)",
                _time(
                    lambda: cv2.imread(str(root / "sparse/depth/000007.png"), cv2.IMREAD_UNCHANGED),
                    args.repeats,
                ),
            )
        )
        rows.append(
            (
                "Sequence.load depth → float32 m (sparse)",
                _time(lambda: seq.load("depth", 7), args.repeats),
            )
        )
        rows.append(
            ("Sequence.frame (tir + dense depth)", _time(lambda: seq_dense.frame(7), args.repeats))
        )
        rows.append(
            (
                f"read_sequence open ({n} frames, 2 modalities)",
                _time(lambda: read_sequence(root / "sparse"), max(10, args.repeats // 10)),
            )
        )
        rows.append(
            (
                "contact_sheet, 4 rows",
                _time(lambda: contact_sheet(seq, 4), max(5, args.repeats // 20)),
            )
        )
        sizes0 = sum(f.stat().st_size for f in (root / "level0" / "tir").iterdir()) / n / 1024
        sizes = {
            k: sum(f.stat().st_size for f in (root / "sparse" / k).iterdir()) / n / 1024
            for k in ("tir", "depth")
        }
    print("| operation | ms |")
    print("|---|---:|")
    for name, ms in rows:
        print(f"| {name} | {ms:.3f} |")
    print()
    print(
        f"bytes per frame: tir {sizes['tir']:.1f} KiB (level 0: {sizes0:.1f} KiB), "
        f"sparse depth {sizes['depth']:.1f} KiB"
    )


if __name__ == "__main__":
    main()
