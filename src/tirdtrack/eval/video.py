"""Result videos (``tirdtrack viz``): thermal | depth side by side, ground truth and every
tracker's box, with each tracker's score and range.

The thermal panel uses one fixed grey stretch for the whole video (the 1st–99th percentile of a
few sampled frames) so brightness does not pump from frame to frame; depth is coloured on a fixed
metric scale (:func:`tirdtrack.io.preview.colorize_depth`, black = no return). Written as MP4
(OpenCV ``mp4v``) or GIF (imageio), chosen by the output's suffix.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from tirdtrack.core.sequence import Sequence as TrackSequence
from tirdtrack.io.preview import colorize_depth
from tirdtrack.io.results import SequenceResult

__all__ = ["VideoTrack", "render_frames", "write_video"]

log = logging.getLogger(__name__)

_FONT = cv2.FONT_HERSHEY_SIMPLEX
_GT_RGB = (0, 255, 0)
#: tracker colours (RGB), cycled: orange, cyan, magenta, yellow, red, blue
_COLOURS = (
    (255, 140, 0),
    (0, 200, 255),
    (255, 0, 200),
    (255, 255, 0),
    (255, 40, 40),
    (80, 80, 255),
)


@dataclass(frozen=True)
class VideoTrack:
    """One tracker's results to draw: its name and :class:`~tirdtrack.io.results.SequenceResult`."""

    name: str
    result: SequenceResult


def _text(img: np.ndarray, text: str, org: tuple[int, int], rgb: tuple[int, int, int]) -> None:
    cv2.putText(img, text, org, _FONT, 0.4, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(img, text, org, _FONT, 0.4, rgb, 1, cv2.LINE_AA)


def _box(img: np.ndarray, box: np.ndarray, scale: float, rgb: tuple[int, int, int]) -> None:
    if not np.all(np.isfinite(box)):
        return
    x, y, w, h = box * scale
    cv2.rectangle(img, (round(x), round(y)), (round(x + w) - 1, round(y + h) - 1), rgb, 1)


def _tir_window(seq: TrackSequence) -> tuple[float, float]:
    idx = np.unique(np.linspace(0, len(seq) - 1, min(len(seq), 8)).astype(int))
    samples = [np.asarray(seq.load("tir", int(i)), np.float32) for i in idx]
    lo, hi = np.percentile(np.stack(samples), (1, 99))
    return float(lo), float(max(hi, lo + 1.0))


def render_frames(
    seq: TrackSequence,
    tracks: Sequence[VideoTrack],
    scale: int = 2,
    depth_range_m: tuple[float, float] = (0.0, 10.0),
) -> Iterator[np.ndarray]:
    """Yield ``(H·scale + 18·(1 + trackers), W·scale·panels, 3)`` uint8 RGB frames.

    Raises:
        ValueError: a result whose length differs from the sequence, or a sequence with neither
            thermal nor RGB images.
    """
    for t in tracks:
        if t.result.n_frames != len(seq):
            raise ValueError(
                f"{t.name}: {t.result.n_frames} result frames for {len(seq)} frames of {seq.name}"
            )
    base = "tir" if seq.has("tir") else "rgb" if seq.has("rgb") else None
    if base is None:
        raise ValueError(f"{seq.name}: no thermal or RGB images to draw on")
    lo, hi = _tir_window(seq) if base == "tir" else (0.0, 255.0)
    w, h = seq.meta.width * scale, seq.meta.height * scale
    legend_h = 18 * (1 + len(tracks))
    for i in range(len(seq)):
        img = seq.load(base, i)
        if base == "tir":
            g = np.asarray(img, np.float32)
            if g.ndim == 3:
                g = g.mean(axis=2)
            g = np.clip((g - lo) * (255.0 / (hi - lo)), 0, 255).astype(np.uint8)
            img = np.repeat(g[..., None], 3, axis=2)
        panels = [cv2.resize(np.ascontiguousarray(img), (w, h), interpolation=cv2.INTER_NEAREST)]
        depth_m = seq.load("depth", i)
        if depth_m is not None:
            d = colorize_depth(depth_m, *depth_range_m)
            panels.append(cv2.resize(d, (w, h), interpolation=cv2.INTER_NEAREST))
        for p in panels:
            _box(p, seq.gt_xywh[i], scale, _GT_RGB)
            for k, t in enumerate(tracks):
                _box(p, t.result.boxes_xywh[i], scale, _COLOURS[k % len(_COLOURS)])
        canvas = np.zeros((h + legend_h, w * len(panels), 3), np.uint8)
        canvas[:h] = np.concatenate(panels, axis=1)
        gt_note = "absent" if not np.all(np.isfinite(seq.gt_xywh[i])) else ""
        _text(canvas, f"{seq.name}  frame {i}  ground truth {gt_note}", (4, h + 13), _GT_RGB)
        for k, t in enumerate(tracks):
            r = t.result
            score = f"score {r.confidence[i]:.2f}" if r.confidence is not None else "score -"
            rng = r.range_m[i] if r.range_m is not None else math.nan
            rtxt = f"range {rng:.2f} m" if math.isfinite(rng) else "range -"
            line = f"{t.name}: {score}  {rtxt}"
            _text(canvas, line, (4, h + 13 + 18 * (k + 1)), _COLOURS[k % len(_COLOURS)])
        yield canvas


def write_video(
    out_path: str | Path,
    seq: TrackSequence,
    tracks: Sequence[VideoTrack],
    scale: int = 2,
    fps: float | None = None,
    depth_range_m: tuple[float, float] = (0.0, 10.0),
) -> Path:
    """Render and write the video; ``.mp4`` (cv2 ``mp4v``) or ``.gif`` (imageio).

    Raises:
        ValueError: an unsupported suffix, or the frames cannot be rendered.
    """
    out = Path(out_path)
    suffix = out.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise ValueError(f"{out}: output must end in .mp4 or .gif")
    out.parent.mkdir(parents=True, exist_ok=True)
    rate = float(fps or seq.meta.fps or 25.0)
    frames = render_frames(seq, tracks, scale, depth_range_m)
    if suffix == ".gif":
        import imageio.v2 as imageio

        with imageio.get_writer(out, mode="I", duration=1.0 / rate, loop=0) as gif:
            for f in frames:
                gif.append_data(f)  # type: ignore[attr-defined]
        return out
    first = next(frames)
    size = (first.shape[1], first.shape[0])
    fourcc = cv2.VideoWriter_fourcc(*"mp4v")  # type: ignore[attr-defined]
    writer = cv2.VideoWriter(str(out), fourcc, rate, size)
    if not writer.isOpened():
        raise ValueError(f"{out}: OpenCV cannot open an mp4v writer here")
    try:
        writer.write(cv2.cvtColor(first, cv2.COLOR_RGB2BGR))
        for f in frames:
            writer.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
    finally:
        writer.release()
    log.info("wrote %s (%d×%d, %.1f fps)", out, size[0], size[1], rate)
    return out
