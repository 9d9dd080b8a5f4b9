"""Classical baselines through the tracker interface: ``IdentityTracker`` and ``HotBlob``.

``HotBlob`` is what a roboticist tries first with a thermal camera: people are warmer than most of
a room, so threshold the image and follow the warm blob nearest the last box. Made decent rather
than naive — the threshold is learnt from the first frame (the level that best separates the box
from its surroundings; Otsu or a fixed value on request), blobs come from
``cv2.connectedComponentsWithStats``, first in a tight window around the prediction (the component
that overlaps it best), then in a wider window with candidates gated by distance, size and aspect
ratio; fragments of one body (head, torso, legs at different temperatures) are merged, position
follows a constant-velocity prediction and the size is smoothed and rate-limited. When no blob
passes the gates it keeps the predicted box, reports a low score and widens the window until it
finds the target again. It has no notion of identity: a second warm person or a radiator that
passes the gates is followed — the learned trackers must beat it there.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from tirdtrack.core.boxes import box_iou
from tirdtrack.core.sequence import Frame

from .base import Tracker, clip_to_image

__all__ = ["HotBlob", "IdentityTracker"]


class IdentityTracker(Tracker):
    """Repeats the first box with a constant score: the floor every tracker must clear."""

    name = "identity"
    modalities = ("tir",)

    def __init__(self, score: float = 1.0) -> None:
        super().__init__()
        self.score = float(score)
        self._box = np.zeros(4)

    def _initialize(self, frame: Frame, box_xywh: np.ndarray) -> None:
        self._box = box_xywh.copy()

    def _track(self, frame: Frame) -> tuple[np.ndarray, float]:
        return self._box.copy(), self.score


class HotBlob(Tracker):
    """Follow the warm blob nearest the predicted box (see the module docstring).

    Args:
        threshold: ``"init"`` (learnt in the first frame: of 37 levels between the box's 5th and
            95th percentile, the one maximising "fraction of the box above" minus "fraction of a
            ring around the box above"), ``"otsu"`` (per frame, inside the search window) or a
            number in the frame's raw units (counts, or 0–255 for AGC video).
        search_factor: search window side as a multiple of ``max(w, h)`` of the prediction.
        widen: window growth per consecutive lost frame (until the whole image).
        max_scale_change: a blob's area may differ from the smoothed area by this factor at most.
        max_aspect_change: and its height/width ratio from the smoothed one by this factor (a
            standing person is tall and narrow; a radiator or a monitor usually is not).
        gate: a blob's centre may be at most ``gate × diag(prediction)`` from the predicted centre.
        size_smoothing: weight of the new blob size in the exponential size filter (0..1].
        velocity_smoothing: weight of the newest motion in the velocity estimate (0..1].
        blur_px: Gaussian blur sigma before thresholding (suppresses NETD noise); 0 = none.
        local_margin: while tracking, the first look is a window this fraction of the size
            around the prediction; the component overlapping the prediction best is taken.
        min_overlap: IoU a local component must reach with the prediction; otherwise the wider,
            gated search runs (and, failing it, the frame counts as lost).
        max_size_step: largest per-frame change of the box's width or height (factor).
    """

    name = "hotblob"
    modalities = ("tir",)

    def __init__(
        self,
        threshold: str | float = "init",
        search_factor: float = 3.0,
        widen: float = 1.5,
        max_scale_change: float = 2.5,
        max_aspect_change: float = 1.6,
        gate: float = 1.5,
        size_smoothing: float = 0.3,
        velocity_smoothing: float = 0.5,
        blur_px: float = 1.0,
        local_margin: float = 0.4,
        min_overlap: float = 0.3,
        max_size_step: float = 1.1,
    ) -> None:
        super().__init__()
        if not (isinstance(threshold, int | float) or threshold in ("init", "otsu")):
            raise ValueError(
                f"hotblob: threshold must be 'init', 'otsu' or a number, got {threshold!r}"
            )
        self.threshold = threshold
        self.search_factor = float(search_factor)
        self.widen = float(widen)
        self.max_scale_change = float(max_scale_change)
        self.max_aspect_change = float(max_aspect_change)
        self.gate = float(gate)
        self.size_smoothing = float(size_smoothing)
        self.velocity_smoothing = float(velocity_smoothing)
        self.blur_px = float(blur_px)
        self.local_margin = float(local_margin)
        self.min_overlap = float(min_overlap)
        self.max_size_step = float(max_size_step)
        self._center = np.zeros(2)
        self._size = np.ones(2)
        self._velocity = np.zeros(2)
        self._level = 0.0
        self._lost = 0

    # -- helpers -------------------------------------------------------------------------------
    def _image(self, frame: Frame) -> np.ndarray:
        if frame.tir is None:
            raise ValueError(f"hotblob: frame {frame.index} has no thermal image")
        img: np.ndarray = frame.tir.astype(np.float32)
        if img.ndim == 3:  # AGC video stored as 3 equal channels
            img = img.mean(axis=2, dtype=np.float32)
        if self.blur_px > 0:
            img = cv2.GaussianBlur(img, (0, 0), self.blur_px)
        return img

    def _box(self, center: np.ndarray, size: np.ndarray) -> np.ndarray:
        return np.array([center[0] - size[0] / 2, center[1] - size[1] / 2, size[0], size[1]])

    # -- interface -----------------------------------------------------------------------------
    def _initialize(self, frame: Frame, box_xywh: np.ndarray) -> None:
        img = self._image(frame)
        x, y, w, h = box_xywh
        self._center = np.array([x + w / 2, y + h / 2])
        self._size = np.array([w, h])
        self._velocity = np.zeros(2)
        self._lost = 0
        if isinstance(self.threshold, int | float):
            self._level = float(self.threshold)
            return
        height, width = img.shape
        # target statistics from the box's core, surroundings from a ring around it
        x0, y0 = int(max(0, math.floor(x))), int(max(0, math.floor(y)))
        x1, y1 = int(min(width, math.ceil(x + w))), int(min(height, math.ceil(y + h)))
        inner = img[y0:y1, x0:x1]
        mx, my = int(max(w, 4)), int(max(h, 4))
        ring = img[max(0, y0 - my) : min(height, y1 + my), max(0, x0 - mx) : min(width, x1 + mx)]
        mask = np.ones(ring.shape, bool)
        oy, ox = y0 - max(0, y0 - my), x0 - max(0, x0 - mx)
        mask[oy : oy + inner.shape[0], ox : ox + inner.shape[1]] = False
        # the level that best separates the box from its surroundings: most of the box above it,
        # as little of the ring as possible (a person never fills the box; clutter fills the ring)
        inner_v = inner.ravel()
        ring_v = ring[mask] if mask.any() else img.ravel()
        levels = (
            np.unique(np.percentile(inner_v, np.linspace(5, 95, 37))) if inner.size else np.zeros(0)
        )
        if len(levels) == 0:
            self._level = float(np.median(img))
            return
        gain = (inner_v[None, :] > levels[:, None]).mean(axis=1) - (
            ring_v[None, :] > levels[:, None]
        ).mean(axis=1)
        self._level = float(levels[int(np.argmax(gain))])

    def _window(self, width: int, height: int) -> tuple[int, int, int, int]:
        side = max(self._size) * self.search_factor * self.widen ** min(self._lost, 20)
        half = 0.5 * max(side, 8.0)
        c = self._center + self._velocity
        x0 = int(min(max(0, math.floor(c[0] - half)), width - 1))
        y0 = int(min(max(0, math.floor(c[1] - half)), height - 1))
        x1 = int(min(width, math.ceil(c[0] + half)))
        y1 = int(min(height, math.ceil(c[1] + half)))
        return x0, y0, max(x1, x0 + 1), max(y1, y0 + 1)

    def _binary(self, patch: np.ndarray) -> np.ndarray:
        if self.threshold == "otsu":
            lo, hi = float(patch.min()), float(patch.max())
            if hi <= lo:
                return np.zeros(patch.shape, np.uint8)
            u8 = ((patch - lo) * (255.0 / (hi - lo))).astype(np.uint8)
            _, binary = cv2.threshold(u8, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        else:
            binary = (patch > self._level).astype(np.uint8)
        # close small gaps so that a body split by cooler clothing becomes one blob
        k = max(3, round(float(min(self._size)) * 0.15) | 1)
        return cv2.morphologyEx(binary, cv2.MORPH_CLOSE, np.ones((k, k), np.uint8))

    def _accept(self, new_c: np.ndarray, new_s: np.ndarray, width: int, height: int) -> np.ndarray:
        a = self.velocity_smoothing
        self._velocity = a * (new_c - self._center) + (1 - a) * self._velocity
        # the state stays on the image even if a blob at the border drags it outward
        self._center = np.clip(new_c, 0.0, [width, height])
        s = self.size_smoothing
        self._size = s * new_s + (1 - s) * self._size
        self._lost = 0
        return clip_to_image(self._box(self._center, self._size), width, height)

    def _track_local(self, img: np.ndarray) -> tuple[np.ndarray, float] | None:
        """Follow the target inside a margin around the prediction; None if it is not there.

        In cluttered scenes (daylight thermal, warm ground) the person's blob merges with the
        background as soon as the window is large; near the prediction the warm pixels that
        overlap the predicted box are the target's, so pick the component that best overlaps it.
        """
        height, width = img.shape
        pred_c = self._center + self._velocity
        m = self.local_margin * self._size
        x0 = int(max(0, math.floor(pred_c[0] - self._size[0] / 2 - m[0])))
        y0 = int(max(0, math.floor(pred_c[1] - self._size[1] / 2 - m[1])))
        x1 = int(min(width, math.ceil(pred_c[0] + self._size[0] / 2 + m[0])))
        y1 = int(min(height, math.ceil(pred_c[1] + self._size[1] / 2 + m[1])))
        if x1 - x0 < 2 or y1 - y0 < 2:
            return None
        binary = self._binary(img[y0:y1, x0:x1])
        n, _, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8)
        if n <= 1:
            return None
        st = stats[1:].astype(np.float64)
        boxes = np.c_[st[:, 0] + x0, st[:, 1] + y0, st[:, 2], st[:, 3]]
        pb = self._box(pred_c, self._size)
        iou = box_iou(boxes, pb[None, :])
        best = int(np.argmax(iou))
        if iou[best] < self.min_overlap:
            return None
        # fragments of the same body: components mostly inside the predicted box
        ix = np.maximum(
            0.0,
            np.minimum(boxes[:, 0] + boxes[:, 2], pb[0] + pb[2]) - np.maximum(boxes[:, 0], pb[0]),
        )
        iy = np.maximum(
            0.0,
            np.minimum(boxes[:, 1] + boxes[:, 3], pb[1] + pb[3]) - np.maximum(boxes[:, 1], pb[1]),
        )
        inter = ix * iy
        group = (inter >= 0.5 * boxes[:, 2] * boxes[:, 3]) | (np.arange(len(st)) == best)
        gx0, gy0 = boxes[group, 0].min(), boxes[group, 1].min()
        gx1 = (boxes[group, 0] + boxes[group, 2]).max()
        gy1 = (boxes[group, 1] + boxes[group, 3]).max()
        # an edge on the window border (not the image border) means the blob runs on into the
        # background there: that side's extent is unknown, so the predicted edge stands
        cut = [
            gx0 <= x0 and x0 > 0,
            gy0 <= y0 and y0 > 0,
            gx1 >= x1 and x1 < width,
            gy1 >= y1 and y1 < height,
        ]
        gx0 = pb[0] if cut[0] else gx0
        gy0 = pb[1] if cut[1] else gy0
        gx1 = pb[0] + pb[2] if cut[2] else gx1
        gy1 = pb[1] + pb[3] if cut[3] else gy1
        new_c = np.array([(gx0 + gx1) / 2, (gy0 + gy1) / 2])
        new_s = np.array([gx1 - gx0, gy1 - gy0])
        # cut on both sides of an axis: follow the warm pixels' centroid inside the prediction
        spans = np.array([cut[0] and cut[2], cut[1] and cut[3]])
        if spans.any():
            px0, py0 = int(max(pb[0] - x0, 0)), int(max(pb[1] - y0, 0))
            px1, py1 = int(max(pb[0] + pb[2] - x0, px0 + 1)), int(max(pb[1] + pb[3] - y0, py0 + 1))
            ys, xs = np.nonzero(binary[py0:py1, px0:px1])
            if len(xs):
                centroid = np.array([xs.mean() + px0 + x0 + 0.5, ys.mean() + py0 + y0 + 0.5])
                new_c = np.where(spans, centroid, new_c)
        # a person's size changes slowly: at most max_size_step per frame on each axis
        new_s = np.clip(new_s, self._size / self.max_size_step, self._size * self.max_size_step)
        box = self._accept(new_c, new_s, width, height)
        return box, 0.3 + 0.7 * float(iou[best])

    def _track(self, frame: Frame) -> tuple[np.ndarray, float]:
        img = self._image(frame)
        height, width = img.shape
        if self._lost == 0:
            local = self._track_local(img)
            if local is not None:
                return local
        x0, y0, x1, y1 = self._window(width, height)
        binary = self._binary(img[y0:y1, x0:x1])
        n, _, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8)
        pred_c = self._center + self._velocity
        pred_area = float(self._size[0] * self._size[1])
        diag = float(np.hypot(*self._size))
        if n > 1:
            st = stats[1:].astype(np.float64)
            bx, by, bw, bh = st[:, 0] + x0, st[:, 1] + y0, st[:, 2], st[:, 3]
            cen = np.c_[bx + bw / 2, by + bh / 2]
            dist = np.hypot(*(cen - pred_c).T)
            area = bw * bh
            aspect = np.abs(np.log((bh / bw) / (self._size[1] / self._size[0])))
            # gate by distance (wider while lost), by bounding-box area and by aspect ratio
            reach = self.gate * diag * self.widen ** min(self._lost, 20)
            ok = (
                (dist <= reach)
                & (area >= pred_area / self.max_scale_change**2)
                & (area <= pred_area * self.max_scale_change**2)
                & (aspect <= math.log(self.max_aspect_change))
            )
            # fragments: components inside the predicted box join the chosen blob
            pb = self._box(pred_c, self._size)
            inside = (
                (bx < pb[0] + pb[2]) & (bx + bw > pb[0]) & (by < pb[1] + pb[3]) & (by + bh > pb[1])
            )
            if ok.any():
                cost = dist / max(diag, 1.0) + np.abs(np.log(area / pred_area)) + aspect
                cost[~ok] = np.inf
                best = int(np.argmin(cost))
                group = inside & (st[:, 4] >= 0.02 * pred_area) | (np.arange(len(st)) == best)
                gx0, gy0 = bx[group].min(), by[group].min()
                gx1, gy1 = (bx + bw)[group].max(), (by + bh)[group].max()
                new_c = np.array([(gx0 + gx1) / 2, (gy0 + gy1) / 2])
                new_s = np.array([gx1 - gx0, gy1 - gy0])
                if new_s[0] * new_s[1] > pred_area * self.max_scale_change**2:
                    new_c, new_s = cen[best], np.array([bw[best], bh[best]])
                box = self._accept(new_c, new_s, width, height)
                score = math.exp(-float(dist[best]) / max(diag, 1.0)) * math.exp(
                    -abs(math.log(float(area[best]) / pred_area))
                )
                return box, 0.3 + 0.7 * score
        # lost: coast on the prediction for a few frames, then stand still and widen the search
        self._lost += 1
        if self._lost <= 3:
            self._center = pred_c
        self._velocity *= 0.5
        return clip_to_image(self._box(self._center, self._size), width, height), 0.05
