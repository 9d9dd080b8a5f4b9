"""``tirdtrack convert INPUT --calib FILE -o OUT``: robot log → sequence folder.

INPUT is a ROS1 ``.bag``, a ROS2 bag directory (sqlite3 or mcap), or a folder with
``thermal/<t_ns>.png`` and ``lidar/<t_ns>.{bin,pcd,npy}``. Without ``--boxes``, ``groundtruth.txt``
holds ``--first-box`` on its first line (if given) and ``nan,nan,nan,nan`` elsewhere.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .options import add_lidar_range_options


def _box(text: str) -> tuple[float, float, float, float]:
    parts = text.replace(" ", "").split(",")
    if len(parts) != 4:
        raise argparse.ArgumentTypeError(f"expected x,y,w,h, got {text!r}")
    try:
        x, y, w, h = (float(v) for v in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected four numbers x,y,w,h, got {text!r}") from None
    if not (w > 0 and h > 0):
        raise argparse.ArgumentTypeError(f"box width and height must be positive, got {text!r}")
    return x, y, w, h


def add_parser(
    subparsers: argparse._SubParsersAction, name: str, help_text: str
) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        name,
        help=help_text,
        description=(
            "Convert a robot log (ROS1 .bag, ROS2 bag directory, or a folder of timestamped "
            "thermal frames and point clouds) plus a calibration file into a sequence folder: "
            "tir/, depth/ (uint16 mm, camera-frame z), groundtruth.txt, meta.json with the "
            "calibration and sync statistics, per_frame.npz with per-frame sync errors."
        ),
    )
    p.add_argument("input", type=Path, help=".bag file, ROS2 bag directory, or log folder")
    p.add_argument(
        "--calib", type=Path, required=True, help="calibration YAML (docs/calibration.md)"
    )
    p.add_argument("-o", "--out", type=Path, required=True, help="sequence folder to create")
    p.add_argument("--name", help="sequence name (default: the output folder's name)")
    p.add_argument("--lidar-topic", help="PointCloud2 topic (default: detected by type)")
    p.add_argument("--image-topic", help="thermal Image/CompressedImage topic (default: detected)")
    p.add_argument("--boxes", type=Path, help="x,y,w,h per frame (one line per thermal frame)")
    p.add_argument("--first-box", type=_box, metavar="X,Y,W,H", help="box of frame 0 only")
    p.add_argument(
        "--depth",
        choices=("sparse", "completed", "guided"),
        default="sparse",
        help="store projected returns only (default), the 16-beam completion, or the "
        "thermal-guided completion (more accurate; depth then carries thermal edges)",
    )
    p.add_argument(
        "--odometry",
        type=Path,
        metavar="FILE",
        help="LiDAR poses 't_ns x y z qx qy qz qw' per line (LiDAR clock) to deskew each sweep",
    )
    add_lidar_range_options(p)
    return p


def run(args: argparse.Namespace) -> int:
    from tirdtrack.convert.build import DepthOptions, bag_source, build_sequence, folder_source
    from tirdtrack.io.calibration import load_calibration
    from tirdtrack.io.sequence_folder import read_groundtruth

    src: Path = args.input
    if not src.exists():
        raise FileNotFoundError(f"input not found: {src}")
    calib = load_calibration(args.calib)
    if src.is_dir() and (src / "thermal").is_dir():
        source = folder_source(src)
    else:
        source = bag_source(src, args.lidar_topic, args.image_topic)
    trajectory = None
    if args.odometry is not None:
        from tirdtrack.convert.sync import read_trajectory

        trajectory = read_trajectory(args.odometry, calib.clock_offset_ns)
    boxes = None
    if args.boxes is not None:
        boxes = read_groundtruth(args.boxes, n_frames=len(source.frame_times_ns))
    out = build_sequence(
        args.out,
        source,
        calib,
        name=args.name,
        boxes=boxes,
        first_box=args.first_box,
        depth=DepthOptions(
            mode=args.depth,
            min_range_m=args.min_range,
            max_range_m=args.max_range,
            parallax_filter=not args.no_parallax_filter,
        ),
        trajectory=trajectory,
    )
    print(f"wrote {out} ({len(source.frame_times_ns)} frames)")
    return 0
