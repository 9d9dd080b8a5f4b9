"""ROS1 ``.bag`` and ROS2 bags (sqlite3 or mcap) through ``rosbags``: point clouds and images.

``sensor_msgs/PointCloud2`` of any field layout is decoded through a structured dtype built from its
``fields`` (offsets, datatypes, counts, endianness, row padding), so the Velodyne driver's packed
XYZIRT (22-byte points), PCL's padded 32-byte points and Ouster's layout all work; ``ring`` and
the per-point ``time`` (float seconds, or integer ``t`` nanoseconds) are kept when present.
``sensor_msgs/Image`` in ``mono8``, ``mono16``, ``8UC1``, ``16UC1``, ``rgb8``, ``bgr8`` (row padding
and big-endian data handled) and ``sensor_msgs/CompressedImage`` (PNG keeps 16 bits) are decoded.

Times: a message's ``header.stamp`` (sensor time) is used; when it is zero (some drivers), the
bag's receive time is, and a warning says so.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tirdtrack.io.pointcloud import PointCloud, cloud_from_struct, finite_cloud

__all__ = [
    "BagTopics",
    "choose_topics",
    "compressed_image_to_array",
    "detect_topics",
    "image_msg_to_array",
    "iter_bag_clouds",
    "iter_bag_images",
    "list_topics",
    "open_bag",
    "pointcloud2_to_cloud",
    "stamp_ns",
    "write_bag",
]

log = logging.getLogger(__name__)

PC2 = "sensor_msgs/msg/PointCloud2"
IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
#: sensor_msgs/PointField datatype codes → NumPy kinds.
_PF = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
_THERMAL_HINTS = ("thermal", "lwir", "ir", "flir", "boson", "hikmicro", "tir")


@dataclass(frozen=True)
class BagTopics:
    """The point-cloud and image topics chosen for a conversion."""

    lidar: str
    image: str
    image_type: str


def _bag_paths(path: Path) -> list[Path]:
    if not path.exists():
        raise FileNotFoundError(f"bag not found: {path}")
    # A ROS2 bag is a directory with metadata.yaml; accept one of its storage files too.
    if (
        path.is_file()
        and path.suffix in (".db3", ".mcap")
        and (path.parent / "metadata.yaml").exists()
    ):
        return [path.parent]
    return [path]


def _open(path: Path) -> Any:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    reader = AnyReader(_bag_paths(path), default_typestore=get_typestore(Stores.ROS2_HUMBLE))
    try:
        reader.open()
    except Exception as exc:  # rosbags raises its own error types for each storage format
        raise ValueError(f"{path}: cannot open bag: {exc}") from exc
    return reader


def list_topics(path: str | Path) -> dict[str, tuple[str, int]]:
    """``topic → (message type, message count)``."""
    path = Path(path)
    reader = _open(path)
    try:
        return {c.topic: (c.msgtype, int(c.msgcount)) for c in reader.connections}
    finally:
        reader.close()


def detect_topics(
    path: str | Path, lidar_topic: str | None = None, image_topic: str | None = None
) -> BagTopics:
    """Pick the LiDAR and thermal-image topics: the named ones (checked), else by message type.

    Several image topics: the one whose name suggests thermal (``thermal``, ``lwir``, ``ir``…).

    Raises:
        ValueError: a named topic is absent or of the wrong type, or no (unique) candidate exists.
    """
    path = Path(path)
    return choose_topics(list_topics(path), str(path), lidar_topic, image_topic)


def choose_topics(
    topics: dict[str, tuple[str, int]],
    where: str,
    lidar_topic: str | None = None,
    image_topic: str | None = None,
    need_lidar: bool = True,
) -> BagTopics:
    """:func:`detect_topics` over a ``topic → (type, count)`` listing of any reader (bag, MCAP).

    With ``need_lidar=False`` a log without a point-cloud topic is accepted (``lidar`` = "").
    """
    listing = ", ".join(f"{t} [{m}]" for t, (m, _) in sorted(topics.items())) or "none"

    def pick(name: str | None, types: tuple[str, ...], what: str, hints: tuple[str, ...]) -> str:
        if name is not None:
            if name not in topics:
                raise ValueError(
                    f"{where}: {what} topic '{name}' not in the bag (topics: {listing})"
                )
            if topics[name][0] not in types:
                raise ValueError(f"{where}: topic '{name}' is {topics[name][0]}, not {what}")
            if topics[name][1] == 0:
                raise ValueError(f"{where}: {what} topic '{name}' has no messages")
            return name
        cands = sorted(t for t, (m, n) in topics.items() if m in types and n > 0)
        if not cands:
            raise ValueError(f"{where}: no {what} topic ({' / '.join(types)}); topics: {listing}")
        if len(cands) > 1:
            hinted = [t for t in cands if any(h in t.lower() for h in hints)]
            if len(hinted) != 1:
                raise ValueError(f"{where}: several {what} topics {cands}; name one explicitly")
            return hinted[0]
        return cands[0]

    lidar = ""
    if need_lidar or lidar_topic is not None:
        lidar = pick(lidar_topic, (PC2,), "point-cloud", ("velodyne", "lidar", "points"))
    image = pick(image_topic, (IMAGE, COMPRESSED), "image", _THERMAL_HINTS)
    return BagTopics(lidar, image, topics[image][0])


def open_bag(path: str | Path) -> Any:
    """An opened ``rosbags`` ``AnyReader`` over the bag (close it when done)."""
    return _open(Path(path))


def stamp_ns(msg: Any, recv_ns: int) -> int:
    """A message's ``header.stamp`` in ns, or ``recv_ns`` when the stamp is zero."""
    st = msg.header.stamp
    t = int(st.sec) * 1_000_000_000 + int(st.nanosec)
    return t if t else int(recv_ns)


