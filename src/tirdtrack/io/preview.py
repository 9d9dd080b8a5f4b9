"""Contact sheets: a quick visual check of a sequence (``tirdtrack inspect --preview``).

One row per sampled frame: thermal | depth | thermal with the ground-truth box. Depth is coloured on
a **fixed metric scale** (default 0–10 m, turbo colormap, black = no return) with a labelled scale
bar, so the same colour means the same distance in every frame and every sequence — the per-frame
min–max colouring of RGB-D trackers would hide exactly the depth errors one inspects for. Thermal
is stretched per frame between its 1st and 99th percentile, for display only. A sequence without
thermal shows its RGB image in the first and third columns.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from tirdtrack.core.sequence import Sequence

from .dataset import sample_indices
from .images import write_image

__all__ = ["colorize_depth", "contact_sheet", "write_preview"]

_FONT = cv2.FONT_HERSHEY_SIMPLEX
_BOX_RGB = (0, 255, 0)
_HEADER_H = 22
_BAR_H = 46
_GAP = 4


def colorize_depth(depth_m: np.ndarray, min_m: float = 0.0, max_m: float = 10.0) -> np.ndarray:
    """``(H, W)`` float32 metres → ``(H, W, 3)`` uint8 RGB on a fixed scale; 0 (no return) black.

    Depths outside ``[min_m, max_m]`` saturate at the ends of the colormap.
    """
    if not max_m > min_m:
        raise ValueError(f"colorize_depth: need max_m > min_m, got {min_m}..{max_m}")
    d = np.asarray(depth_m, dtype=np.float32)
    level = np.clip((d - min_m) * (255.0 / (max_m - min_m)), 0, 255).astype(np.uint8)
    rgb = cv2.cvtColor(cv2.applyColorMap(level, cv2.COLORMAP_TURBO), cv2.COLOR_BGR2RGB)
    rgb[d <= 0] = 0
    return rgb


def _stretch(img: np.ndarray) -> np.ndarray:
    """Thermal/grey frame → ``(H, W, 3)`` uint8 grey, 1st–99th percentile stretch (display only)."""
    if img.ndim == 3:
        return img.astype(np.uint8)
    if img.dtype == np.uint8:
        g = img
    else:
        # Raw counts occupy a narrow band of the 16-bit range; a full-range map would be black.
        lo, hi = np.percentile(img, (1, 99))
        scale = 255.0 / max(float(hi - lo), 1.0)
        g = np.clip((img.astype(np.float32) - lo) * scale, 0, 255).astype(np.uint8)
    return np.repeat(g[..., None], 3, axis=2)


def _text(img: np.ndarray, text: str, org: tuple[int, int], scale: float = 0.4) -> None:
    # Dark outline under white text keeps labels readable on any background.
    cv2.putText(img, text, org, _FONT, scale, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(img, text, org, _FONT, scale, (255, 255, 255), 1, cv2.LINE_AA)


def _scale_bar(width: int, min_m: float, max_m: float) -> np.ndarray:
    """A labelled horizontal colour bar for the depth scale, ``(_BAR_H, width, 3)`` uint8."""
    bar = np.full((_BAR_H, width, 3), 32, dtype=np.uint8)
    margin = min(12, width // 10)
    ramp = np.linspace(min_m, max_m, width - 2 * margin, dtype=np.float32)
    # The ramp's first value may be 0, which colorize_depth reserves for "no return": nudge it.
    ramp = np.maximum(ramp, 1e-3)
    bar[4:18, margin : width - margin] = colorize_depth(ramp[None, :].repeat(14, 0), min_m, max_m)
    step = _nice_step((max_m - min_m) / 5)
    ticks = np.arange(np.ceil(min_m / step) * step, max_m + 1e-9, step)
    for t in ticks:
        x = margin + round((t - min_m) / (max_m - min_m) * (width - 2 * margin - 1))
        cv2.line(bar, (x, 18), (x, 22), (255, 255, 255), 1)
        label = f"{t:g}"
        (tw, _), _ = cv2.getTextSize(label, _FONT, 0.35, 1)
        _text(bar, label, (min(max(x - tw // 2, 0), width - tw), 33), 0.35)
    _text(bar, "depth [m], black = no return", (margin, 44), 0.35)
    return bar


def _nice_step(raw: float) -> float:
    """The 1-2-5 step nearest above ``raw`` (tick spacing)."""
    exp = 10.0 ** np.floor(np.log10(raw))
    return float(next(m * exp for m in (1, 2, 5, 10) if m * exp >= raw - 1e-12))


def contact_sheet(
    seq: Sequence,
    n_frames: int = 4,
    depth_range_m: tuple[float, float] = (0.0, 10.0),
    max_panel_width: int = 320,
) -> np.ndarray:
    """Render a contact sheet of ``n_frames`` evenly spaced frames.

    Args:
        seq: any sequence; missing modalities show as grey panels saying so.
        n_frames: rows (fewer if the sequence is shorter).
        depth_range_m: the fixed metric range of the depth colormap.
        max_panel_width: panels wider than this are scaled down (area interpolation for images,
            nearest for depth so no false intermediate depths appear).

    Returns:
        ``(H, W, 3)`` uint8 RGB image.
    """
    W, H = seq.meta.width, seq.meta.height
    s = min(1.0, max_panel_width / W)
    pw, ph = max(1, round(W * s)), max(1, round(H * s))
    base = "tir" if seq.has("tir") else ("rgb" if seq.has("rgb") else None)
    lo, hi = depth_range_m
    titles = (base.upper() if base else "no image", f"depth {lo:g}-{hi:g} m", "ground truth")
    header = np.full((_HEADER_H, 3 * pw + 2 * _GAP, 3), 32, dtype=np.uint8)
    for c, title in enumerate(titles):
        _text(header, title, (c * (pw + _GAP) + 4, 15))
    rows = [header]
    for i in sample_indices(len(seq), n_frames):
        i = int(i)
        frame = seq.frame(i)
        blank = np.full((ph, pw, 3), 64, dtype=np.uint8)
        img = frame.get(base) if base else None
        if img is not None:
            left = cv2.resize(_stretch(img), (pw, ph), interpolation=cv2.INTER_AREA)
        else:
            left = blank.copy()
            _text(left, "no image", (4, ph // 2))
        if frame.depth_m is not None:
            coloured = colorize_depth(frame.depth_m, lo, hi)
            depth = cv2.resize(coloured, (pw, ph), interpolation=cv2.INTER_NEAREST)
        else:
            depth = blank.copy()
            _text(depth, "no depth", (4, ph // 2))
        boxed = left.copy()
        box = seq.gt_xywh[i]
        if np.all(np.isfinite(box)):
            x0, y0 = round(box[0] * s), round(box[1] * s)
            x1, y1 = round((box[0] + box[2]) * s) - 1, round((box[1] + box[3]) * s) - 1
            cv2.rectangle(boxed, (x0, y0), (max(x0, x1), max(y0, y1)), _BOX_RGB, 1)
        else:
            _text(boxed, "target absent", (4, ph - 6))
        _text(left, f"frame {i}", (4, 14))
        gap = np.zeros((ph, _GAP, 3), dtype=np.uint8)
        rows.append(np.hstack([left, gap, depth, gap, boxed]))
        rows.append(np.zeros((_GAP, 3 * pw + 2 * _GAP, 3), dtype=np.uint8))
    rows.append(_scale_bar(3 * pw + 2 * _GAP, lo, hi))
    return np.ascontiguousarray(np.vstack(rows))


def write_preview(
    seq: Sequence,
    out_path: str | Path,
    n_frames: int = 4,
    depth_range_m: tuple[float, float] = (0.0, 10.0),
) -> Path:
    """Render :func:`contact_sheet` and write it as PNG (or JPEG, by suffix) to ``out_path``."""
    out = Path(out_path)
    if out.parent and not out.parent.is_dir():
        raise FileNotFoundError(f"{out}: folder {out.parent} does not exist")
    return write_image(out, contact_sheet(seq, n_frames, depth_range_m))
