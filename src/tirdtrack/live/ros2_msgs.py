"""ROS 2 messages of a tracked frame (CDR through ``rosbags``), shared by the bag writer and the
Zenoh link.

Standard types wherever one fits, so every ROS 2 tool reads them without our code:

| topic | type | content |
|---|---|---|
| ``/thermal/image_raw`` | ``sensor_msgs/msg/Image`` | ``mono16`` counts or ``mono8`` |
| ``/thermal/camera_info`` | ``sensor_msgs/msg/CameraInfo`` | K, D (plumb_bob), R, P |
| ``/depth/image`` | ``sensor_msgs/msg/Image`` | ``32FC1`` metres (REP 118), 0 = no return |
| ``/tirdtrack/detection`` | ``vision_msgs/msg/Detection2D`` | box (centre + size) and score |
| ``/tirdtrack/target_point`` | ``geometry_msgs/msg/PointStamped`` | target, ``thermal_optical`` |
| ``/tirdtrack/target_pose`` | ``geometry_msgs/msg/PoseStamped`` | target, ``base_link`` |
| ``/tirdtrack/target`` | ``tirdtrack_msgs/msg/Target`` | all of it, with range and bearing |
| ``/tf_static`` | ``tf2_msgs/msg/TFMessage`` | ``base_link`` → ``thermal_optical`` |

``vision_msgs`` (ROS 2 Humble, 4.x layout) and ``tirdtrack_msgs/Target`` are not in rosbags'
built-in store; their definitions are registered here, and bags carry them, so Foxglove and
``ros2 bag`` decode them. Frames without range publish no point / pose (the detection still goes
out, with the tracker's score).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .foxglove_out import quaternion_xyzw
from .publish import FRAME_CAMERA, FRAME_ROBOT, FrameOutput, StreamInfo

__all__ = ["ROS2_TOPICS", "TARGET_MSG", "frame_messages", "static_messages", "typestore"]

#: Humble's vision_msgs (4.x): the message definitions, as ``.msg`` text
VISION_MSGS = {
    "vision_msgs/msg/Point2D": "float64 x\nfloat64 y\n",
    "vision_msgs/msg/Pose2D": "vision_msgs/Point2D position\nfloat64 theta\n",
    "vision_msgs/msg/BoundingBox2D": "vision_msgs/Pose2D center\nfloat64 size_x\nfloat64 size_y\n",
    "vision_msgs/msg/ObjectHypothesis": "string class_id\nfloat64 score\n",
    "vision_msgs/msg/ObjectHypothesisWithPose": (
        "vision_msgs/ObjectHypothesis hypothesis\ngeometry_msgs/PoseWithCovariance pose\n"
    ),
    "vision_msgs/msg/Detection2D": (
        "std_msgs/Header header\nvision_msgs/ObjectHypothesisWithPose[] results\n"
        "vision_msgs/BoundingBox2D bbox\nstring id\n"
    ),
}
TARGET_MSG = "tirdtrack_msgs/msg/Target"
TARGET_DEF = """# One tracked frame of tirdtrack follow.
std_msgs/Header header
bool tracked
float32 score
# x, y, w, h in pixels of the thermal image (top-left origin)
float64[4] box_xywh
# metres from the camera to the target's body centre; NaN without depth
float64 range_m
# atan2(x, z) in the camera frame, positive to the right; NaN without depth
float64 bearing_rad
# target position in the camera optical frame and in the robot base frame (m)
geometry_msgs/Point position_cam
geometry_msgs/Point position_robot
float64 latency_ms
"""

ROS2_TOPICS = {
    "image": ("/thermal/image_raw", "sensor_msgs/msg/Image"),
    "camera_info": ("/thermal/camera_info", "sensor_msgs/msg/CameraInfo"),
    "depth": ("/depth/image", "sensor_msgs/msg/Image"),
    "detection": ("/tirdtrack/detection", "vision_msgs/msg/Detection2D"),
    "point": ("/tirdtrack/target_point", "geometry_msgs/msg/PointStamped"),
    "pose": ("/tirdtrack/target_pose", "geometry_msgs/msg/PoseStamped"),
    "target": ("/tirdtrack/target", TARGET_MSG),
    "tf_static": ("/tf_static", "tf2_msgs/msg/TFMessage"),
}

_STORE: Any = None


def typestore() -> Any:
    """rosbags' ROS 2 Humble store with vision_msgs and ``tirdtrack_msgs/Target`` added."""
    global _STORE
    if _STORE is None:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        ts = get_typestore(Stores.ROS2_HUMBLE)
        types: dict[str, Any] = {}
        for name, text in {**VISION_MSGS, TARGET_MSG: TARGET_DEF}.items():
            types.update(get_types_from_msg(text, name))
        ts.register(types)
        _STORE = ts
    return _STORE


def _header(ts: Any, t_ns: int, frame: str) -> Any:
    T = ts.types
    stamp = T["builtin_interfaces/msg/Time"](
        sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000)
    )
    return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)


