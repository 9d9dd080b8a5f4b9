"""Target range/bearing accuracy: simulated sequences (people within 10 m) and the real KITTI frame.

Usage: ``python -m benchmarks.localize_accuracy [--frames 25] [--seed 0]``. Prints Markdown tables.
Simulated: every scenario of ``tirdtrack.sim`` (one 3 s sequence each, ``--frames`` frames), frames
whose target is at least half visible and within 10 m; truth is the simulator's
``target_xyz_cam`` (torso centre). Estimators on the sparse LiDAR depth of the ground-truth box:
:func:`tirdtrack.track.localize.localize` (nearest dominant depth mode), the same on completed
depth, and the median depth in the box (the naive baseline). KITTI 000000: the labelled pedestrian
(bottom-centre z = 8.41 m). The "prior" row feeds each estimate's depth to the next frame of the
same sequence (frames ``3 s / --frames`` apart), as a tracker would.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from tirdtrack.convert.completion import beam_gap_px, complete_depth
from tirdtrack.track.localize import localize

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def _median_range(box: np.ndarray, depth: np.ndarray, cam) -> float:
    x, y, w, h = box
    patch = depth[int(y) : math.ceil(y + h), int(x) : math.ceil(x + w)]
    v = patch[patch > 0]
    if v.size == 0:
        return math.nan
    z = float(np.median(v))
    xyz = cam.unproject(np.array([[x + w / 2 - 0.5, y + h / 2 - 0.5]]), np.array([z]))[0]
    return float(np.linalg.norm(xyz))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=25, help="frames per scenario")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    from tirdtrack.sim.scenarios import SCENARIOS, build_scenario
    from tirdtrack.sim.simulator import Simulator

    rows: dict[str, list[float]] = {
        "nearest mode (default)": [],
        "nearest mode + prior (its own previous estimate)": [],
        "nearest mode, surface (body_half_depth_m=0)": [],
        "nearest mode, completed depth": [],
        "median depth in the box": [],
    }
    bearing: list[float] = []
    invalid = 0
    for k, name in enumerate(SCENARIOS):
        sim = Simulator(build_scenario(name, args.seed + k, 3.0), seed=args.seed + k)
        gap = beam_gap_px(sim.camera)
        prior = None
        for i in np.linspace(0, int(3.0 * sim.rig.fps) - 1, args.frames).astype(int):
            f = sim.frame(int(i))
            truth = float(np.linalg.norm(f.target_xyz_cam))
            if not np.all(np.isfinite(f.box_xywh)) or f.visible_fraction < 0.5 or truth > 10.0:
                prior = None  # the target was lost: a tracker would restart without a prior
                continue
            loc = localize(f.box_xywh, f.depth_m, sim.camera)
            if not loc.valid:
                invalid += 1
                continue
            rows["nearest mode (default)"].append(loc.range_m - truth)
            tracked = localize(f.box_xywh, f.depth_m, sim.camera, prior_depth_m=prior)
            rows["nearest mode + prior (its own previous estimate)"].append(tracked.range_m - truth)
            prior = tracked.depth_m
            surf = localize(f.box_xywh, f.depth_m, sim.camera, body_half_depth_m=0.0)
            rows["nearest mode, surface (body_half_depth_m=0)"].append(surf.range_m - truth)
            dense = complete_depth(f.depth_m, beam_gap=gap)
            rows["nearest mode, completed depth"].append(
                localize(f.box_xywh, dense, sim.camera).range_m - truth
            )
            rows["median depth in the box"].append(
                _median_range(f.box_xywh, f.depth_m, sim.camera) - truth
            )
            tb = math.atan2(f.target_xyz_cam[0], f.target_xyz_cam[2])
            bearing.append(math.degrees(loc.bearing_rad - tb))
    n = len(rows["nearest mode (default)"])
    print(
        f"Simulated: {n} frames with the target >= 50 % visible within 10 m "
        f"({invalid} without depth support in the box).\n"
    )
    print("| estimator | median abs error (m) | 90th pct abs (m) | max abs (m) | mean error (m) |")
    print("|---|---:|---:|---:|---:|")
    for name, e in rows.items():
        a = np.abs(np.asarray(e, dtype=float))
        a = a[np.isfinite(a)]
        print(
            f"| {name} | {np.median(a):.3f} | {np.percentile(a, 90):.3f} | {a.max():.3f} | "
            f"{np.nanmean(np.asarray(e)):+.3f} |"
        )
    b = np.abs(np.asarray(bearing))
    print(
        f"\nBearing (nearest mode): median abs error {np.median(b):.2f}°, "
        f"90th pct {np.percentile(b, 90):.2f}°.\n"
    )

    root = SHARED / "kitti_000000"
    if root.is_dir():
        from tirdtrack.convert.projection import points_to_depth
        from tirdtrack.io.calibration import read_kitti_calib
        from tirdtrack.io.pointcloud import read_kitti_bin

        calib = read_kitti_calib(root / "calib.txt", 1224, 370)
        depth = points_to_depth(
            read_kitti_bin(root / "velodyne.bin").xyz, calib.camera, calib.T_cam_lidar
        )
        box = np.array([712.40, 143.00, 810.73 - 712.40, 307.92 - 143.00])
        loc = localize(box, depth, calib.camera)
        centre = np.array([1.84, 1.47 - 1.89 / 2, 8.41])
        surf = localize(box, depth, calib.camera, body_half_depth_m=0.0)
        print("| KITTI 000000 pedestrian | depth z (m) | range (m) | support points |")
        print("|---|---:|---:|---:|")
        print(
            f"| label (bottom-centre z; body-centre range) | 8.41 | "
            f"{np.linalg.norm(centre):.2f} | |"
        )
        print(f"| nearest mode | {loc.depth_m:.2f} | {loc.range_m:.2f} | {loc.n_support} |")
        print(f"| nearest mode, surface | {surf.depth_m:.2f} | {surf.range_m:.2f} | |")
        patch = depth[143:308, 712:811]
        med = float(np.median(patch[patch > 0]))
        print(f"| median | {med:.2f} | {_median_range(box, depth, calib.camera):.2f} | |")


if __name__ == "__main__":
    main()