def _stamp_ns(msg: Any, recv_ns: int, topic: str, warned: set[str]) -> int:
    st = msg.header.stamp
    t = int(st.sec) * 1_000_000_000 + int(st.nanosec)
    if t == 0:
        if topic not in warned:
            log.warning("%s: header stamps are zero; using the bag's receive times", topic)
            warned.add(topic)
        return int(recv_ns)
    return t


def pointcloud2_to_cloud(
    msg: Any, stamp_ns: int | None = None, source: str = "PointCloud2"
) -> PointCloud:
    """A deserialised ``sensor_msgs/PointCloud2`` → :class:`PointCloud` (NaN points dropped)."""
    end = ">" if msg.is_bigendian else "<"
    names, formats, offsets = [], [], []
    for f in msg.fields:
        if f.datatype not in _PF:
            raise ValueError(f"{source}: field '{f.name}' has unknown datatype {f.datatype}")
        kind = end + _PF[f.datatype]
        names.append(f.name)
        formats.append(kind if f.count <= 1 else (kind, int(f.count)))
        offsets.append(int(f.offset))
    for req in ("x", "y", "z"):
        if req not in names:
            raise ValueError(f"{source}: PointCloud2 has no '{req}' field (fields: {names})")
    dt = np.dtype(
        {"names": names, "formats": formats, "offsets": offsets, "itemsize": msg.point_step}
    )
    buf = np.asarray(msg.data, dtype=np.uint8)
    n = int(msg.width) * int(msg.height)
    need = int(msg.row_step) * int(msg.height)
    if buf.size < need or msg.row_step < msg.width * msg.point_step:
        raise ValueError(
            f"{source}: PointCloud2 data has {buf.size} bytes, header implies {need} "
            f"({msg.height}x{msg.width} points, row_step {msg.row_step})"
        )
    if msg.row_step != msg.width * msg.point_step:  # padded rows
        rows = buf[:need].reshape(msg.height, msg.row_step)[:, : msg.width * msg.point_step]
        buf = np.ascontiguousarray(rows)
    a = np.frombuffer(buf[: n * msg.point_step].tobytes(), dtype=dt, count=n)
    xyz = np.stack([a["x"], a["y"], a["z"]], axis=1).astype(np.float32)
    cloud = cloud_from_struct(a, xyz, stamp_ns)
    if len(cloud) == 0:
        raise ValueError(f"{source}: the point cloud is empty")
    return finite_cloud(cloud, source)


