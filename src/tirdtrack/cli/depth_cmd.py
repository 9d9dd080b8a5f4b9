"""``tirdtrack depth CLOUD --calib FILE -o OUT.png``: one point cloud → a metric depth PNG.

CLOUD is a KITTI ``.bin``, a ``.pcd``, a ``.npy`` or a VLP-16 ``.pcap`` (its first sweep). The PNG
is uint16 millimetres of camera-frame z, 0 = no return (the dataset's depth format).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from tirdtrack.core.depth import MAX_STORABLE_RANGE_M
from tirdtrack.core.lidar import VLP16

from .options import add_lidar_range_options


def add_parser(
    subparsers: argparse._SubParsersAction, name: str, help_text: str
) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        name,
        help=help_text,
        description=(
            "Project one point cloud into the calibrated camera (z-buffer, parallax filter) and "
            "write a uint16 millimetre depth PNG; optionally complete it and write a colour "
            "preview."
        ),
    )
    p.add_argument("cloud", type=Path, help=".bin (KITTI), .pcd, .npy or .pcap (VLP-16)")
    p.add_argument("--calib", type=Path, required=True, help="calibration YAML or KITTI calib.txt")
    p.add_argument("-o", "--out", type=Path, required=True, help="depth PNG to write")
    p.add_argument(
        "--image-size",
        type=int,
        nargs=2,
        metavar=("W", "H"),
        help="image size, needed for a KITTI calib.txt",
    )
    p.add_argument("--complete", action="store_true", help="16-beam-aware depth completion")
    p.add_argument(
        "--guide",
        type=Path,
        metavar="THERMAL",
        help="with --complete: thermal frame (PNG/TIFF/HIKMICRO JPEG) guiding the completion",
    )
    p.add_argument("--preview", type=Path, metavar="OUT.png", help="colour preview (fixed scale)")
    p.add_argument(
        "--preview-range",
        type=float,
        nargs=2,
        default=(0.0, 20.0),
        metavar=("MIN_M", "MAX_M"),
        help="metric range of the preview colormap (default 0 20)",
    )
    add_lidar_range_options(p)
    p.add_argument(
        "--beam-spacing",
        type=float,
        default=VLP16.beam_spacing_deg,
        metavar="DEG",
        help="LiDAR beam spacing for --complete (VLP-16: 2.0, Puck Hi-Res: 1.33)",
    )
    return p


def run(args: argparse.Namespace) -> int:
    from tirdtrack.convert.depth import DepthOptions, cloud_to_depth
    from tirdtrack.core.depth import depth_to_raw
    from tirdtrack.io.calibration import load_calibration
    from tirdtrack.io.images import write_image
    from tirdtrack.io.pointcloud import read_pointcloud

    if args.max_range > MAX_STORABLE_RANGE_M:
        raise ValueError(f"--max-range {args.max_range}: a uint16 mm PNG holds at most 65.535 m")
    if args.guide is not None and not args.complete:
        raise ValueError("--guide needs --complete")
    calib = load_calibration(args.calib, tuple(args.image_size) if args.image_size else None)
    cam = calib.camera
    guide = None
    if args.guide is not None:
        from tirdtrack.io.thermal import read_thermal_image

        guide = read_thermal_image(args.guide)
        if guide.shape != (cam.height, cam.width):
            raise ValueError(
                f"{args.guide}: {guide.shape[1]}x{guide.shape[0]} thermal frame, the "
                f"calibration's camera is {cam.width}x{cam.height}"
            )
    opts = DepthOptions(
        mode="sparse" if not args.complete else "completed" if guide is None else "guided",
        min_range_m=args.min_range,
        max_range_m=args.max_range,
        parallax_filter=not args.no_parallax_filter,
        beam_spacing_deg=args.beam_spacing,
    )
    cloud = read_pointcloud(args.cloud)
    made = cloud_to_depth(cloud.xyz, cam, calib.T_cam_lidar, opts, guide)
    depth, n_valid = made.depth_m, len(made.returns)
    if n_valid == 0:
        raise ValueError(
            f"{args.cloud}: none of its {len(cloud)} points falls into the "
            f"{cam.width}x{cam.height} image of {args.calib}"
        )
    write_image(args.out, depth_to_raw(depth))
    if args.preview is not None:
        from tirdtrack.io.preview import colorize_depth

        write_image(args.preview, colorize_depth(depth, *args.preview_range))
    fill = n_valid / depth.size
    print(
        f"wrote {args.out}: {len(cloud)} points, {n_valid} pixels with a return "
        f"({100 * fill:.2f} % fill){', completed' if args.complete else ''}"
    )
    return 0
