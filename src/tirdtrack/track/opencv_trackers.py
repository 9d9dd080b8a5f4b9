"""OpenCV's own trackers through the tracker interface: NanoTrack (``cv2.TrackerNano``) and MIL.

**NanoTrack** is the real-data peer of every table: a 1.8 MB Siamese tracker (MobileNetV3-Small
trunk + BAN head) trained on real RGB tracking video (GOT-10k), run exactly as OpenCV runs it, from
the ONNX pair shipped in ``tirdtrack/assets`` (Apache-2.0, ``NOTICE-nanotrack.md``). Its score
(``getTrackingScore``, the classification peak after its penalties) is reported as the presence
confidence. **MIL** (Babenko et al., multiple-instance online boosting) is the classical reference
that reports no confidence (score 1 while it returns a box).

Both read 8-bit BGR images: a thermal frame goes through
:func:`~tirdtrack.core.modality.tir_as_rgb8` (8-bit AGC as it is; 16-bit counts stretched between
their 1st and 99th percentiles, the simplest histogram AGC). OpenCV takes and returns integer
rectangles; a box it returns outside the image is clipped, one it cannot return (``ok`` false) keeps
the last box with score 0.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import cv2
import numpy as np

from tirdtrack.core.modality import tir_as_rgb8
from tirdtrack.core.sequence import Frame

from .base import Tracker, clip_to_image

__all__ = ["MilTracker", "NanoTracker", "nanotrack_model_files"]

# the smallest box side OpenCV's MIL is started on (measured: 4×4, 3×4 and 2×10 px hang it in
# TrackerMIL::init, 4×5 and 3×10 do not)
_MIL_MIN_SIDE = 6


def nanotrack_model_files() -> tuple[Path, Path]:
    """The shipped NanoTrack V2 ONNX pair ``(backbone, neck + head)``."""
    assets = resources.files("tirdtrack") / "assets"
    backbone = Path(str(assets / "nanotrack_v2_backbone.onnx"))
    head = Path(str(assets / "nanotrack_v2_neckhead.onnx"))
    for p in (backbone, head):
        if not p.is_file():
            raise FileNotFoundError(f"{p}: NanoTrack ONNX file missing from the package")
    return backbone, head


def _bgr(frame: Frame) -> np.ndarray:
    if frame.tir is not None:
        return tir_as_rgb8(frame.tir)  # grey: the same in RGB and BGR order
    if frame.rgb is not None:
        return np.ascontiguousarray(frame.rgb[..., ::-1])
    raise ValueError(f"frame {frame.index}: no thermal or colour image for an OpenCV tracker")


def _rect(box_xywh: np.ndarray, width: int, height: int) -> tuple[int, int, int, int]:
    """An integer rectangle of at least 2×2 px inside the image (what OpenCV's trackers take)."""
    x, y, w, h = (float(v) for v in box_xywh)
    x0, y0 = int(np.floor(x)), int(np.floor(y))
    x1, y1 = int(np.ceil(x + w)), int(np.ceil(y + h))
    x0, y0 = min(max(x0, 0), width - 2), min(max(y0, 0), height - 2)
    x1, y1 = min(max(x1, x0 + 2), width), min(max(y1, y0 + 2), height)
    return x0, y0, x1 - x0, y1 - y0


class _OpenCvTracker(Tracker):
    modalities = ("tir",)

    def __init__(self) -> None:
        super().__init__()
        self._cv = None
        self._box = np.zeros(4)

    def _create(self):  # pragma: no cover - each subclass builds its own
        raise NotImplementedError

    def _score(self) -> float:
        return 1.0

    def _initialize(self, frame: Frame, box_xywh: np.ndarray) -> None:
        width, height = self.image_size
        self._cv = self._create()
        self._init_cv(_bgr(frame), _rect(box_xywh, width, height))
        self._box = box_xywh.copy()

    def _init_cv(self, image: np.ndarray, rect: tuple[int, int, int, int]) -> None:
        self._cv.init(image, rect)

    def _track(self, frame: Frame) -> tuple[np.ndarray, float]:
        width, height = self.image_size
        ok, rect = self._cv.update(_bgr(frame))
        if not ok:
            return self._box.copy(), 0.0
        box = clip_to_image(np.asarray(rect, np.float64), width, height)
        self._box = box
        return box.copy(), float(min(max(self._score(), 0.0), 1.0))


class NanoTracker(_OpenCvTracker):
    """OpenCV's ``TrackerNano`` with the shipped NanoTrack V2 ONNX pair (or another pair).

    Args:
        backbone, neckhead: ONNX files (default: the shipped V2 pair).
    """

    name = "nanotrack"

    def __init__(self, backbone: str | Path | None = None, neckhead: str | Path | None = None):
        super().__init__()
        shipped = nanotrack_model_files() if backbone is None or neckhead is None else None
        self.backbone = Path(backbone) if backbone is not None else shipped[0]
        self.neckhead = Path(neckhead) if neckhead is not None else shipped[1]
        for p in (self.backbone, self.neckhead):
            if not p.is_file():
                raise FileNotFoundError(f"{p}: NanoTrack ONNX file not found")

    def _create(self):
        params = cv2.TrackerNano_Params()
        params.backbone = str(self.backbone)
        params.neckhead = str(self.neckhead)
        return cv2.TrackerNano_create(params)

    def _score(self) -> float:
        return float(self._cv.getTrackingScore())


class MilTracker(_OpenCvTracker):
    """OpenCV's ``TrackerMIL`` (online multiple-instance boosting; no confidence: score 1).

    MIL samples its training patches at random from a generator OpenCV does not let us seed
    (``cv2.setRNGSeed`` does not reach it): two runs differ by a pixel or two.
    """

    name = "mil"

    def _create(self):
        return cv2.TrackerMIL_create()

    def _init_cv(self, image: np.ndarray, rect: tuple[int, int, int, int]) -> None:
        """Two boxes OpenCV's MIL cannot start on. A tiny one (under ~20 px², e.g. 4×4 or 2×10:
        a far person seen from above) makes its Haar-feature generator loop for ever; it is
        grown about its centre to at least ``_MIL_MIN_SIDE`` px a side. One that spans the whole
        frame height or width (a person close to the camera) leaves no room for the positive
        patches MIL draws around it, and OpenCV asserts; it is shrunk about its centre, 2 px a
        side at a time, until MIL takes it. Either way the first box MIL returns is that one."""
        img_h, img_w = image.shape[:2]
        x, y, w, h = rect
        nw, nh = min(max(w, _MIL_MIN_SIDE), img_w), min(max(h, _MIL_MIN_SIDE), img_h)
        x = min(max(x - (nw - w) // 2, 0), img_w - nw)
        y = min(max(y - (nh - h) // 2, 0), img_h - nh)
        w, h = nw, nh
        for m in range(0, max(w, h) // 2):
            r = (x + m, y + m, w - 2 * m, h - 2 * m)
            if r[2] < _MIL_MIN_SIDE or r[3] < _MIL_MIN_SIDE:
                break
            try:
                self._cv.init(image, r)
                return
            except cv2.error:
                self._cv = self._create()
        raise ValueError(f"MIL cannot initialise on the box {rect} in a {img_w}x{img_h} image")