def image_msg_to_array(msg: Any, source: str = "Image") -> np.ndarray:
    """A ``sensor_msgs/Image`` → ``(H, W)`` uint8/uint16 or ``(H, W, 3)`` uint8 **RGB**."""
    enc = str(msg.encoding).lower()
    kinds = {
        "mono8": ("u1", 1),
        "8uc1": ("u1", 1),
        "mono16": ("u2", 1),
        "16uc1": ("u2", 1),
        "rgb8": ("u1", 3),
        "bgr8": ("u1", 3),
    }
    if enc not in kinds:
        raise ValueError(f"{source}: unsupported image encoding '{msg.encoding}' ({sorted(kinds)})")
    kind, ch = kinds[enc]
    itemsize = int(kind[1])
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    row = w * ch * itemsize
    buf = np.asarray(msg.data, dtype=np.uint8)
    if step < row or buf.size < step * h:
        raise ValueError(
            f"{source}: image data has {buf.size} bytes, {h}x{w} {enc} with step {step} needs "
            f"{step * h}"
        )
    rows = buf[: step * h].reshape(h, step)[:, :row]
    dt = np.dtype((">" if msg.is_bigendian else "<") + kind)
    img = np.frombuffer(np.ascontiguousarray(rows).tobytes(), dtype=dt).reshape(h, w, ch)
    img = img.astype(dt.newbyteorder("="))
    if enc == "bgr8":
        img = img[..., ::-1]
    return np.ascontiguousarray(img[..., 0] if ch == 1 else img)


def compressed_image_to_array(msg: Any, source: str = "CompressedImage") -> np.ndarray:
    """A ``sensor_msgs/CompressedImage`` (JPEG/PNG) → array as stored (grey, 16-bit PNG, RGB)."""
    import cv2

    buf = np.asarray(msg.data, dtype=np.uint8)
    img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED) if buf.size else None
    if img is None:
        raise ValueError(f"{source}: cannot decode compressed image (format '{msg.format}')")
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGB if img.shape[2] == 4 else cv2.COLOR_BGR2RGB)
    return img


def _iter_topic(path: Path, topic: str) -> Iterator[tuple[int, Any, str]]:
    reader = _open(path)
    try:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            raise ValueError(f"{path}: topic '{topic}' not in the bag")
        try:
            for conn, t_ns, raw in reader.messages(connections=conns):
                yield int(t_ns), reader.deserialize(raw, conn.msgtype), conn.msgtype
        except ValueError:
            raise
        except Exception as exc:  # truncated chunks surface as assorted rosbags/struct errors
            raise ValueError(f"{path}: reading '{topic}' failed (truncated bag?): {exc}") from exc
    finally:
        reader.close()


def iter_bag_clouds(path: str | Path, topic: str) -> Iterator[PointCloud]:
    """Point clouds of ``topic`` in bag order, stamped with their header time."""
    path = Path(path)
    warned: set[str] = set()
    for k, (t_ns, msg, _) in enumerate(_iter_topic(path, topic)):
        stamp = _stamp_ns(msg, t_ns, topic, warned)
        yield pointcloud2_to_cloud(msg, stamp, f"{path} {topic} message {k}")


def iter_bag_images(path: str | Path, topic: str) -> Iterator[tuple[int, np.ndarray]]:
    """``(t_ns, image)`` of ``topic`` in bag order (Image or CompressedImage)."""
    path = Path(path)
    warned: set[str] = set()
    for k, (t_ns, msg, msgtype) in enumerate(_iter_topic(path, topic)):
        src = f"{path} {topic} message {k}"
        img = (
            compressed_image_to_array(msg, src)
            if msgtype == COMPRESSED
            else image_msg_to_array(msg, src)
        )
        yield _stamp_ns(msg, t_ns, topic, warned), img


def _pc2_fields(cloud: PointCloud) -> tuple[list[tuple[str, int, int]], np.dtype]:
    """Velodyne-driver XYZIRT layout (packed: x y z intensity f4, ring u2, time f4)."""
    spec = [("x", 7, 0), ("y", 7, 4), ("z", 7, 8), ("intensity", 7, 12)]
    names = ["x", "y", "z", "intensity"]
    formats = ["<f4"] * 4
    off = 16
    if cloud.ring is not None:
        spec.append(("ring", 4, off))
        names.append("ring")
        formats.append("<u2")
        off += 2
    if cloud.time_s is not None:
        spec.append(("time", 7, off))
        names.append("time")
        formats.append("<f4")
        off += 4
    dt = np.dtype(
        {"names": names, "formats": formats, "offsets": [s[2] for s in spec], "itemsize": off}
    )
    return spec, dt


