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


def _png_row_filters(data: bytes, height: int, row_bytes: int) -> list[int]:
    """Filter-type byte of every row of a non-interlaced PNG (IDAT chunks inflated)."""
    import zlib

    i, idat = 8, b""
    while i < len(data):
        n = int.from_bytes(data[i : i + 4], "big")
        if data[i + 4 : i + 8] == b"IDAT":
            idat += data[i + 8 : i + 8 + n]
        i += 12 + n
    raw = zlib.decompress(idat)
    assert len(raw) == height * (1 + row_bytes)
    return [raw[r * (1 + row_bytes)] for r in range(height)]


@pytest.mark.parametrize(
    ("dtype", "channels", "level"),
    [(np.uint16, 1, 1), (np.uint8, 1, 6), (np.uint8, 3, 1), (np.uint16, 1, 0)],
)
def test_png_rows_are_sub_filtered_and_round_trip(
    tmp_path: Path, dtype: type, channels: int, level: int
) -> None:
    rng = np.random.default_rng(3)
    y, x = np.mgrid[0:24, 0:20]
    # A warm gradient with sensor noise: libpng's adaptive choice picks Paeth/Up on most rows.
    img = 40 * y + 25 * x + rng.integers(0, 60, (24, 20)) + (30000 if dtype == np.uint16 else 0)
    if channels == 3:
        img = np.stack([img, img[::-1], img[:, ::-1]], axis=-1)
    img = (img % (np.iinfo(dtype).max + 1)).astype(dtype)
    path = write_image(tmp_path / "f.png", img, png_compression=level)
    np.testing.assert_array_equal(read_image(path), img)
    assert cv2.imread(str(path), cv2.IMREAD_UNCHANGED).dtype == dtype  # plain PNG for any reader
    filters = _png_row_filters(path.read_bytes(), 24, 20 * channels * np.dtype(dtype).itemsize)
    if level == 0 or not hasattr(cv2, "IMWRITE_PNG_FILTER"):
        assert set(filters) <= {0, 1, 2, 3, 4}
    else:
        assert filters == [1] * 24  # Sub on every row (libpng's adaptive choice mixes types)
