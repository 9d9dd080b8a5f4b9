"""Frames as the page shows them: 8-bit PNGs on fixed, per-sequence display scales.

Display only (the tracker reads the stored frames): thermal is stretched between its 1st and
99.5th percentile over a few evenly spaced frames of the sequence — one window for the whole
sequence, so brightness means the same on every frame; depth is coloured on a fixed metric range
(turbo, black = no return), never per-frame min–max; sparse LiDAR depth is spread to the nearest
return within 1 px either side so the projected scan lines are visible at screen size.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass

import cv2
import numpy as np

from tirdtrack.core.sequence import Sequence

__all__ = ["VIEWS", "DisplayConfig", "FrameRenderer"]

#: the images a sequence can show, in the page's order of preference
VIEWS = ("tir", "rgb", "depth")
#: stands for "no return" while spreading sparse depth (beyond any uint16 depth PNG)
_NO_RETURN = np.float32(1e6)


@dataclass(frozen=True)
class DisplayConfig:
    """Display scales: ``depth_min_m``–``depth_max_m`` for the depth colours; ``tir_sample``
    frames set the thermal window; ``cache_frames`` encoded images are kept per view."""

    depth_min_m: float = 0.0
    depth_max_m: float = 10.0
    tir_sample: int = 8
    cache_frames: int = 256

    def __post_init__(self) -> None:
        if not self.depth_max_m > self.depth_min_m >= 0.0:
            raise ValueError(
                f"depth range must satisfy 0 <= min < max, got {self.depth_min_m}, "
                f"{self.depth_max_m}"
            )


class FrameRenderer:
    """Encodes one sequence's frames for the page; thread-safe, with a small LRU cache."""

    def __init__(self, seq: Sequence, cfg: DisplayConfig = DisplayConfig()) -> None:
        self.seq = seq
        self.cfg = cfg
        self.views = tuple(v for v in VIEWS if seq.has(v))
        self._lock = threading.Lock()
        self._cache: OrderedDict[tuple[str, int], bytes] = OrderedDict()
        self._tir_window: tuple[float, float] | None = None

    def tir_window(self) -> tuple[float, float]:
        """``(lo, hi)`` thermal display window in stored units."""
        if self._tir_window is None:
            n = len(self.seq)
            idx = np.unique(np.linspace(0, n - 1, min(self.cfg.tir_sample, n)).round().astype(int))
            vals = np.concatenate([np.asarray(self.seq.load("tir", int(i))).ravel() for i in idx])
            lo, hi = (float(v) for v in np.percentile(vals, [1.0, 99.5]))
            self._tir_window = (lo, hi if hi > lo else lo + 1.0)
        return self._tir_window

    def _render(self, view: str, index: int) -> np.ndarray:
        if view == "tir":
            img = np.asarray(self.seq.load("tir", index), dtype=np.float32)
            lo, hi = self.tir_window()
            return np.clip((img - lo) * (255.0 / (hi - lo)), 0, 255).astype(np.uint8)
        if view == "rgb":
            rgb = np.asarray(self.seq.load("rgb", index))
            return cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
        depth = np.asarray(self.seq.load("depth", index), dtype=np.float32)
        valid = depth > 0
        if self.seq.meta.depth_kind == "sparse":
            # nearest return within the 3x3 neighbourhood (0 = no return must not win)
            far = np.where(valid, depth, _NO_RETURN)
            far = cv2.erode(far, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_REPLICATE)
            valid = far < _NO_RETURN
            depth = np.where(valid, far, 0.0).astype(np.float32)
        lo, hi = self.cfg.depth_min_m, self.cfg.depth_max_m
        u8 = np.clip((depth - lo) * (255.0 / (hi - lo)), 0, 255).astype(np.uint8)
        colour = cv2.applyColorMap(u8, cv2.COLORMAP_TURBO)
        colour[~valid] = 0
        return colour

    def png(self, view: str, index: int) -> bytes:
        """The PNG bytes of ``view`` at frame ``index`` (ValueError for a view it lacks)."""
        if view not in self.views:
            raise ValueError(f"{self.seq.name}: no {view} view (it has {', '.join(self.views)})")
        key = (view, int(index))
        with self._lock:
            hit = self._cache.get(key)
            if hit is not None:
                self._cache.move_to_end(key)
                return hit
        ok, buf = cv2.imencode(
            ".png", self._render(view, int(index)), [cv2.IMWRITE_PNG_COMPRESSION, 1]
        )
        if not ok:  # pragma: no cover - cv2 encodes any uint8 image
            raise RuntimeError(f"{self.seq.name}: frame {index}: PNG encoding failed")
        data = buf.tobytes()
        with self._lock:
            self._cache[key] = data
            while len(self._cache) > self.cfg.cache_frames * max(1, len(self.views)):
                self._cache.popitem(last=False)
        return data
