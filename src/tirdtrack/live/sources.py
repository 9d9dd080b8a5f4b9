"""Live frame sources for ``tirdtrack follow``: what arrives, when, and how it is decoded.

A source yields :class:`SourceItem` s in arrival order. Each carries its arrival time on the
source's own clock (``arrival_ns``: the bag's receive time, the sequence's frame time, the video's
frame time) and a ``load()`` that decodes it into a :class:`~tirdtrack.core.sequence.Frame`.
Nothing is decoded before ``load()``: the live loop skips the frames it has to drop without paying
for them, and times the decode of the ones it tracks.

* :class:`SequenceSource` — a sequence folder (any layout ``io.dataset`` reads), at its frame
  times (``meta.t_ns``, else ``index / fps``).
* :class:`BagSource` — a ROS 1 ``.bag``, a ROS 2 bag directory (sqlite3 or MCAP) or a bare
  ``.mcap`` file with ROS 2 (CDR) messages: the thermal ``Image`` / ``CompressedImage`` topic and
  a ``PointCloud2`` topic, replayed at the recorded receive times. Each frame's depth is the
  latest LiDAR sweep received before it, projected with the calibration by the converter's own
  ``cloud_to_depth`` (sparse: z-buffer, parallax filter); a live follower cannot wait for the next
  sweep the way the offline converter does (docs/tracking.md).
* :class:`VideoSource` — a video file (OpenCV), 8-bit AGC grey at the container's fps.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from tirdtrack.core.depth import MAX_STORABLE_RANGE_M
from tirdtrack.core.lidar import VLP16
from tirdtrack.core.sequence import Frame, SequenceMeta, TirEncoding
from tirdtrack.io.calibration import Calibration

__all__ = [
    "BagSource",
    "FrameSource",
    "SequenceSource",
    "SourceItem",
    "VideoSource",
    "open_source",
]

log = logging.getLogger(__name__)

VIDEO_SUFFIXES = (".mp4", ".avi", ".mkv", ".mov", ".webm", ".m4v")


@dataclass(frozen=True)
class SourceItem:
    """One thermal frame as it arrives: its index, times and a decoder."""

    index: int
    arrival_ns: int
    t_ns: int
    load: Callable[[], Frame]


@dataclass
class FrameSource:
    """Base of the sources: ``meta`` (camera, thermal encoding, fps), the first ground-truth
    box if the source has one, and :meth:`items`."""

    meta: SequenceMeta
    name: str
    init_box_xywh: np.ndarray | None = None
    description: dict[str, Any] = field(default_factory=dict)

    def items(self) -> Iterator[SourceItem]:  # pragma: no cover - abstract
        raise NotImplementedError


class SequenceSource(FrameSource):
    """A sequence folder played at its frame times; depth (if any) rides with each frame."""

    def __init__(self, path: str | Path, modalities: tuple[str, ...] = ("tir", "depth")) -> None:
        from tirdtrack.io.dataset import open_sequence

        self.seq = open_sequence(path)
        meta = self.seq.meta
        gt = self.seq.gt_xywh
        visible = np.flatnonzero(np.all(np.isfinite(gt), axis=1))
        box = np.asarray(gt[visible[0]], dtype=np.float64) if len(visible) else None
        super().__init__(meta, self.seq.name, box, {"source": str(path), "kind": "sequence"})
        self.first_visible = int(visible[0]) if len(visible) else 0
        self.wanted = tuple(m for m in modalities if self.seq.has(m))

    def items(self) -> Iterator[SourceItem]:
        fps = self.meta.fps if self.meta.fps > 0 else 25.0
        t = self.meta.t_ns
        for i in range(self.first_visible, len(self.seq)):
            t_ns = int(t[i]) if t else round(i * 1e9 / fps)
            yield SourceItem(i, t_ns, t_ns, lambda i=i: self.seq.frame(i, self.wanted))


class VideoSource(FrameSource):
    """A video file at its container frame rate, frames as 8-bit grey (AGC) thermal."""

    def __init__(self, path: str | Path, camera: Any = None) -> None:
        import cv2

        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"video not found: {self.path}")
        cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            raise ValueError(f"{self.path}: OpenCV cannot open this video")
        fps = float(cap.get(cv2.CAP_PROP_FPS)) or 25.0
        if not math.isfinite(fps) or fps <= 0 or fps > 1000:
            fps = 25.0
        width = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        height = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        count = max(int(cap.get(cv2.CAP_PROP_FRAME_COUNT)), 1)
        cap.release()
        meta = SequenceMeta(
            self.path.stem, count, width, height, fps, tir=TirEncoding(8, "agc"), camera=camera
        )
        super().__init__(meta, self.path.stem, None, {"source": str(path), "kind": "video"})

    def items(self) -> Iterator[SourceItem]:
        import cv2

        from tirdtrack.io.thermal import to_single_channel

        cap = cv2.VideoCapture(str(self.path))
        try:
            index = 0
            while True:
                # decoded as it arrives, as a camera driver does (a 256x192 frame: ~0.2 ms);
                # OpenCV can only decode the latest grabbed frame, and the loop looks one ahead
                ok, img = cap.read()
                if not ok:
                    break
                if img.ndim == 3:
                    img = img[..., ::-1]  # BGR → RGB before the grey check
                t_ns = round(index * 1e9 / self.meta.fps)
                frame = Frame(index, t_ns, tir=to_single_channel(img, f"{self.path} frame {index}"))
                yield SourceItem(index, t_ns, t_ns, lambda f=frame: f)
                index += 1
        finally:
            cap.release()


class _Sweep:
    """One received LiDAR sweep: decoded and projected once, when a tracked frame needs it."""

    def __init__(self, decode: Callable[[], Any], source: BagSource) -> None:
        self.decode = decode
        self.source = source
        self._depth: np.ndarray | None = None

    def depth(self) -> np.ndarray:
        if self._depth is None:
            from tirdtrack.convert.depth import cloud_to_depth
            from tirdtrack.io.bags import pointcloud2_to_cloud

            src = self.source
            assert src.calib is not None
            cloud = pointcloud2_to_cloud(self.decode(), None, f"{src.path} {src.lidar_topic}")
            self._depth = cloud_to_depth(
                cloud.xyz, src.calib.camera, src.calib.T_cam_lidar, src.depth_options
            ).depth_m
        return self._depth


class BagSource(FrameSource):
    """Thermal images + LiDAR sweeps from a ROS bag / MCAP file, replayed at receive time.

    Args:
        path: ``.bag``, a ROS 2 bag directory, its storage file, or a bare ``.mcap``.
        calib: camera + ``T_cam_lidar`` (``io.calibration``); without it frames carry no depth.
        image_topic, lidar_topic: default: detected by type and name (``io.bags``).
        tir: the thermal encoding (e.g. counts → °C for a radiometric camera); default from the
            image type (16-bit raw counts, 8-bit AGC).
        min_range_m, max_range_m, parallax_filter: the depth pipeline's (``convert.depth``).
    """

    def __init__(
        self,
        path: str | Path,
        calib: Calibration | None = None,
        image_topic: str | None = None,
        lidar_topic: str | None = None,
        tir: TirEncoding | None = None,
        min_range_m: float = VLP16.min_range_m,
        max_range_m: float = MAX_STORABLE_RANGE_M,
        parallax_filter: bool = True,
    ) -> None:
        from tirdtrack.io.bags import choose_topics

        self.path = Path(path)
        self.calib = calib
        self.reader = _McapReader(self.path) if _bare_mcap(self.path) else _RosbagsReader(self.path)
        topics = self.reader.topics()
        want_lidar = calib is not None
        chosen = choose_topics(
            topics, str(self.path), lidar_topic, image_topic, need_lidar=want_lidar
        )
        self.image_topic, self.image_type = chosen.image, chosen.image_type
        self.lidar_topic = chosen.lidar if want_lidar else None
        from tirdtrack.convert.depth import DepthOptions

        self.depth_options = DepthOptions(
            "sparse", min_range_m, max_range_m, parallax_filter=parallax_filter
        )
        # the first image tells the size and bit depth
        first = next(self.reader.messages([self.image_topic]), None)
        if first is None:
            raise ValueError(f"{self.path}: image topic '{self.image_topic}' has no messages")
        img = self._image(first[2], first[3])
        height, width = img.shape[:2]
        if calib is not None and (calib.camera.width, calib.camera.height) != (width, height):
            raise ValueError(
                f"{self.path}: {width}x{height} images on {self.image_topic}, the calibration's "
                f"camera is {calib.camera.width}x{calib.camera.height}"
            )
        bits = 16 if img.dtype == np.uint16 else 8
        enc = tir or TirEncoding(bits, "raw" if bits == 16 else "agc")
        n = int(topics[self.image_topic][1])
        meta = SequenceMeta(
            self.path.stem,
            max(n, 1),
            width,
            height,
            _rate_hz(self.reader, self.image_topic),
            tir=enc,
            camera=calib.camera if calib is not None else None,
            T_cam_lidar=calib.T_cam_lidar if calib is not None else None,
        )
        desc = {
            "source": str(path),
            "kind": "bag",
            "image_topic": self.image_topic,
            "lidar_topic": self.lidar_topic,
        }
        super().__init__(meta, self.path.stem, None, desc)

    def _image(self, msgtype: str, msg: Any) -> np.ndarray:
        from tirdtrack.io.bags import COMPRESSED, compressed_image_to_array, image_msg_to_array
        from tirdtrack.io.thermal import to_single_channel

        src = f"{self.path} {self.image_topic}"
        if msgtype == COMPRESSED:
            img = compressed_image_to_array(msg, src)
        else:
            img = image_msg_to_array(msg, src)
        return to_single_channel(img, src)

    def items(self) -> Iterator[SourceItem]:
        from tirdtrack.io.bags import stamp_ns

        topics = [self.image_topic] + ([self.lidar_topic] if self.lidar_topic else [])
        latest: _Sweep | None = None
        index = 0
        for topic, recv_ns, msgtype, decode in self.reader.lazy_messages(topics):
            if topic == self.lidar_topic:
                latest = _Sweep(decode, self)
                continue

            # the sweep bound here is the last one received *before* this image, even when the
            # loop reads ahead past later sweeps before it tracks this frame
            def load(
                i: int = index,
                decode: Callable[[], Any] = decode,
                recv: int = recv_ns,
                mt: str = msgtype,
                sweep: _Sweep | None = latest,
            ) -> Frame:
                msg = decode()
                img = self._image(mt, msg)
                depth = sweep.depth() if sweep is not None and self.calib is not None else None
                return Frame(i, stamp_ns(msg, recv), tir=img, depth_m=depth)

            yield SourceItem(index, recv_ns, recv_ns, load)
            index += 1


def _rate_hz(reader: Any, topic: str) -> float:
    times = [t for _, t, _, _ in _take(reader.lazy_messages([topic]), 50)]
    d = np.diff(np.asarray(times, dtype=np.int64))
    d = d[d > 0]
    return float(1e9 / np.median(d)) if d.size else 25.0


def _take(it: Iterator[Any], n: int) -> list[Any]:
    out = []
    for x in it:
        out.append(x)
        if len(out) >= n:
            break
    return out


def _bare_mcap(path: Path) -> bool:
    return (
        path.is_file() and path.suffix == ".mcap" and not (path.parent / "metadata.yaml").exists()
    )


class _RosbagsReader:
    """ROS 1 / ROS 2 bags through ``rosbags`` (``io.bags``)."""

    def __init__(self, path: Path) -> None:
        from tirdtrack.io.bags import list_topics

        self.path = path
        self._topics = list_topics(path)

    def topics(self) -> dict[str, tuple[str, int]]:
        return self._topics

    def lazy_messages(self, topics: list[str]) -> Iterator[tuple[str, int, str, Callable[[], Any]]]:
        from tirdtrack.io.bags import open_bag

        reader = open_bag(self.path)
        # decoders outlive the reader (the loop reads one item ahead; a test may read all):
        # they hold the bag's type store, not the reader
        ts = reader.typestore
        decode = ts.deserialize_cdr if reader.is2 else ts.deserialize_ros1
        try:
            conns = [c for c in reader.connections if c.topic in topics]
            for conn, t_ns, raw in reader.messages(connections=conns):
                yield (
                    conn.topic,
                    int(t_ns),
                    conn.msgtype,
                    lambda raw=raw, mt=conn.msgtype: decode(raw, mt),
                )
        finally:
            reader.close()

    def messages(self, topics: list[str]) -> Iterator[tuple[str, int, str, Any]]:
        for topic, t, mt, decode in self.lazy_messages(topics):
            yield topic, t, mt, decode()


class _McapReader:
    """A bare MCAP file of ROS 2 messages (``ros2msg`` schemas, CDR), through ``mcap``."""

    def __init__(self, path: Path) -> None:
        from mcap.reader import make_reader

        self.path = path
        try:
            with open(path, "rb") as f:
                summary = make_reader(f).get_summary()
        except Exception as exc:  # mcap raises its own error types for a bad file
            raise ValueError(f"{path}: cannot read MCAP: {exc}") from exc
        if summary is None:
            raise ValueError(f"{path}: MCAP file has no summary (truncated?)")
        self._schemas = summary.schemas
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        self._topics: dict[str, tuple[str, int]] = {}
        for cid, ch in summary.channels.items():
            schema = summary.schemas.get(ch.schema_id)
            if schema is None or schema.encoding != "ros2msg" or ch.message_encoding != "cdr":
                continue
            self._topics[ch.topic] = (schema.name, int(counts.get(cid, 0)))
        from rosbags.typesys import Stores, get_typestore

        self.typestore = get_typestore(Stores.ROS2_HUMBLE)
        self._register()

    def _register(self) -> None:
        from rosbags.typesys import get_types_from_msg

        for schema in self._schemas.values():
            if schema.encoding == "ros2msg" and schema.name not in self.typestore.types:
                try:
                    self.typestore.register(get_types_from_msg(schema.data.decode(), schema.name))
                except Exception as exc:  # rosbags' parser raises its own error types
                    log.warning("%s: cannot register schema %s: %s", self.path, schema.name, exc)

    def topics(self) -> dict[str, tuple[str, int]]:
        return self._topics

    def lazy_messages(self, topics: list[str]) -> Iterator[tuple[str, int, str, Callable[[], Any]]]:
        from mcap.reader import make_reader

        ts = self.typestore
        with open(self.path, "rb") as f:
            try:
                for schema, channel, message in make_reader(f).iter_messages(
                    topics=topics, log_time_order=True
                ):
                    name = schema.name if schema is not None else ""
                    yield (
                        channel.topic,
                        int(message.log_time),
                        name,
                        lambda d=message.data, n=name: ts.deserialize_cdr(d, n),
                    )
            except ValueError:
                raise
            except Exception as exc:  # truncated chunks surface as assorted mcap errors
                raise ValueError(f"{self.path}: reading MCAP failed (truncated?): {exc}") from exc

    def messages(self, topics: list[str]) -> Iterator[tuple[str, int, str, Any]]:
        for topic, t, mt, decode in self.lazy_messages(topics):
            yield topic, t, mt, decode()


def open_source(
    path: str | Path,
    calib: Calibration | None = None,
    image_topic: str | None = None,
    lidar_topic: str | None = None,
    tir: TirEncoding | None = None,
) -> FrameSource:
    """The source ``path`` is: a video file, a bag / MCAP, or a sequence folder.

    Raises:
        FileNotFoundError: nothing at ``path``.
        ValueError: an unreadable or unsupported input (the message names it).
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"follow source not found: {p}")
    if p.is_file() and p.suffix.lower() in VIDEO_SUFFIXES:
        src: FrameSource = VideoSource(p, calib.camera if calib is not None else None)
    elif (p.is_file() and p.suffix in (".bag", ".mcap", ".db3")) or (p / "metadata.yaml").is_file():
        src = BagSource(p, calib, image_topic, lidar_topic, tir)
    elif p.is_dir():
        src = SequenceSource(p)
        if tir is not None:
            src.meta = replace(src.meta, tir=tir)
        if calib is not None:
            src.meta = replace(src.meta, camera=calib.camera, T_cam_lidar=calib.T_cam_lidar)
    else:
        raise ValueError(
            f"{p}: not a video ({', '.join(VIDEO_SUFFIXES)}), bag (.bag, ROS 2 bag folder, .mcap) "
            "or sequence folder"
        )
    return src
