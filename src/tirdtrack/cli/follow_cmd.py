"""``tirdtrack follow SOURCE --model M``: the tracker live over a source at its real rate.

SOURCE is a ROS 1 ``.bag``, a ROS 2 bag directory, a bare ``.mcap`` file, a sequence folder or a
video file. Every tracked frame is published to the outputs asked for (``--record`` MCAP,
``--foxglove`` live server, ``--ros2-bag``, ``--zenoh``); the run ends with one JSON line on
stdout (``frames``, ``dropped``, ``latency_ms_p50``, ``latency_ms_p99``, per-stage times).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .convert_cmd import _box
from .options import key_value


def _pair(text: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected GAIN,OFFSET, got {text!r}") from None
    return a, b


def add_parser(
    subparsers: argparse._SubParsersAction, name: str, help_text: str
) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        name,
        help=help_text,
        description=(
            "Replay a source at its recorded rate (a bag / MCAP at its receive times, a sequence "
            "folder at its frame times, a video at its fps), track the newest frame, drop and "
            "count the frames the tracker cannot keep up with, publish box, confidence, range, "
            "bearing and the 3D position in the camera and robot frames, and print one JSON "
            "line of counts and latencies at the end."
        ),
    )
    p.add_argument("source", type=Path, help="bag, ROS 2 bag folder, .mcap, sequence or video")
    p.add_argument("--model", type=Path, metavar="M", help=".pt, .safetensors or .onnx model")
    p.add_argument("--tracker", default=None, help="net (default with --model), hotblob, identity")
    p.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N (default cpu)")
    p.add_argument(
        "--threads", type=int, default=None, help="intra-op threads (torch and ONNX Runtime)"
    )
    p.add_argument(
        "--opt",
        type=key_value,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="tracker option (as tirdtrack track --opt); repeatable",
    )
    p.add_argument("--init-box", type=_box, metavar="X,Y,W,H", help="initial box (pixels)")
    p.add_argument(
        "--rate",
        type=float,
        default=1.0,
        help="replay speed: 1 = recorded (default), 0 = as fast as possible, no drops",
    )
    p.add_argument("--max-frames", type=int, default=None, help="stop after N source frames")
    p.add_argument("--calib", type=Path, help="calibration YAML: LiDAR → depth for bags")
    p.add_argument("--image-topic", help="thermal image topic (default: detected)")
    p.add_argument("--lidar-topic", help="PointCloud2 topic (default: detected)")
    p.add_argument(
        "--tir-counts-to-c",
        type=_pair,
        metavar="GAIN,OFFSET",
        help="radiometric counts → °C of a 16-bit bag/video source (for celsius models)",
    )
    p.add_argument(
        "--T-robot-cam",
        dest="t_robot_cam",
        metavar="x,y,z,roll,pitch,yaw|FILE",
        help="camera pose on the robot (m, deg; or a YAML/JSON with R and t); default: the "
        "source's meta, else the optical-to-body rotation at the origin",
    )
    out = p.add_argument_group("outputs")
    out.add_argument("--record", type=Path, metavar="OUT.mcap", help="MCAP with Foxglove schemas")
    out.add_argument("--foxglove", action="store_true", help="serve live over Foxglove WebSocket")
    out.add_argument("--foxglove-host", default="127.0.0.1")
    out.add_argument("--foxglove-port", type=int, default=8765)
    out.add_argument("--ros2-bag", type=Path, metavar="DIR", help="ROS 2 bag (rosbags)")
    out.add_argument("--ros2-storage", choices=("mcap", "sqlite3"), default="mcap")
    out.add_argument("--zenoh", action="store_true", help="publish ROS 2 messages over Zenoh")
    out.add_argument(
        "--zenoh-connect",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="Zenoh endpoint to connect to (default tcp/127.0.0.1:7447, rmw_zenohd)",
    )
    out.add_argument(
        "--zenoh-listen",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="Zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7448",
    )
    out.add_argument("--ros-domain-id", type=int, default=0)
    out.add_argument("--overwrite", action="store_true", help="replace an existing --ros2-bag")
    return p


def run(args: argparse.Namespace) -> int:
    import json
    import logging

    import numpy as np

    from tirdtrack.core.sequence import TirEncoding
    from tirdtrack.live.loop import follow
    from tirdtrack.live.pose import parse_transform
    from tirdtrack.live.publish import Publisher
    from tirdtrack.live.sources import open_source
    from tirdtrack.track.registry import TRACKERS, TrackerSpec, build_tracker

    name = args.tracker or ("net" if args.model is not None else None)
    if name is None or name not in TRACKERS:
        raise ValueError(f"give --model M or --tracker (one of {', '.join(sorted(TRACKERS))})")
    if name == "net" and args.model is None:
        raise ValueError("--tracker net needs --model M")
    if args.model is not None and not args.model.is_file():
        raise FileNotFoundError(f"{args.model}: model not found")
    if args.threads is not None:
        if args.threads < 1:
            raise ValueError(f"--threads must be >= 1, got {args.threads}")
        import torch

        torch.set_num_threads(args.threads)
    calib = None
    if args.calib is not None:
        from tirdtrack.io.calibration import load_calibration

        calib = load_calibration(args.calib)
    tir = None
    if args.tir_counts_to_c is not None:
        tir = TirEncoding(16, "raw", *args.tir_counts_to_c)
    source = open_source(args.source, calib, args.image_topic, args.lidar_topic, tir)
    options = dict(args.opt)
    if args.threads is not None and name == "net" and args.model.suffix == ".onnx":
        options["threads"] = args.threads
    tracker = build_tracker(TrackerSpec(name, args.model, args.device, options))
    T_rc = parse_transform(args.t_robot_cam) if args.t_robot_cam else None
    publishers: list[Publisher] = []
    if args.record is not None or args.foxglove:
        from tirdtrack.live.foxglove_out import FoxglovePublisher

        publishers.append(
            FoxglovePublisher(args.record, args.foxglove, args.foxglove_host, args.foxglove_port)
        )
    if args.ros2_bag is not None:
        from tirdtrack.live.ros2_out import Ros2BagPublisher

        publishers.append(Ros2BagPublisher(args.ros2_bag, args.ros2_storage, args.overwrite))
    if args.zenoh:
        from tirdtrack.live.zenoh_out import ZenohPublisher

        publishers.append(ZenohPublisher(args.zenoh_connect, args.zenoh_listen, args.ros_domain_id))
    init = np.asarray(args.init_box, dtype=np.float64) if args.init_box else None
    summary = follow(source, tracker, publishers, init, args.rate, args.max_frames, T_rc)
    logging.getLogger(__name__).info("followed %s with %s", args.source, name)
    print(json.dumps(summary.as_json(), sort_keys=False))
    return 0
