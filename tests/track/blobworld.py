"""A tiny thermal world for tracker tests: one warm walker on a noisy, cooler room with a static
warm distractor, a LiDAR-like sparse depth image, and absent frames when the walker leaves.

Also the tiny tracker-network config the tests build untrained models from. A plain module (not
conftest) so test files can import it: ``from .blobworld import ...``.
"""

from __future__ import annotations

import numpy as np

from tirdtrack.config.model import (
    BackboneConfig,
    HeadConfig,
    InputEncoding,
    ModelConfig,
    TransformerConfig,
)
from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.sequence import Sequence, SequenceMeta, TirEncoding

W, H = 96, 72
CAMERA = PinholeCamera(80.0, 80.0, W / 2 - 0.5, H / 2 - 0.5, W, H)


def blob_world(
    n: int = 30, seed: int = 0, gone: tuple[int, int] | None = None
) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """``(gt (n, 4), tir uint16 frames, depth_m float32 frames)``; frames in ``gone`` are absent."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:H, 0:W]
    gt = np.full((n, 4), np.nan)
    tir, depth = [], []
    for i in range(n):
        img = 7000.0 + 30.0 * rng.standard_normal((H, W))
        img[50:60, 80:90] += 500.0  # a warm radiator-like box, far from the walker's path
        d = np.zeros((H, W), np.float32)
        rows = (yy % 6) == 0  # scan lines of a sparse LiDAR
        d[rows] = 6.0
        present = gone is None or not gone[0] <= i < gone[1]
        if present:
            cx = 20.0 + 1.5 * i
            cy = 34.0 + 3.0 * np.sin(i / 5.0)
            bw, bh = 10.0, 24.0
            body = (np.abs(xx + 0.5 - cx) < bw / 2) & (np.abs(yy + 0.5 - cy) < bh / 2)
            img[body] += 600.0
            d[body & rows] = 3.0
            x0, y0 = np.min(xx[body]), np.min(yy[body])
            gt[i] = [x0, y0, np.max(xx[body]) + 1 - x0, np.max(yy[body]) + 1 - y0]
        tir.append(np.clip(img, 0, 65535).astype(np.uint16))
        depth.append(d)
    return gt, tir, depth


def blob_meta(name: str, n: int, tags: tuple[str, ...] = ()) -> SequenceMeta:
    return SequenceMeta(name, n, W, H, tir=TirEncoding(16, "raw"), camera=CAMERA, tags=tags)


def blob_sequence(n: int = 30, seed: int = 0, gone: tuple[int, int] | None = None) -> Sequence:
    """The world as an in-memory :class:`Sequence`."""
    gt, tir, depth = blob_world(n, seed, gone)
    return Sequence(blob_meta("blob", n), gt, {"tir": tir.__getitem__, "depth": depth.__getitem__})


def tiny_config(**kw: object) -> ModelConfig:
    args: dict[str, object] = {
        "name": "tiny_tird",
        "modalities": ("tir", "depth"),
        "num_templates": 2,
        "template_size": 32,
        "search_size": 64,
        "backbone": BackboneConfig("resnet18", ("all",), True),
        "transformer": TransformerConfig(32, 2, 1, 1, 64, 0.0),
        "head": HeadConfig(channels=16, score_head=True),
        "encoding": InputEncoding(tir_min=6500.0, tir_max=8500.0, depth_max_m=8.0),
    }
    args.update(kw)
    return ModelConfig(**args)  # type: ignore[arg-type]


def blob_dataset_folder(path, n: int = 10, seed: int = 0):
    """The world written as one sequence folder at ``path``; returns it."""
    from tirdtrack.io.sequence_folder import write_sequence

    gt, tir, depth = blob_world(n, seed=seed)
    write_sequence(path, blob_meta(path.name, n), gt, tir, depth)
    return path