def write_bag(
    path: str | Path,
    clouds: list[PointCloud],
    images: list[tuple[int, np.ndarray]],
    *,
    ros_version: int = 1,
    storage: str = "sqlite3",
    lidar_topic: str = "/velodyne_points",
    image_topic: str = "/thermal/image_raw",
    frame_ids: tuple[str, str] = ("velodyne", "thermal"),
) -> Path:
    """Write clouds (PointCloud2, XYZIRT) and images (Image mono8/mono16/rgb8) into a bag.

    For exporting simulated or converted data to ROS tools and for end-to-end tests of the
    readers. ``ros_version`` 1 writes a ``.bag`` file, 2 a bag directory with ``storage``
    ``"sqlite3"`` or ``"mcap"``. Every cloud needs ``stamp_ns``; messages are written in time order.
    """
    from rosbags.typesys import Stores, get_typestore

    path = Path(path)
    ts = get_typestore(Stores.ROS1_NOETIC if ros_version == 1 else Stores.ROS2_HUMBLE)
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    PointField, Pc2, Img = T["sensor_msgs/msg/PointField"], T[PC2], T[IMAGE]

    def header(t_ns: int, frame: str, seq: int) -> Any:
        stamp = Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))
        if ros_version == 1:
            return Header(seq=seq, stamp=stamp, frame_id=frame)
        return Header(stamp=stamp, frame_id=frame)

    msgs: list[tuple[int, str, Any]] = []
    for k, c in enumerate(clouds):
        if c.stamp_ns is None:
            raise ValueError(f"write_bag {path}: cloud {k} has no stamp")
        spec, dt = _pc2_fields(c)
        a = np.zeros(len(c), dtype=dt)
        a["x"], a["y"], a["z"] = c.xyz[:, 0], c.xyz[:, 1], c.xyz[:, 2]
        a["intensity"] = 0.0 if c.intensity is None else c.intensity
        if c.ring is not None:
            a["ring"] = c.ring
        if c.time_s is not None:
            a["time"] = c.time_s
        fields = [PointField(name=n, offset=o, datatype=d, count=1) for n, d, o in spec]
        msg = Pc2(
            header=header(c.stamp_ns, frame_ids[0], k),
            height=1,
            width=len(c),
            fields=fields,
            is_bigendian=False,
            point_step=dt.itemsize,
            row_step=dt.itemsize * len(c),
            data=np.frombuffer(a.tobytes(), dtype=np.uint8),
            is_dense=True,
        )
        msgs.append((int(c.stamp_ns), "cloud", msg))
    for k, (t_ns, img) in enumerate(images):
        img = np.ascontiguousarray(img)
        enc = {(2, "uint8"): "mono8", (2, "uint16"): "mono16", (3, "uint8"): "rgb8"}.get(
            (img.ndim, img.dtype.name)
        )
        if enc is None:
            raise ValueError(f"write_bag {path}: image {k} {img.shape} {img.dtype} unsupported")
        msg = Img(
            header=header(t_ns, frame_ids[1], k),
            height=img.shape[0],
            width=img.shape[1],
            encoding=enc,
            is_bigendian=0,
            step=img.shape[1] * img.itemsize * (3 if img.ndim == 3 else 1),
            data=np.frombuffer(img.astype(img.dtype.newbyteorder("<")).tobytes(), dtype=np.uint8),
        )
        msgs.append((int(t_ns), "image", msg))
    msgs.sort(key=lambda m: m[0])
    if msgs and msgs[0][0] < 0:
        raise ValueError(
            f"write_bag {path}: negative timestamp {msgs[0][0]} ns (bags store unsigned)"
        )
    if ros_version == 1:
        from rosbags.rosbag1 import Writer as Writer1

        with Writer1(path) as w:
            conns = {}
            if clouds:
                conns["cloud"] = w.add_connection(lidar_topic, PC2, typestore=ts)
            if images:
                conns["image"] = w.add_connection(image_topic, IMAGE, typestore=ts)
            for t, kind, msg in msgs:
                w.write(conns[kind], t, ts.serialize_ros1(msg, conns[kind].msgtype))
    else:
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.rosbag2 import Writer as Writer2

        plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
        with Writer2(path, version=8, storage_plugin=plugin) as w2:
            conns = {}
            if clouds:
                conns["cloud"] = w2.add_connection(lidar_topic, PC2, typestore=ts)
            if images:
                conns["image"] = w2.add_connection(image_topic, IMAGE, typestore=ts)
            for t, kind, msg in msgs:
                w2.write(conns[kind], t, ts.serialize_cdr(msg, conns[kind].msgtype))
    return path