def _image(ts: Any, t_ns: int, img: np.ndarray, encoding: str) -> Any:
    a = np.ascontiguousarray(img)
    a = a.astype(a.dtype.newbyteorder("<"), copy=False)
    return ts.types["sensor_msgs/msg/Image"](
        header=_header(ts, t_ns, FRAME_CAMERA),
        height=int(a.shape[0]),
        width=int(a.shape[1]),
        encoding=encoding,
        is_bigendian=0,
        step=int(a.shape[1] * a.itemsize),
        data=np.frombuffer(a.tobytes(), dtype=np.uint8),
    )


def static_messages(info: StreamInfo, t_ns: int) -> dict[str, Any]:
    """Messages sent once: the camera-to-robot transform."""
    ts = typestore()
    T = ts.types
    qx, qy, qz, qw = quaternion_xyzw(info.T_robot_cam.R)
    tx, ty, tz = (float(v) for v in info.T_robot_cam.t)
    tf = T["geometry_msgs/msg/TransformStamped"](
        header=_header(ts, t_ns, FRAME_ROBOT),
        child_frame_id=FRAME_CAMERA,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=tx, y=ty, z=tz),
            rotation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        ),
    )
    return {"tf_static": T["tf2_msgs/msg/TFMessage"](transforms=[tf])}


def frame_messages(info: StreamInfo, out: FrameOutput) -> dict[str, Any]:
    """The per-frame messages, keyed as :data:`ROS2_TOPICS` (absent keys: nothing to send)."""
    ts = typestore()
    T = ts.types
    t = int(out.t_ns)
    tir = np.asarray(out.tir)
    msgs: dict[str, Any] = {
        "image": _image(ts, t, tir, "mono16" if tir.dtype == np.uint16 else "mono8")
    }
    cam = info.camera
    if cam is not None:
        K = cam.K
        msgs["camera_info"] = T["sensor_msgs/msg/CameraInfo"](
            header=_header(ts, t, FRAME_CAMERA),
            height=int(cam.height),
            width=int(cam.width),
            distortion_model="plumb_bob",
            d=np.asarray(cam.dist, dtype=np.float64),
            k=K.ravel().astype(np.float64),
            r=np.eye(3).ravel(),
            p=np.hstack([K, np.zeros((3, 1))]).ravel().astype(np.float64),
            binning_x=0,
            binning_y=0,
            roi=T["sensor_msgs/msg/RegionOfInterest"](
                x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
            ),
        )
    if out.depth_m is not None:
        msgs["depth"] = _image(ts, t, np.asarray(out.depth_m, dtype=np.float32), "32FC1")
    x, y, w, h = (float(v) for v in out.box_xywh)
    zero_pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
    )
    hyp = T["vision_msgs/msg/ObjectHypothesisWithPose"](
        hypothesis=T["vision_msgs/msg/ObjectHypothesis"](class_id="person", score=float(out.score)),
        pose=T["geometry_msgs/msg/PoseWithCovariance"](
            pose=zero_pose, covariance=np.zeros(36, dtype=np.float64)
        ),
    )
    msgs["detection"] = T["vision_msgs/msg/Detection2D"](
        header=_header(ts, t, FRAME_CAMERA),
        results=[hyp],
        bbox=T["vision_msgs/msg/BoundingBox2D"](
            center=T["vision_msgs/msg/Pose2D"](
                position=T["vision_msgs/msg/Point2D"](x=x + w / 2, y=y + h / 2), theta=0.0
            ),
            size_x=w,
            size_y=h,
        ),
        id="target",
    )

    def point(xyz: np.ndarray) -> Any:
        return T["geometry_msgs/msg/Point"](x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))

    if np.all(np.isfinite(out.xyz_cam)):
        msgs["point"] = T["geometry_msgs/msg/PointStamped"](
            header=_header(ts, t, FRAME_CAMERA), point=point(out.xyz_cam)
        )
        msgs["pose"] = T["geometry_msgs/msg/PoseStamped"](
            header=_header(ts, t, FRAME_ROBOT),
            pose=T["geometry_msgs/msg/Pose"](
                position=point(out.xyz_robot),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            ),
        )
    msgs["target"] = T[TARGET_MSG](
        header=_header(ts, t, FRAME_CAMERA),
        tracked=bool(out.tracked),
        score=float(out.score),
        box_xywh=np.asarray(out.box_xywh, dtype=np.float64),
        range_m=float(out.range_m) if math.isfinite(out.range_m) else math.nan,
        bearing_rad=float(out.bearing_rad) if math.isfinite(out.bearing_rad) else math.nan,
        position_cam=point(out.xyz_cam),
        position_robot=point(out.xyz_robot),
        latency_ms=float(out.latency_ms),
    )
    return msgs


def serialize(key: str, msg: Any) -> bytes:
    """CDR bytes (with the encapsulation header) of a message of :data:`ROS2_TOPICS` ``key``."""
    return bytes(typestore().serialize_cdr(msg, ROS2_TOPICS[key][1]))
