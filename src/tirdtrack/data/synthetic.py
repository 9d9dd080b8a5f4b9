"""A tiny procedural TIR-D sequence generator for tests, smoke runs and throughput benchmarks.

Not the simulator (``tirdtrack.sim`` renders rooms, people and a ray-cast VLP-16): this draws a
warm elliptical "person" walking across a textured background, with metric depth on sparse
beam rows, in memory and in microseconds, so pipeline tests need no files and no simulator.
Frames are rendered lazily and deterministically from ``(seed, frame)``.
"""

from __future__ import annotations

import numpy as np

from tirdtrack.core.sequence import Sequence, SequenceMeta, TirEncoding

__all__ = ["synthetic_dataset", "synthetic_sequence"]

_BACKGROUND_COUNTS = 20000
_PERSON_COUNTS = 25000
#: linear counts → °C of the synthetic sensor: 20000 → 20 °C, 25000 → 30 °C
_GAIN_C, _OFFSET_C = 0.002, -20.0


def _path(n: int, width: int, height: int, rng: np.random.Generator) -> np.ndarray:
    """``(n, 4)`` xywh boxes of a target drifting smoothly inside the image."""
    t = np.arange(n, dtype=np.float64)
    w0 = rng.uniform(0.10, 0.18) * width
    h0 = w0 * rng.uniform(1.8, 2.6)
    phase = rng.uniform(0, 2 * np.pi, 3)
    cx = width * (0.5 + 0.3 * np.sin(2 * np.pi * t / max(n, 8) + phase[0]))
    cy = height * (0.5 + 0.15 * np.sin(2 * np.pi * t / max(n, 8) * 0.7 + phase[1]))
    scale = 1.0 + 0.25 * np.sin(2 * np.pi * t / max(n, 8) * 0.5 + phase[2])
    w, h = w0 * scale, h0 * scale
    return np.stack([cx - w / 2, cy - h / 2, w, h], axis=1)


class _Renderer:
    def __init__(
        self, boxes: np.ndarray, absent: np.ndarray, width: int, height: int, seed: int
    ) -> None:
        self.boxes = boxes
        self.absent = absent
        self.width, self.height, self.seed = width, height, seed
        yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
        self.xx, self.yy = xx + 0.5, yy + 0.5  # pixel centres
        rng = np.random.default_rng(seed)
        # a fixed background texture so template and search share context
        self.texture = rng.normal(0, 600, (height, width)).astype(np.float32)
        self.bg_depth = np.float32(rng.uniform(6.0, 9.0))
        self.person_depth = rng.uniform(2.0, 4.0, len(boxes)).astype(np.float32)

    def _person(self, i: int) -> np.ndarray:
        if self.absent[i]:
            return np.zeros((self.height, self.width), bool)
        x, y, w, h = self.boxes[i]
        nx = (self.xx - (x + w / 2)) / (w / 2)
        ny = (self.yy - (y + h / 2)) / (h / 2)
        return nx * nx + ny * ny <= 1.0

    def tir(self, i: int) -> np.ndarray:
        rng = np.random.default_rng([self.seed, i])
        img = _BACKGROUND_COUNTS + self.texture + 2000.0 * self.yy / self.height
        img = img + rng.normal(0, 150, img.shape)
        img = np.where(self._person(i), _PERSON_COUNTS + 0.3 * self.texture, img)
        return np.clip(img, 0, 65535).astype(np.uint16)

    def depth(self, i: int) -> np.ndarray:
        d = np.full((self.height, self.width), self.bg_depth, np.float32)
        d = np.where(self._person(i), self.person_depth[i], d).astype(np.float32)
        # a 16-beam LiDAR leaves most rows empty: keep every 4th row
        d[np.arange(self.height) % 4 != 0] = 0.0
        return d

    def rgb(self, i: int) -> np.ndarray:
        t = self.tir(i).astype(np.float32)
        g = np.clip((t - 15000.0) / 20000.0 * 255.0, 0, 255).astype(np.uint8)
        return np.stack([g, g // 2, 255 - g], axis=-1)


def synthetic_sequence(
    name: str = "synth",
    n_frames: int = 40,
    width: int = 96,
    height: int = 72,
    seed: int = 0,
    absent: tuple[int, ...] = (),
    modalities: tuple[str, ...] = ("tir", "depth", "rgb"),
) -> Sequence:
    """One in-memory sequence: TIR uint16 raw counts (with a counts → °C calibration: background
    ~20 °C, person ~30 °C), depth float32 metres (0 = no return, every 4th row), RGB.

    Args:
        absent: frame indices where the target is out of view (``nan`` ground truth).
        modalities: which loaders the sequence offers.
    """
    rng = np.random.default_rng(seed)
    boxes = _path(n_frames, width, height, rng)
    gone = np.zeros(n_frames, bool)
    gone[list(absent)] = True
    gt = boxes.copy()
    gt[gone] = np.nan
    render = _Renderer(boxes, gone, width, height, seed)
    loaders = {"tir": render.tir, "depth": render.depth, "rgb": render.rgb}
    meta = SequenceMeta(
        name=name,
        n_frames=n_frames,
        width=width,
        height=height,
        tir=TirEncoding(16, "raw", counts_to_c_gain=_GAIN_C, counts_to_c_offset=_OFFSET_C),
    )
    return Sequence(meta, gt, {m: loaders[m] for m in modalities}, path=f"<synthetic {name}>")


def synthetic_dataset(n_sequences: int = 4, seed: int = 0, **kwargs: object) -> list[Sequence]:
    """``n_sequences`` synthetic sequences with seeds ``seed, seed + 1, …``."""
    return [
        synthetic_sequence(f"synth{seed + k:03d}", seed=seed + k, **kwargs)  # type: ignore[arg-type]
        for k in range(n_sequences)
    ]
