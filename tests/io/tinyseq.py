"""Tiny sequences for the io tests: 5 frames of 16×12 pixels, every modality, exact values.

A plain module (not conftest) so test files can import the builders: ``from .tinyseq import ...``.
"""

from __future__ import annotations

import numpy as np

from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.sequence import SequenceMeta, TirEncoding
from tirdtrack.core.transforms import RigidTransform, rot_y

N, W, H = 5, 16, 12


def tiny_meta(name: str = "tiny", **kw: object) -> SequenceMeta:
    args: dict[str, object] = {
        "name": name,
        "n_frames": N,
        "width": W,
        "height": H,
        "fps": 12.5,
        "t_ns": tuple(1_700_000_000_000_000_000 + 80_000_000 * i + 7 for i in range(N)),
        "tir": TirEncoding(16, "raw", 0.04, -273.15),
        "camera": PinholeCamera(20.5, 20.25, 7.5, 5.5, W, H, (-0.1, 0.01, 1e-4, -2e-4, 0.0)),
        "T_cam_lidar": RigidTransform(rot_y(0.1), [0.05, -0.2, 0.1]),
        "tags": ("indoor", "dark"),
        "attributes": {"occlusion": True, "people": 2, "scene": {"room": "lab", "lux": 0.5}},
        "provenance": {"generator": "test", "seed": 3},
        "extra": {"note": "exact"},
    }
    args.update(kw)
    return SequenceMeta(**args)  # type: ignore[arg-type]


def tiny_data(seed: int = 0) -> dict[str, object]:
    """Frames and boxes: tir uint16, depth on the mm grid (some 0 = no return), rgb uint8."""
    rng = np.random.default_rng(seed)
    tir = [rng.integers(0, 65536, (H, W), dtype=np.uint16) for _ in range(N)]
    depth_mm = rng.integers(0, 20000, (N, H, W))
    depth_mm[:, :3] = 0
    depth = [(d * 0.001).astype(np.float32) for d in depth_mm]
    rgb = [rng.integers(0, 256, (H, W, 3), dtype=np.uint8) for _ in range(N)]
    gt = np.array(
        [
            [1.5, 2.0, 3.25, 4.0],
            [0.1, 0.2, 0.30000000000000004, 7.0],
            [np.nan] * 4,
            [-2.0, 3.0, 5.0, 6.0],
            [10.0, 8.0, 1e-3, 3.0],
        ]
    )
    per_frame = {
        "visible_fraction": np.array([1.0, 0.5, 0.0, 0.25, 1.0], dtype=np.float32),
        "target_xyz_cam": rng.normal(size=(N, 3)),
        "occluded": np.array([0, 1, 1, 0, 0], dtype=bool),
    }
    return {"tir": tir, "depth_m": depth, "rgb": rgb, "gt_xywh": gt, "per_frame": per_frame}
