"""A ROS 2 bag of the live output, written with ``rosbags`` (MCAP or sqlite3 storage).

The topics and types of :mod:`.ros2_msgs`. The bag directory is written under a temporary name
and renamed when it is closed, so an interrupted run never leaves a half bag under the real name
(the messages written until then are kept in the temporary folder). ``ros2 bag play``, Foxglove
and rosbags read it.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

from .publish import FrameOutput, Publisher, StreamInfo
from .ros2_msgs import ROS2_TOPICS, frame_messages, static_messages, typestore

__all__ = ["Ros2BagPublisher"]


class Ros2BagPublisher(Publisher):
    """Write every frame's messages into a ROS 2 bag at ``path`` (a directory)."""

    name = "ros2-bag"

    def __init__(self, path: str | Path, storage: str = "mcap", overwrite: bool = False) -> None:
        self.path = Path(path)
        if storage not in ("mcap", "sqlite3"):
            raise ValueError(f"ROS 2 bag storage must be mcap or sqlite3, got {storage!r}")
        if self.path.exists() and not overwrite:
            raise ValueError(f"{self.path}: exists; remove it or pass overwrite")
        self.storage = storage
        self.overwrite = overwrite
        self.writer: Any = None
        self.tmp = self.path.with_name(f".{self.path.name}.tmp-{os.getpid()}")
        self._conns: dict[str, Any] = {}
        self._static_sent = False

    def start(self, info: StreamInfo) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        super().start(info)
        if self.tmp.exists():
            shutil.rmtree(self.tmp)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[self.storage]
        self.writer = Writer(self.tmp, version=8, storage_plugin=plugin)
        self.writer.open()
        ts = typestore()
        for key, (topic, msgtype) in ROS2_TOPICS.items():
            self._conns[key] = self.writer.add_connection(topic, msgtype, typestore=ts)

    def _write(self, key: str, t_ns: int, msg: Any) -> None:
        ts = typestore()
        self.writer.write(self._conns[key], t_ns, ts.serialize_cdr(msg, ROS2_TOPICS[key][1]))

    def publish(self, out: FrameOutput) -> None:
        t = int(out.t_ns)
        if not self._static_sent:
            for key, msg in static_messages(self.info, t).items():
                self._write(key, t, msg)
            self._static_sent = True
        for key, msg in frame_messages(self.info, out).items():
            self._write(key, t, msg)

    def close(self) -> None:
        if self.writer is None:
            return
        self.writer.close()
        self.writer = None
        if self.path.exists() and self.overwrite:
            shutil.rmtree(self.path)
        os.replace(self.tmp, self.path)
