"""ROS1 / ROS2 (sqlite3, mcap) bags written with rosbags and read back; field layouts; faults."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from tirdtrack.io.bags import (
    detect_topics,
    image_msg_to_array,
    iter_bag_clouds,
    iter_bag_images,
    list_topics,
    pointcloud2_to_cloud,
    write_bag,
)
from tirdtrack.io.pointcloud import PointCloud


def _data(n_clouds: int = 3, n_images: int = 4):
    rng = np.random.default_rng(0)
    clouds = []
    for k in range(n_clouds):
        n = 200
        xyz = rng.uniform(-10, 10, (n, 3)).astype(np.float32)
        clouds.append(
            PointCloud(
                xyz,
                rng.uniform(0, 255, n).astype(np.float32),
                rng.integers(0, 16, n).astype(np.int16),
                np.linspace(-0.1, 0.0, n),
                1_000_000_000 + k * 100_000_000,
            )
        )
    images = [
        (1_000_000_000 + k * 40_000_000, rng.integers(0, 65535, (12, 16)).astype(np.uint16))
        for k in range(n_images)
    ]
    return clouds, images


@pytest.mark.parametrize(("ver", "storage"), [(1, ""), (2, "sqlite3"), (2, "mcap")])
def test_round_trip(tmp_path: Path, ver: int, storage: str) -> None:
    clouds, images = _data()
    p = tmp_path / ("run.bag" if ver == 1 else f"run_{storage}")
    write_bag(p, clouds, images, ros_version=ver, storage=storage or "sqlite3")
    topics = list_topics(p)
    assert topics["/velodyne_points"] == ("sensor_msgs/msg/PointCloud2", 3)
    assert topics["/thermal/image_raw"] == ("sensor_msgs/msg/Image", 4)
    sel = detect_topics(p)
    assert (sel.lidar, sel.image) == ("/velodyne_points", "/thermal/image_raw")
    back = list(iter_bag_clouds(p, sel.lidar))
    for a, b in zip(clouds, back, strict=True):
        np.testing.assert_array_equal(a.xyz, b.xyz)
        np.testing.assert_array_equal(a.ring, b.ring)
        np.testing.assert_allclose(a.time_s, b.time_s, atol=1e-7)
        assert a.stamp_ns == b.stamp_ns
    imgs = list(iter_bag_images(p, sel.image))
    assert [t for t, _ in imgs] == [t for t, _ in images]
    for (_, a), (_, b) in zip(images, imgs, strict=True):
        assert b.dtype == np.uint16
        np.testing.assert_array_equal(a, b)


def _field(name: str, offset: int, datatype: int) -> SimpleNamespace:
    return SimpleNamespace(name=name, offset=offset, datatype=datatype, count=1)


def test_padded_pcl_layout_big_endian_and_nan() -> None:
    # PCL-style 32-byte points (x y z pad intensity pad), big-endian, 2 rows with 8 bytes padding,
    # integer 't' in nanoseconds (Ouster).
    dt = np.dtype(
        {
            "names": ["x", "y", "z", "intensity", "t"],
            "formats": [">f4", ">f4", ">f4", ">f4", ">u4"],
            "offsets": [0, 4, 8, 16, 20],
            "itemsize": 32,
        }
    )
    a = np.zeros((2, 3), dtype=dt)
    a["x"] = [[1, 2, 3], [4, np.nan, 6]]
    a["y"], a["z"], a["intensity"] = 0.5, -1.0, 7.0
    a["t"] = [[0, 1000, 2000], [3000, 4000, 5000]]
    rows = np.concatenate([a.view(np.uint8).reshape(2, -1), np.zeros((2, 8), np.uint8)], axis=1)
    msg = SimpleNamespace(
        fields=[
            _field("x", 0, 7),
            _field("y", 4, 7),
            _field("z", 8, 7),
            _field("intensity", 16, 7),
            _field("t", 20, 6),
        ],
        is_bigendian=True,
        point_step=32,
        row_step=3 * 32 + 8,
        width=3,
        height=2,
        data=rows.reshape(-1),
    )
    c = pointcloud2_to_cloud(msg, 5)
    np.testing.assert_array_equal(c.xyz[:, 0], [1, 2, 3, 4, 6])
    np.testing.assert_allclose(c.time_s, [0, 1e-6, 2e-6, 3e-6, 5e-6])
    assert c.ring is None and c.stamp_ns == 5


def test_image_encodings_with_row_padding() -> None:
    bgr = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    data = np.concatenate([bgr.reshape(2, -1), np.zeros((2, 3), np.uint8)], axis=1).reshape(-1)
    msg = SimpleNamespace(encoding="bgr8", height=2, width=3, step=12, is_bigendian=0, data=data)
    np.testing.assert_array_equal(image_msg_to_array(msg), bgr[..., ::-1])
    m16 = np.array([[1, 256], [65535, 2]], dtype=">u2")
    msg = SimpleNamespace(
        encoding="mono16",
        height=2,
        width=2,
        step=4,
        is_bigendian=1,
        data=np.frombuffer(m16.tobytes(), np.uint8),
    )
    np.testing.assert_array_equal(image_msg_to_array(msg), m16.astype(np.uint16))
    msg.encoding = "32FC1"
    with pytest.raises(ValueError, match="unsupported image encoding"):
        image_msg_to_array(msg)


def test_missing_topic_and_truncated_bag(tmp_path: Path) -> None:
    clouds, images = _data()
    p = tmp_path / "run.bag"
    write_bag(p, clouds, images)
    with pytest.raises(ValueError, match=r"run\.bag: image topic '/ir' not in the bag"):
        detect_topics(p, image_topic="/ir")
    only_lidar = tmp_path / "lidar_only.bag"
    write_bag(only_lidar, clouds, [])
    with pytest.raises(ValueError, match=r"lidar_only\.bag.*image"):
        detect_topics(only_lidar)
    cut = tmp_path / "cut.bag"
    raw = p.read_bytes()
    cut.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ValueError, match=r"cut\.bag"):
        list(iter_bag_clouds(cut, "/velodyne_points"))


def test_compressed_image_png16_and_jpeg() -> None:
    import cv2

    from tirdtrack.io.bags import compressed_image_to_array

    raw = np.arange(12 * 16, dtype=np.uint16).reshape(12, 16) * 300
    ok, png = cv2.imencode(".png", raw)
    assert ok
    msg = SimpleNamespace(format="png", data=png.reshape(-1))
    np.testing.assert_array_equal(compressed_image_to_array(msg), raw)
    bgr = np.zeros((8, 8, 3), np.uint8)
    bgr[..., 2] = 255  # red in BGR
    ok, jpg = cv2.imencode(".jpg", bgr)
    rgb = compressed_image_to_array(SimpleNamespace(format="jpeg", data=jpg.reshape(-1)))
    assert rgb[4, 4, 0] > 200 and rgb[4, 4, 2] < 60
    with pytest.raises(ValueError, match="cannot decode"):
        compressed_image_to_array(SimpleNamespace(format="png", data=np.zeros(10, np.uint8)))
