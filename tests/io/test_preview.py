"""Contact sheets: fixed metric depth colours, layout, box overlay."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from tirdtrack.io.images import read_image
from tirdtrack.io.preview import (
    _BAR_H,
    _GAP,
    _HEADER_H,
    colorize_depth,
    contact_sheet,
    write_preview,
)
from tirdtrack.io.sequence_folder import read_sequence

from .tinyseq import H, W


def test_depth_colours_are_fixed_not_min_max() -> None:
    alone = colorize_depth(np.array([[5.0]], dtype=np.float32))
    with_far = colorize_depth(np.array([[5.0, 9.0, 0.5]], dtype=np.float32))
    # The same distance gets the same colour whatever else is in the frame.
    np.testing.assert_array_equal(alone[0, 0], with_far[0, 0])
    assert not np.array_equal(with_far[0, 0], with_far[0, 1])


def test_no_return_is_black_and_out_of_range_saturates() -> None:
    c = colorize_depth(np.array([[0.0, 10.0, 25.0, 0.001]], dtype=np.float32), 0.0, 10.0)
    assert c[0, 0].tolist() == [0, 0, 0]
    np.testing.assert_array_equal(c[0, 1], c[0, 2])
    assert c[0, 3].sum() > 0


def test_sheet_layout_and_box(tiny_sequence: Callable[..., Path]) -> None:
    seq = read_sequence(tiny_sequence())
    sheet = contact_sheet(seq, n_frames=2)
    # header + 2 rows of (panel + gap) + scale bar; 3 panels and 2 gaps across.
    assert sheet.shape == (_HEADER_H + 2 * (H + _GAP) + _BAR_H, 3 * W + 2 * _GAP, 3)
    assert sheet.dtype == np.uint8
    # Frame 0's box is x,y,w,h = 1.5,2,3.25,4 → left edge at column round(1.5) = 2 of panel 3.
    top = _HEADER_H
    right_panel = sheet[top : top + H, 2 * (W + _GAP) :]
    green = (right_panel[..., 1] == 255) & (right_panel[..., 0] == 0)
    assert green[2:6, 2].all()


def test_sheet_without_depth_and_scaled_panels(tiny_sequence: Callable[..., Path]) -> None:
    seq = read_sequence(tiny_sequence(no_depth=True))
    sheet = contact_sheet(seq, n_frames=3, max_panel_width=8)
    assert sheet.shape == (_HEADER_H + 3 * (6 + _GAP) + _BAR_H, 3 * 8 + 2 * _GAP, 3)


def test_write_preview(tiny_sequence: Callable[..., Path], tmp_path: Path) -> None:
    seq = read_sequence(tiny_sequence())
    out = write_preview(seq, tmp_path / "sheet.png", n_frames=3)
    assert read_image(out).shape == contact_sheet(seq, 3).shape
