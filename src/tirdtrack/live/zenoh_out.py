"""A live ROS 2 link without a ROS installation: the messages of :mod:`.ros2_msgs` over Zenoh,
laid out as ``rmw_zenoh`` (the Zenoh RMW of ROS 2 Jazzy and later) lays out its topics.

Each topic is published on the key expression
``<domain_id>/<topic without the leading slash>/<DDS type name>/<type hash>``, e.g.
``0/tirdtrack/target_pose/geometry_msgs::msg::dds_::PoseStamped_/RIHS01_…`` (the RIHS01 hash from
rosbags), with the CDR-encoded message (encapsulation header included) as payload and
rmw_zenoh's attachment: int64 sequence number, int64 source timestamp (ns) and a 16-byte
publisher GID, little-endian, in zenoh-ext's serialisation. By default the session connects, as
an rmw_zenoh node does, to a Zenoh router at ``tcp/127.0.0.1:7447`` (``rmw_zenohd``); ``listen``
endpoints let a subscriber connect directly instead (the tests do, on loopback). Multicast
scouting is off: nothing is announced beyond the configured endpoints.

Not done: the liveliness tokens rmw_zenoh uses for its graph (``ros2 topic list``); subscribers
match on the key expression and receive the data without them. This layout follows the
rmw_zenoh design document and has been checked here with a Zenoh subscriber only, not against a
ROS 2 installation.
"""

from __future__ import annotations

import logging
import os
import struct
import time
from collections.abc import Sequence
from typing import Any

from .publish import FrameOutput, Publisher, StreamInfo
from .ros2_msgs import ROS2_TOPICS, frame_messages, serialize, static_messages, typestore

__all__ = ["ZenohPublisher", "dds_type_name", "zenoh_key"]

log = logging.getLogger(__name__)


def dds_type_name(msgtype: str) -> str:
    """``geometry_msgs/msg/PoseStamped`` → ``geometry_msgs::msg::dds_::PoseStamped_``."""
    pkg, kind, name = msgtype.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def zenoh_key(domain_id: int, topic: str, msgtype: str) -> str:
    """rmw_zenoh's key expression of a topic (see the module text)."""
    digest = typestore().hash_rihs01(msgtype)
    return f"{int(domain_id)}/{topic.strip('/')}/{dds_type_name(msgtype)}/{digest}"


class ZenohPublisher(Publisher):
    """Publish every frame's ROS 2 messages over Zenoh.

    Args:
        connect: endpoints to connect to (default ``["tcp/127.0.0.1:7447"]``, an rmw_zenoh
            router on this machine) — pass ``[]`` with ``listen`` to accept peers instead.
        listen: endpoints to listen on (e.g. ``["tcp/127.0.0.1:7448"]``); default none.
        domain_id: the ROS domain (``ROS_DOMAIN_ID``).
    """

    name = "zenoh"

    def __init__(
        self,
        connect: Sequence[str] | None = None,
        listen: Sequence[str] = (),
        domain_id: int = 0,
    ) -> None:
        self.connect = list(connect) if connect is not None else ["tcp/127.0.0.1:7447"]
        self.listen = list(listen)
        self.domain_id = int(domain_id)
        self.session: Any = None
        self.publishers: dict[str, Any] = {}
        self.keys = {k: zenoh_key(domain_id, t, m) for k, (t, m) in ROS2_TOPICS.items()}
        self._seq = 0
        # a GID per process, as a ROS publisher has one
        self._gid = os.urandom(16)
        self._static: dict[str, Any] = {}

    def start(self, info: StreamInfo) -> None:
        import json

        import zenoh

        super().start(info)
        cfg = zenoh.Config()
        cfg.insert_json5("mode", json.dumps("peer"))
        cfg.insert_json5("connect/endpoints", json.dumps(self.connect))
        cfg.insert_json5("listen/endpoints", json.dumps(self.listen))
        cfg.insert_json5("scouting/multicast/enabled", "false")
        try:
            self.session = zenoh.open(cfg)
        except zenoh.ZError as exc:
            msg = f"zenoh: cannot open a session ({self.connect} {self.listen}): {exc}"
            raise ValueError(msg) from exc
        for key, expr in self.keys.items():
            self.publishers[key] = self.session.declare_publisher(expr)

    def _attachment(self, t_ns: int) -> bytes:
        self._seq += 1
        return struct.pack("<qq16s", self._seq, int(t_ns), self._gid)

    def publish(self, out: FrameOutput) -> None:
        t = time.time_ns()
        msgs = frame_messages(self.info, out)
        # /tf_static is latched in ROS: a late subscriber would miss a one-off message, so it
        # goes out with every frame here
        msgs.update(static_messages(self.info, int(out.t_ns)))
        for key, msg in msgs.items():
            self.publishers[key].put(serialize(key, msg), attachment=self._attachment(t))

    def close(self) -> None:
        if self.session is None:
            return
        for pub in self.publishers.values():
            pub.undeclare()
        self.session.close()
        self.session = None
