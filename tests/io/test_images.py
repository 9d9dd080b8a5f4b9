"""PNG/JPEG reading and writing: exact round trips, RGB order, truncation and missing files."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from tirdtrack.io import DatasetError
from tirdtrack.io.images import read_image, read_image_size, write_image


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_png_round_trip_keeps_bit_depth(tmp_path: Path, dtype: type) -> None:
    img = np.random.default_rng(1).integers(0, np.iinfo(dtype).max + 1, (7, 9), dtype=dtype)
    back = read_image(write_image(tmp_path / "a.png", img))
    assert back.dtype == dtype and back.shape == (7, 9)
    np.testing.assert_array_equal(back, img)


def test_colour_is_rgb_in_memory_and_bgr_on_disk(tmp_path: Path) -> None:
    img = np.zeros((2, 3, 3), dtype=np.uint8)
    img[..., 0] = 200  # red
    write_image(tmp_path / "c.png", img)
    np.testing.assert_array_equal(read_image(tmp_path / "c.png"), img)
    # What OpenCV sees on disk is BGR: red lands in its last channel.
    assert cv2.imread(str(tmp_path / "c.png"))[0, 0].tolist() == [0, 0, 200]


def test_truncated_png_is_refused_naming_the_file(tmp_path: Path) -> None:
    img = np.random.default_rng(2).integers(0, 65535, (32, 32), dtype=np.uint16)
    p = write_image(tmp_path / "t.png", img)
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError, match=r"t\.png: truncated PNG"):
        read_image(p)


def test_truncated_jpeg_is_refused(tmp_path: Path) -> None:
    img = np.random.default_rng(3).integers(0, 255, (32, 32, 3), dtype=np.uint8)
    p = write_image(tmp_path / "t.jpg", img)
    assert read_image(p).shape == (32, 32, 3)
    p.write_bytes(p.read_bytes()[:-300])
    with pytest.raises(DatasetError, match=r"t\.jpg: truncated JPEG"):
        read_image(p)


def test_missing_empty_and_garbage_files(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match=r"nope\.png: file not found"):
        read_image(tmp_path / "nope.png")
    (tmp_path / "e.png").write_bytes(b"")
    with pytest.raises(DatasetError, match=r"e\.png: empty file"):
        read_image(tmp_path / "e.png")
    (tmp_path / "g.png").write_bytes(b"not an image at all")
    with pytest.raises(DatasetError, match=r"g\.png: not a decodable image"):
        read_image(tmp_path / "g.png")


def test_gray_mode_and_size_from_header(tmp_path: Path) -> None:
    img = np.full((5, 11, 3), 77, dtype=np.uint8)
    write_image(tmp_path / "g.png", img)
    assert read_image(tmp_path / "g.png", "gray").shape == (5, 11)
    assert read_image(tmp_path / "g.png", "gray")[0, 0] == 77
    assert read_image_size(tmp_path / "g.png") == (11, 5)
    write_image(tmp_path / "g.jpg", img)
    assert read_image_size(tmp_path / "g.jpg") == (11, 5)


def test_write_refuses_float_and_bad_shapes(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="uint8 or uint16"):
        write_image(tmp_path / "f.png", np.zeros((2, 2), dtype=np.float32))
    with pytest.raises(ValueError, match="expected"):
        write_image(tmp_path / "f.png", np.zeros((2, 2, 2), dtype=np.uint8))
