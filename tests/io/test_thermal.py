"""Thermal readers: 8/16-bit stills, grey-as-colour, palettes, video, HIKMICRO HDRI block."""

from __future__ import annotations

import struct
from pathlib import Path

import cv2
import numpy as np
import pytest

from tirdtrack.io.thermal import (
    iter_thermal_video,
    read_hikmicro_jpeg,
    read_thermal_image,
    to_single_channel,
)


def test_png_and_tiff_keep_bit_depth(tmp_path: Path) -> None:
    raw = (np.arange(192 * 256, dtype=np.uint32) % 65521).astype(np.uint16).reshape(192, 256)
    for ext in (".png", ".tiff"):
        p = tmp_path / f"f{ext}"
        assert cv2.imwrite(str(p), raw)
        got = read_thermal_image(p)
        assert got.dtype == np.uint16
        np.testing.assert_array_equal(got, raw)
    p8 = tmp_path / "g.png"
    cv2.imwrite(str(p8), (raw >> 8).astype(np.uint8))
    assert read_thermal_image(p8).dtype == np.uint8


def test_real_rgbt234_infrared_is_grey(shared_data: Path) -> None:
    f = sorted((shared_data / "rgbt234_diamond" / "infrared").glob("*.jpg"))[0]
    img = read_thermal_image(f)
    assert img.shape == (460, 630) and img.dtype == np.uint8


def test_palette_is_refused_unless_allowed() -> None:
    img = np.zeros((4, 4, 3), np.uint8)
    img[..., 0] = 200  # red-hot palette
    with pytest.raises(ValueError, match="palette"):
        to_single_channel(img, "x.png")
    assert to_single_channel(img, "x.png", allow_palette=True).shape == (4, 4)


def _hikmicro_bytes(raw: np.ndarray) -> bytes:
    h, w = raw.shape
    ok, jpg = cv2.imencode(".jpg", np.zeros((480, 640, 3), np.uint8))
    assert ok
    header = b"HDRI" + bytes(8) + struct.pack("<III", w, h, w * h * 2 + 1024) + bytes(20)
    assert len(header) == 44
    return jpg.tobytes() + header + raw.astype("<u2").tobytes() + bytes(1024) + b"PK\x03\x04zip"


def test_hikmicro_hdri_block(tmp_path: Path) -> None:
    raw = np.random.default_rng(0).integers(0, 65535, (192, 256)).astype(np.uint16)
    p = tmp_path / "HM0001.jpeg"
    p.write_bytes(_hikmicro_bytes(raw))
    fr = read_hikmicro_jpeg(p)
    assert (fr.width, fr.height) == (256, 192)
    np.testing.assert_array_equal(fr.raw, raw)
    np.testing.assert_array_equal(read_thermal_image(p), raw)
    cut = tmp_path / "HM0002.jpeg"
    cut.write_bytes(_hikmicro_bytes(raw)[:-60000])
    with pytest.raises(ValueError, match=r"HM0002\.jpeg.*truncated"):
        read_hikmicro_jpeg(cut)
    plain = tmp_path / "plain.jpg"
    cv2.imwrite(str(plain), np.zeros((8, 8), np.uint8))
    with pytest.raises(ValueError, match="no HDRI block"):
        read_hikmicro_jpeg(plain)


def test_avi_video_frames_and_times(tmp_path: Path) -> None:
    p = tmp_path / "t.avi"
    w = cv2.VideoWriter(str(p), cv2.VideoWriter_fourcc(*"MJPG"), 25, (64, 48), False)
    for i in range(5):
        w.write(np.full((48, 64), 30 + i * 40, np.uint8))
    w.release()
    frames = list(iter_thermal_video(p))
    assert len(frames) == 5
    assert [t for t, _ in frames] == [0, 40_000_000, 80_000_000, 120_000_000, 160_000_000]
    for i, (_, f) in enumerate(frames):
        assert f.shape == (48, 64) and f.dtype == np.uint8
        assert abs(int(np.median(f)) - (30 + i * 40)) <= 3
    bad = tmp_path / "bad.mp4"
    bad.write_bytes(b"not a video")
    with pytest.raises(ValueError, match=r"bad\.mp4"):
        list(iter_thermal_video(bad))
