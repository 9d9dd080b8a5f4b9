"""KITTI .bin, PCD and .npy readers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tirdtrack.io.pointcloud import read_kitti_bin, read_npy, read_pcd, read_pointcloud


def test_kitti_bin_real_frame(shared_data: Path) -> None:
    pc = read_kitti_bin(shared_data / "kitti_000000" / "velodyne.bin")
    assert len(pc) == 115_384
    assert pc.xyz.dtype == np.float32 and pc.intensity is not None
    assert pc.intensity.min() >= 0.0 and pc.intensity.max() <= 1.0
    # HDL-64E: 120 m max range.
    assert np.linalg.norm(pc.xyz, axis=1).max() < 130


def test_kitti_bin_truncated(tmp_path: Path) -> None:
    p = tmp_path / "cut.bin"
    p.write_bytes(np.zeros(10, dtype="<f4").tobytes())
    with pytest.raises(ValueError, match=r"cut.bin.*truncated"):
        read_kitti_bin(p)


def test_empty_and_all_nan_clouds(tmp_path: Path) -> None:
    p = tmp_path / "empty.bin"
    p.write_bytes(b"")
    with pytest.raises(ValueError, match=r"empty.bin.*empty"):
        read_kitti_bin(p)
    q = tmp_path / "nan.npy"
    np.save(q, np.full((5, 3), np.nan, dtype=np.float32))
    with pytest.raises(ValueError, match=r"nan.npy.*NaN"):
        read_npy(q)


def test_nan_points_are_dropped(tmp_path: Path) -> None:
    q = tmp_path / "some.npy"
    a = np.array([[1, 2, 3, 0.5], [np.nan, 0, 0, 0], [4, 5, 6, 0.7]], dtype=np.float32)
    np.save(q, a)
    pc = read_npy(q)
    np.testing.assert_array_equal(pc.xyz, a[[0, 2], :3])
    np.testing.assert_allclose(pc.intensity, [0.5, 0.7])


@pytest.mark.parametrize("encoding", ["ASCII", "BINARY", "BINARY_COMPRESSED"])
def test_pcd_round_trip_with_ring_and_time(tmp_path: Path, encoding: str) -> None:
    from pypcd4 import Encoding, PointCloud

    rng = np.random.default_rng(0)
    n = 50
    xyz = rng.normal(size=(n, 3)).astype(np.float32)
    inten = rng.uniform(0, 100, n).astype(np.float32)
    ring = rng.integers(0, 16, n).astype(np.uint16)
    t = np.linspace(-0.1, 0.0, n).astype(np.float32)
    pc = PointCloud.from_xyzirt_points(np.column_stack([xyz, inten, ring, t]))
    p = tmp_path / f"c_{encoding}.pcd"
    pc.save(p, encoding=getattr(Encoding, encoding))
    back = read_pointcloud(p)
    np.testing.assert_allclose(back.xyz, xyz, rtol=1e-5 if encoding == "ASCII" else 0)
    np.testing.assert_array_equal(back.ring, ring)
    np.testing.assert_allclose(back.time_s, t, atol=1e-6)
    assert read_pcd(p).intensity is not None


def test_unknown_extension(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown point-cloud extension"):
        read_pointcloud(tmp_path / "x.las")


def test_npy_faults_are_clean_errors_naming_the_file(tmp_path: Path) -> None:
    import io as _io

    from tirdtrack.io import DatasetError

    p = tmp_path / "c.npy"
    p.write_bytes(b"")
    with pytest.raises(DatasetError, match=r"c\.npy: empty file"):
        read_npy(p)
    buf = _io.BytesIO()
    np.save(buf, np.zeros((4, 3), np.float32))
    good = buf.getvalue()
    p.write_bytes(good.replace(b"(4, 3)", b"(9999999999, 3)"))  # header lies about the shape
    with pytest.raises(DatasetError, match=r"c\.npy: header claims shape \(9999999999, 3\)"):
        read_npy(p)
    p.write_bytes(good[:6] + bytes([good[6] ^ 0xFF]) + good[7:])  # flipped version byte
    with pytest.raises(DatasetError, match=r"c\.npy: not a valid \.npy array header"):
        read_npy(p)
    np.save(p, np.array([["a", "b", "c"]]))
    with pytest.raises(DatasetError, match=r"c\.npy: array has dtype <U1"):
        read_npy(p)
    np.save(p, np.ones((2, 3), np.complex64))
    with pytest.raises(DatasetError, match=r"c\.npy: array has dtype complex64"):
        read_npy(p)
    np.save(p, np.array([1, "x"], dtype=object), allow_pickle=True)
    with pytest.raises(DatasetError, match=r"c\.npy: array holds Python objects"):
        read_npy(p)
