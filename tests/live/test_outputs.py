"""Every output read back with the library its tools use: MCAP (mcap + protobuf), the Foxglove
WebSocket protocol (a real client on loopback), ROS 2 bags (rosbags), Zenoh (a subscriber)."""

from __future__ import annotations

import json
import socket
import struct
import time
from pathlib import Path

import numpy as np
import pytest

from tirdtrack.live.loop import follow
from tirdtrack.live.publish import FrameOutput, Publisher
from tirdtrack.live.sources import SequenceSource
from tirdtrack.track.baselines import IdentityTracker


class Keep(Publisher):
    name = "keep"

    def __init__(self) -> None:
        self.outs: list[FrameOutput] = []

    def publish(self, out: FrameOutput) -> None:
        self.outs.append(out)


def _run(sim_crossing: Path, *pubs: Publisher, frames: int = 4) -> list[FrameOutput]:
    keep = Keep()
    follow(
        SequenceSource(sim_crossing), IdentityTracker(), [*pubs, keep], rate=0, max_frames=frames
    )
    return keep.outs


def _protobuf_class(schema):
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    for fd in fds.file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def test_mcap_recording_reads_back_with_foxglove_schemas(sim_crossing: Path, tmp_path: Path):
    from mcap.reader import make_reader

    from tirdtrack.live.foxglove_out import FoxglovePublisher

    path = tmp_path / "run.mcap"
    outs = _run(sim_crossing, FoxglovePublisher(path))
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {ch.topic: summary.schemas[ch.schema_id] for ch in summary.channels.values()}
        assert schemas["/thermal/image"].name == "foxglove.RawImage"
        assert schemas["/tirdtrack/annotations"].name == "foxglove.ImageAnnotations"
        assert schemas["/tirdtrack/target_pose"].name == "foxglove.PoseInFrame"
        assert schemas["/depth/image"].name == "foxglove.RawImage"
        assert schemas["/tirdtrack/target"].encoding == "jsonschema"
        got: dict[str, list] = {}
        for schema, channel, message in reader.iter_messages():
            if schema.encoding == "protobuf":
                msg = _protobuf_class(schema).FromString(message.data)
            else:
                msg = json.loads(message.data)
            got.setdefault(channel.topic, []).append((message.log_time, msg))
    assert len(got["/thermal/image"]) == len(outs) == 4
    k = 2
    log_time, img = got["/thermal/image"][k]
    assert log_time == outs[k].t_ns and img.encoding == "mono16"
    tir = np.frombuffer(img.data, "<u2").reshape(img.height, img.width)
    np.testing.assert_array_equal(tir, outs[k].tir)
    depth = got["/depth/image"][k][1]
    d = np.frombuffer(depth.data, "<f4").reshape(depth.height, depth.width)
    np.testing.assert_array_equal(d, outs[k].depth_m)
    ann = got["/tirdtrack/annotations"][k][1]
    x, y, w, h = outs[k].box_xywh
    corners = [(p.x, p.y) for p in ann.points[0].points]
    np.testing.assert_allclose(corners, [(x, y), (x + w, y), (x + w, y + h), (x, y + h)])
    pose = got["/tirdtrack/target_pose"][k][1]
    assert pose.frame_id == "base_link"
    np.testing.assert_allclose(
        [pose.pose.position.x, pose.pose.position.y, pose.pose.position.z], outs[k].xyz_robot
    )
    target = got["/tirdtrack/target"][k][1]
    assert target["range_m"] == pytest.approx(outs[k].range_m)
    cal = got["/thermal/calibration"][0][1]
    assert cal.width == 256 and cal.K[0] > 0
    tf = got["/tf"][0][1].transforms[0]
    assert (tf.parent_frame_id, tf.child_frame_id) == ("base_link", "thermal_optical")


def test_foxglove_websocket_server_serves_the_frames_to_a_client(sim_crossing: Path) -> None:
    from websockets.sync.client import connect

    from tirdtrack.live.foxglove_out import FoxglovePublisher
    from tirdtrack.live.publish import StreamInfo
    from tirdtrack.live.sources import SequenceSource as Src

    src = Src(sim_crossing)
    outs = _run(sim_crossing, frames=3)  # the frames to serve, computed without a server
    pub = FoxglovePublisher(serve=True, port=0)
    from tirdtrack.live.pose import robot_from_camera

    T, _ = robot_from_camera(src.meta)
    pub.start(StreamInfo(256, 192, src.meta.camera, T, "crossing", "identity"))
    try:
        assert pub.port and pub.server is not None
        url = f"ws://127.0.0.1:{pub.port}"
        with connect(url, subprotocols=["foxglove.sdk.v1"], open_timeout=10) as ws:
            channels: dict[str, int] = {}
            deadline = time.monotonic() + 10
            while "/tirdtrack/target" not in channels and time.monotonic() < deadline:
                msg = json.loads(ws.recv(timeout=5))
                if msg["op"] == "advertise":
                    channels.update({c["topic"]: c["id"] for c in msg["channels"]})
            assert {"/thermal/image", "/tirdtrack/annotations", "/tirdtrack/target"} <= set(
                channels
            )
            ws.send(
                json.dumps(
                    {
                        "op": "subscribe",
                        "subscriptions": [{"id": 7, "channelId": channels["/tirdtrack/target"]}],
                    }
                )
            )
            time.sleep(0.3)  # the server registers the subscription before data is logged
            for out in outs:
                pub.publish(out)
            got = []
            while len(got) < len(outs):
                data = ws.recv(timeout=5)
                if isinstance(data, bytes) and data[0] == 0x01:  # messageData
                    sub_id, log_time = struct.unpack_from("<IQ", data, 1)
                    assert sub_id == 7
                    got.append((log_time, json.loads(data[13:])))
    finally:
        pub.close()
    assert [t for t, _ in got] == [o.t_ns for o in outs]
    np.testing.assert_allclose([g["box_xywh"] for _, g in got], [o.box_xywh for o in outs])


