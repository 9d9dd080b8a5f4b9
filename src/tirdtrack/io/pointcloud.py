"""Point-cloud files: KITTI ``.bin``, PCD (through ``pypcd4``), NumPy ``.npy``/``.npz``.

Every reader returns a :class:`PointCloud`: ``xyz`` ``(N, 3)`` float32 metres in the sensor
frame, plus optional per-point ``intensity``, ``ring`` (0 = lowest beam) and ``time_s`` (seconds
relative to ``stamp_ns``). Points without a return (NaN coordinates, as organised clouds store
them) are dropped and counted in the log; a cloud with no finite point is an error naming the file.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from . import DatasetError
from .cloud import PointCloud
from .npyfile import read_npy_checked

__all__ = [
    "PointCloud",
    "cloud_from_struct",
    "finite_cloud",
    "read_kitti_bin",
    "read_npy",
    "read_pcd",
    "read_pointcloud",
]

log = logging.getLogger(__name__)


def finite_cloud(cloud: PointCloud, source: str) -> PointCloud:
    """Drop points with non-finite coordinates; raise if nothing finite remains."""
    if len(cloud) == 0:
        raise ValueError(f"{source}: the point cloud is empty")
    ok = np.isfinite(cloud.xyz).all(axis=1)
    if not ok.all():
        if not ok.any():
            raise ValueError(f"{source}: all {len(cloud)} points have NaN/inf coordinates")
        log.info("%s: dropped %d no-return (NaN) points of %d", source, int((~ok).sum()), len(ok))
        cloud = cloud.select(ok)
    return cloud


def read_kitti_bin(path: str | Path) -> PointCloud:
    """KITTI Velodyne ``.bin``: ``N×4`` float32 little-endian (x, y, z, reflectance)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"point cloud not found: {path}")
    size = path.stat().st_size
    if size % 16:
        raise ValueError(
            f"{path}: {size} bytes is not a whole number of 16-byte (x, y, z, r float32) points; "
            "the file is truncated or not a KITTI .bin"
        )
    a = np.fromfile(path, dtype="<f4").reshape(-1, 4)
    return finite_cloud(PointCloud(np.ascontiguousarray(a[:, :3]), a[:, 3].copy()), str(path))


def read_pcd(path: str | Path) -> PointCloud:
    """PCD (ASCII, binary or binary_compressed) via ``pypcd4``; fields x, y, z required.

    Optional fields: ``intensity`` (or ``i``), ``ring``, ``time``/``t``/``timestamp`` (seconds
    relative to the sweep; Ouster-style integer ``t`` in nanoseconds is converted).
    """
    from pypcd4 import PointCloud as Pcd

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"point cloud not found: {path}")
    try:
        pc = Pcd.from_path(path)
    except Exception as exc:  # pypcd4 raises assorted types on malformed headers/data
        raise DatasetError(path, f"cannot read PCD ({type(exc).__name__}: {exc})") from None
    data = pc.pc_data
    md = pc.metadata
    # An ASCII body is read line by line whatever the header says: a header that lies about
    # the point count is refused rather than trusted or ignored.
    if not (md.points == md.width * md.height == data.size):
        raise DatasetError(
            path,
            f"PCD header says {md.points} points ({md.width}x{md.height}), the data holds "
            f"{data.size}",
        )
    names = data.dtype.names or ()
    for f in ("x", "y", "z"):
        if f not in names:
            raise ValueError(f"{path}: PCD has no '{f}' field (fields: {list(names)})")
    xyz = np.stack([data["x"], data["y"], data["z"]], axis=1).astype(np.float32).reshape(-1, 3)
    return finite_cloud(cloud_from_struct(data.reshape(-1), xyz, None), str(path))


def cloud_from_struct(data: np.ndarray, xyz: np.ndarray, stamp_ns: int | None) -> PointCloud:
    """Attach the optional per-point fields of a structured array (intensity, ring, time)."""
    names = data.dtype.names or ()
    inten = next((data[n].astype(np.float32) for n in ("intensity", "i") if n in names), None)
    ring = data["ring"].astype(np.int16) if "ring" in names else None
    time_s = None
    for n in ("time", "t", "timestamp"):
        if n in names:
            t = data[n]
            # Integer time fields (Ouster 't', uint32 ns) count nanoseconds; floats count seconds.
            time_s = t.astype(np.float64) * (1e-9 if np.issubdtype(t.dtype, np.integer) else 1.0)
            break
    return PointCloud(xyz, inten, ring, time_s, stamp_ns)


def read_npy(path: str | Path) -> PointCloud:
    """``.npy``: an ``(N, 3+)`` array (x, y, z[, intensity]) or a structured one with x, y, z."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"point cloud not found: {path}")
    # Header checked against the file size before allocation; numeric data only, no pickles.
    a = read_npy_checked(path, structured=True)
    if a.dtype.names:
        for f in ("x", "y", "z"):
            if f not in a.dtype.names:
                raise ValueError(f"{path}: structured array has no '{f}' field")
        a = a.reshape(-1)
        xyz = np.stack([a["x"], a["y"], a["z"]], axis=1).astype(np.float32)
        return finite_cloud(cloud_from_struct(a, xyz, None), str(path))
    if a.ndim != 2 or a.shape[1] < 3:
        raise ValueError(f"{path}: expected an (N, 3+) array, got shape {a.shape}")
    inten = a[:, 3].astype(np.float32) if a.shape[1] > 3 else None
    return finite_cloud(PointCloud(a[:, :3].astype(np.float32), inten), str(path))


def read_pointcloud(path: str | Path) -> PointCloud:
    """Dispatch on the extension: ``.bin`` (KITTI), ``.pcd``, ``.npy``, ``.pcap`` (VLP-16, first
    full rotation)."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext == ".bin":
        return read_kitti_bin(path)
    if ext == ".pcd":
        return read_pcd(path)
    if ext == ".npy":
        return read_npy(path)
    if ext == ".pcap":
        from tirdtrack.io.pcap import read_vlp16_pcap

        scans = read_vlp16_pcap(path)
        if not scans:
            raise ValueError(f"{path}: no LiDAR scan in the capture")
        return scans[0]
    raise ValueError(f"{path}: unknown point-cloud extension '{ext}' (use .bin, .pcd, .npy, .pcap)")
