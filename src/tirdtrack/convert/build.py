"""Robot logs → a sequence folder in the project format (TIR, metric depth, meta.json, boxes).

One library function, :func:`build_sequence`, does the work for every input kind; the source
adapters (:func:`bag_source`, :func:`folder_source`) only say where frames and clouds come from.
Per frame: the LiDAR points fired closest to the exposure (:mod:`.sync`), optionally deskewed →
:func:`~tirdtrack.convert.depth.cloud_to_depth` (projection with the calibration, z-buffer,
parallax filter, optional completion) → uint16 mm PNG.

Two passes over the LiDAR stream keep memory flat for long logs: the first computes per-frame
sync statistics (stored in ``per_frame.npz``: ``sync_error_ns``, ``sync_abs_max_ns``,
``lidar_points_in_view``), the second produces depth while the sequence is written.

Boxes: ``boxes`` (N, 4) are written as ``groundtruth.txt``; without them the first line is
``first_box`` if given and every other line ``nan,nan,nan,nan`` ("target not annotated"), which
the readers treat as absent — enough to initialise a tracker on frame 0.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from tirdtrack.convert.depth import DepthOptions, cloud_to_depth
from tirdtrack.convert.sync import (
    Trajectory,
    estimate_rotation_period_ns,
    sync_error_stats,
    sync_points,
)
from tirdtrack.core.depth import DEPTH_SCALE_M
from tirdtrack.core.sequence import SequenceMeta, TirEncoding
from tirdtrack.io.calibration import Calibration, calibration_to_dict
from tirdtrack.io.pointcloud import PointCloud

__all__ = ["DepthOptions", "LogSource", "bag_source", "build_sequence", "folder_source"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LogSource:
    """Where a conversion reads from.

    ``frame_times_ns``: ``(N,)`` exposure times (camera clock). ``frames``: returns a fresh
    iterator over the N thermal frames. ``clouds``: returns a fresh iterator over the sweeps in time
    order. ``description``: provenance for meta.json.
    """

    frame_times_ns: np.ndarray
    frames: Callable[[], Iterable[np.ndarray]]
    clouds: Callable[[], Iterable[PointCloud]]
    description: dict[str, Any]


def _fps(t_ns: np.ndarray) -> float:
    d = np.diff(t_ns)
    d = d[d > 0]
    return float(1e9 / np.median(d)) if d.size else 25.0


def build_sequence(
    out_dir: str | Path,
    source: LogSource,
    calib: Calibration,
    *,
    name: str | None = None,
    boxes: np.ndarray | None = None,
    first_box: np.ndarray | None = None,
    depth: DepthOptions | None = None,
    trajectory: Trajectory | None = None,
) -> Path:
    """Convert one log into a sequence folder (module docstring).

    Args:
        out_dir: the sequence folder to create.
        source: frames, clouds and their times.
        calib: camera, ``T_cam_lidar``, clock offset; the thermal frames must be its image size.
        name: sequence name (default: the folder name).
        boxes: ``(N, 4)`` x, y, w, h per frame, nan = absent.
        first_box: ``(4,)`` box of frame 0 when ``boxes`` is not given.
        depth: depth options.
        trajectory: ``T_world_lidar`` poses (camera clock) for deskewing; None = static rig.

    Returns:
        The sequence folder; :func:`tirdtrack.io.read_sequence` accepts it.
    """
    from tirdtrack.io.sequence_folder import write_sequence
    from tirdtrack.io.thermal import to_single_channel

    out = Path(out_dir)
    opts = depth or DepthOptions()
    opts.check_storable()
    src_name = source.description.get("source", "input")
    t_f = np.asarray(source.frame_times_ns, dtype=np.int64)
    n = int(t_f.size)
    if n == 0:
        raise ValueError(f"{src_name}: no thermal frames")
    if np.any(np.diff(t_f) < 0):
        raise ValueError(f"{src_name}: thermal frame times are not in order")
    cam = calib.camera
    if boxes is not None:
        gt = np.asarray(boxes, dtype=np.float64)
        if gt.shape != (n, 4):
            raise ValueError(f"boxes: {gt.shape[0] if gt.ndim else 0} rows for {n} frames")
    else:
        gt = np.full((n, 4), np.nan)
        if first_box is not None:
            gt[0] = np.asarray(first_box, dtype=np.float64).reshape(4)

    # Pass 1: the sweeps' rotation period and the per-frame sync statistics of in-view points.
    period_ns = estimate_rotation_period_ns(_head(source.clouds(), 8))
    sync_err = np.full(n, np.nan)
    sync_max = np.full(n, np.nan)
    n_view = np.zeros(n, dtype=np.int32)
    per_point = True
    in_view = replace(opts, mode="sparse")  # the returns only: no completion needed here
    for sp in sync_points(
        t_f,
        source.clouds(),
        clock_offset_ns=calib.clock_offset_ns,
        rotation_period_ns=period_ns,
        trajectory=trajectory,
    ):
        per_point &= sp.per_point_times
        proj = cloud_to_depth(sp.xyz, cam, calib.T_cam_lidar, in_view).returns
        n_view[sp.frame_index] = len(proj)
        if len(proj):
            st = sync_error_stats(sp.dt_ns[proj.index])
            sync_err[sp.frame_index] = st["median_ns"]
            sync_max[sp.frame_index] = st["abs_max_ns"]
    if not n_view.any():
        raise ValueError(
            f"{src_name}: no LiDAR point falls into the thermal image in any frame: check "
            "T_cam_lidar, the clock offset and that the LiDAR and camera streams overlap in time"
        )

    def depth_frames() -> Iterator[np.ndarray]:
        synced = sync_points(
            t_f,
            source.clouds(),
            clock_offset_ns=calib.clock_offset_ns,
            rotation_period_ns=period_ns,
            trajectory=trajectory,
        )
        guides = source.frames() if opts.mode == "guided" else iter(lambda: None, 0)
        for sp, guide in zip(synced, guides, strict=False):
            g = None
            if opts.mode == "guided":
                g = to_single_channel(np.asarray(guide), f"{src_name}: thermal frame", False)
            yield cloud_to_depth(sp.xyz, cam, calib.T_cam_lidar, opts, g).depth_m

    # Thermal frames: bit depth from the first frame; all must agree and match the calibration.
    first = to_single_channel(
        np.asarray(next(iter(source.frames()))), f"{src_name}: thermal frame 0", False
    )
    bits = 16 if first.dtype == np.uint16 else 8

    def tir_frames() -> Iterator[np.ndarray]:
        for k, f in enumerate(source.frames()):
            img = to_single_channel(np.asarray(f), f"{src_name}: thermal frame {k}", False)
            if img.dtype != first.dtype:
                raise ValueError(
                    f"{src_name}: thermal frame {k} is {img.dtype}, frame 0 was {first.dtype}"
                )
            if img.shape != (cam.height, cam.width):
                raise ValueError(
                    f"thermal frame {k} is {img.shape[1]}x{img.shape[0]}, the calibration's "
                    f"camera is {cam.width}x{cam.height}"
                )
            yield img

    if first.shape != (cam.height, cam.width):
        raise ValueError(
            f"thermal frames are {first.shape[1]}x{first.shape[0]}, the calibration's camera is "
            f"{cam.width}x{cam.height}"
        )
    ok = np.isfinite(sync_err)
    sync_summary = {
        "rotation_period_ns": int(period_ns),
        "per_point_times": bool(per_point),
        "clock_offset_ns": int(calib.clock_offset_ns),
        "frames_with_lidar": int(ok.sum()),
        "abs_error_median_ns": float(np.median(np.abs(sync_err[ok]))) if ok.any() else None,
        "abs_error_max_ns": float(np.max(sync_max[ok])) if ok.any() else None,
    }
    meta = SequenceMeta(
        name=name or out.name,
        n_frames=n,
        width=cam.width,
        height=cam.height,
        fps=_fps(t_f),
        t_ns=tuple(int(v) for v in t_f),
        tir=TirEncoding(bit_depth=bits, kind="raw" if bits == 16 else "agc"),
        depth_scale_m=DEPTH_SCALE_M,
        depth_kind="sparse" if opts.mode == "sparse" else "completed",
        camera=cam,
        T_cam_lidar=calib.T_cam_lidar,
        provenance={**source.description, "converter": "tirdtrack.convert.build"},
        extra={
            "calibration": calibration_to_dict(calib),
            "sync": sync_summary,
            "depth": {
                "mode": opts.mode,
                "min_range_m": opts.min_range_m,
                "max_range_m": opts.max_range_m,
                "parallax_filter": opts.parallax_filter,
                "deskewed": trajectory is not None,
                "value": "camera-frame z (m)",
            },
        },
    )
    log.info(
        "converting %d frames; median |sync error| %s ms",
        n,
        None
        if sync_summary["abs_error_median_ns"] is None
        else round(sync_summary["abs_error_median_ns"] / 1e6, 2),
    )
    return write_sequence(
        out,
        meta,
        gt,
        tir_frames(),
        depth_frames(),
        per_frame={
            "sync_error_ns": sync_err,
            "sync_abs_max_ns": sync_max,
            "lidar_points_in_view": n_view,
        },
    )


def _head(it: Iterable[PointCloud], k: int) -> list[PointCloud]:
    out = []
    for c in it:
        out.append(c)
        if len(out) >= k:
            break
    return out


def bag_source(
    path: str | Path, lidar_topic: str | None = None, image_topic: str | None = None
) -> LogSource:
    """A ROS1/ROS2 bag; topics named, or detected by message type (:func:`detect_topics`)."""
    from tirdtrack.io.bags import detect_topics, iter_bag_clouds, iter_bag_images

    path = Path(path)
    topics = detect_topics(path, lidar_topic, image_topic)
    times = np.array([t for t, _ in iter_bag_images(path, topics.image)], dtype=np.int64)
    if times.size == 0:
        raise ValueError(f"{path}: image topic '{topics.image}' has no messages")
    order = np.argsort(times, kind="stable")
    if np.any(order != np.arange(times.size)):
        raise ValueError(f"{path}: '{topics.image}' header stamps are not in bag order")
    return LogSource(
        frame_times_ns=times,
        frames=lambda: (img for _, img in iter_bag_images(path, topics.image)),
        clouds=lambda: iter_bag_clouds(path, topics.lidar),
        description={
            "source": str(path),
            "kind": "bag",
            "lidar_topic": topics.lidar,
            "image_topic": topics.image,
        },
    )


def _stamped_files(folder: Path, exts: tuple[str, ...], what: str) -> list[tuple[int, Path]]:
    if not folder.is_dir():
        raise FileNotFoundError(f"{what} folder not found: {folder}")
    out = []
    for p in folder.iterdir():
        if p.suffix.lower() in exts:
            try:
                out.append((int(p.stem), p))
            except ValueError:
                raise ValueError(
                    f"{p}: {what} file names must be integer nanosecond timestamps "
                    "(e.g. 1700000000123456789.png)"
                ) from None
    if not out:
        raise ValueError(f"{folder}: no {what} files ({', '.join(exts)})")
    return sorted(out)


def folder_source(folder: str | Path) -> LogSource:
    """A folder ``thermal/<t_ns>.{png,tif,tiff,jpg}`` + ``lidar/<t_ns>.{bin,pcd,npy}``.

    File stems are integer timestamps in nanoseconds (thermal: exposure time, camera clock;
    LiDAR: sweep stamp, LiDAR clock, with per-point times relative to it if the format has them).
    """
    from tirdtrack.io.pointcloud import read_pointcloud
    from tirdtrack.io.thermal import read_thermal_image

    folder = Path(folder)
    thermal = _stamped_files(
        folder / "thermal", (".png", ".tif", ".tiff", ".jpg", ".jpeg"), "thermal"
    )
    lidar = _stamped_files(folder / "lidar", (".bin", ".pcd", ".npy"), "LiDAR")

    def clouds() -> Iterator[PointCloud]:
        for t, p in lidar:
            c = read_pointcloud(p)
            yield PointCloud(c.xyz, c.intensity, c.ring, c.time_s, t)

    return LogSource(
        frame_times_ns=np.array([t for t, _ in thermal], dtype=np.int64),
        frames=lambda: (read_thermal_image(p) for _, p in thermal),
        clouds=clouds,
        description={"source": str(folder), "kind": "folder"},
    )