def test_ros2_bag_reads_back_with_rosbags(sim_crossing: Path, tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader

    from tirdtrack.live.ros2_msgs import typestore
    from tirdtrack.live.ros2_out import Ros2BagPublisher

    path = tmp_path / "out_bag"
    outs = _run(sim_crossing, Ros2BagPublisher(path))
    assert (path / "metadata.yaml").is_file() and not list(tmp_path.glob(".out_bag.tmp-*"))
    with AnyReader([path], default_typestore=typestore()) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        assert topics["/tirdtrack/detection"] == "vision_msgs/msg/Detection2D"
        assert topics["/tirdtrack/target_pose"] == "geometry_msgs/msg/PoseStamped"
        got: dict[str, list] = {}
        for conn, t_ns, raw in reader.messages():
            got.setdefault(conn.topic, []).append((t_ns, reader.deserialize(raw, conn.msgtype)))
    assert len(got["/thermal/image_raw"]) == 4 and len(got["/tf_static"]) == 1
    k = 1
    img = got["/thermal/image_raw"][k][1]
    assert img.encoding == "mono16"
    np.testing.assert_array_equal(
        np.frombuffer(img.data.tobytes(), "<u2").reshape(img.height, img.width), outs[k].tir
    )
    det = got["/tirdtrack/detection"][k][1]
    x, _, w, _ = outs[k].box_xywh
    assert (det.bbox.center.position.x, det.bbox.size_x) == pytest.approx((x + w / 2, w))
    assert det.results[0].hypothesis.score == pytest.approx(outs[k].score)
    target = got["/tirdtrack/target"][k][1]
    assert target.range_m == pytest.approx(outs[k].range_m)
    assert target.position_robot.x == pytest.approx(outs[k].xyz_robot[0])
    pose = got["/tirdtrack/target_pose"][k][1]
    assert pose.header.frame_id == "base_link"
    assert pose.header.stamp.sec * 10**9 + pose.header.stamp.nanosec == outs[k].t_ns
    depth = got["/depth/image"][k][1]
    assert depth.encoding == "32FC1"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_zenoh_link_carries_cdr_ros2_messages_on_loopback(sim_crossing: Path) -> None:
    zenoh = pytest.importorskip("zenoh")
    from tirdtrack.live.pose import robot_from_camera
    from tirdtrack.live.publish import StreamInfo
    from tirdtrack.live.ros2_msgs import typestore
    from tirdtrack.live.zenoh_out import ZenohPublisher, zenoh_key

    src = SequenceSource(sim_crossing)
    outs = _run(sim_crossing, frames=3)
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    pub = ZenohPublisher(connect=[], listen=[endpoint])
    T, _ = robot_from_camera(src.meta)
    pub.start(StreamInfo(256, 192, src.meta.camera, T, "crossing", "identity"))
    cfg = zenoh.Config()
    cfg.insert_json5("mode", '"peer"')
    cfg.insert_json5("connect/endpoints", json.dumps([endpoint]))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    got: list = []
    sub_session = zenoh.open(cfg)
    try:
        key = zenoh_key(0, "/tirdtrack/target_pose", "geometry_msgs/msg/PoseStamped")
        assert key.startswith(
            "0/tirdtrack/target_pose/geometry_msgs::msg::dds_::PoseStamped_/RIHS01_"
        )
        sub = sub_session.declare_subscriber(
            key, lambda s: got.append((bytes(s.payload.to_bytes()), bytes(s.attachment.to_bytes())))
        )
        deadline = time.monotonic() + 10
        while len(got) < len(outs) and time.monotonic() < deadline:
            for out in outs:
                pub.publish(out)
            time.sleep(0.2)
        sub.undeclare()
    finally:
        sub_session.close()
        pub.close()
    assert got, "no sample arrived over the loopback link"
    payload, attachment = got[0]
    msg = typestore().deserialize_cdr(payload, "geometry_msgs/msg/PoseStamped")
    stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
    out = next(o for o in outs if o.t_ns == stamp)
    np.testing.assert_allclose(
        [msg.pose.position.x, msg.pose.position.y, msg.pose.position.z], out.xyz_robot
    )
    seq, _, gid = struct.unpack("<qq16s", attachment)
    assert seq >= 1 and len(gid) == 16
