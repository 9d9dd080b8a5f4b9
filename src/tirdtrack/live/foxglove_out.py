"""Foxglove output: an MCAP recording and/or a live WebSocket server, with Foxglove schemas.

Both sinks hang off one ``foxglove`` SDK context, so the file and the live view carry exactly the
same channels and messages (protobuf-encoded Foxglove schemas; the JSON summary with a JSON
schema). Channels:

| topic | schema | content |
|---|---|---|
| ``/thermal/image`` | ``foxglove.RawImage`` | the thermal frame, ``mono16`` counts or ``mono8`` |
| ``/thermal/calibration`` | ``foxglove.CameraCalibration`` | K, D (plumb_bob), P |
| ``/depth/image`` | ``foxglove.RawImage`` | ``32FC1`` metres, 0 = no return |
| ``/tirdtrack/annotations`` | ``foxglove.ImageAnnotations`` | box (line loop), score, range |
| ``/tirdtrack/target_pose`` | ``foxglove.PoseInFrame`` | target in ``base_link`` |
| ``/tirdtrack/target_cam`` | ``foxglove.PoseInFrame`` | target in ``thermal_optical`` |
| ``/tf`` | ``foxglove.FrameTransforms`` | ``base_link`` → ``thermal_optical`` (T_robot_cam) |
| ``/tirdtrack/target`` | JSON | box, score, range, bearing, both positions, latency |

Messages are logged with the frame's sensor time as log time. The server binds to 127.0.0.1 by
default (``host`` to change it) and serves only these channels; open it in Foxglove with
*Open connection → Foxglove WebSocket → ws://127.0.0.1:PORT*.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from .publish import FRAME_CAMERA, FRAME_ROBOT, FrameOutput, Publisher, StreamInfo

__all__ = ["TARGET_JSON_SCHEMA", "TOPICS", "FoxglovePublisher", "quaternion_xyzw"]

log = logging.getLogger(__name__)

TOPICS = {
    "image": "/thermal/image",
    "calibration": "/thermal/calibration",
    "depth": "/depth/image",
    "annotations": "/tirdtrack/annotations",
    "pose": "/tirdtrack/target_pose",
    "pose_cam": "/tirdtrack/target_cam",
    "tf": "/tf",
    "target": "/tirdtrack/target",
}

_NUM = {"type": ["number", "null"]}
TARGET_JSON_SCHEMA: dict[str, Any] = {
    "type": "object",
    "title": "tirdtrack.Target",
    "properties": {
        "index": {"type": "integer"},
        "t_ns": {"type": "integer"},
        "box_xywh": {"type": "array", "items": {"type": "number"}},
        "score": {"type": "number"},
        "range_m": _NUM,
        "bearing_rad": _NUM,
        "xyz_cam": {"type": "array", "items": _NUM},
        "xyz_robot": {"type": "array", "items": _NUM},
        "latency_ms": {"type": "number"},
        "tracked": {"type": "boolean"},
    },
}


def _stamp(t_ns: int) -> Any:
    from foxglove.messages import Timestamp

    return Timestamp(int(t_ns // 1_000_000_000), int(t_ns % 1_000_000_000))


def quaternion_xyzw(R: np.ndarray) -> tuple[float, float, float, float]:
    """Rotation matrix → unit quaternion ``(x, y, z, w)`` (Shepperd's method, w >= 0)."""
    m = np.asarray(R, dtype=np.float64)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = (m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s
    x, y, z, w = q
    if w < 0:
        x, y, z, w = -x, -y, -z, -w
    n = math.sqrt(x * x + y * y + z * z + w * w)
    return x / n, y / n, z / n, w / n


class FoxglovePublisher(Publisher):
    """Log every frame to an MCAP file and/or serve it live over Foxglove's WebSocket protocol.

    Args:
        mcap_path: the recording (written by the SDK; overwritten if it exists).
        serve: start a WebSocket server.
        host, port: the server's address (127.0.0.1; port 0 picks a free one, see ``port``).
    """

    name = "foxglove"

    def __init__(
        self,
        mcap_path: str | Path | None = None,
        serve: bool = False,
        host: str = "127.0.0.1",
        port: int = 8765,
    ) -> None:
        if mcap_path is None and not serve:
            raise ValueError("foxglove output: give an MCAP path or serve=True")
        self.mcap_path = Path(mcap_path) if mcap_path is not None else None
        self.serve, self.host, self.requested_port = serve, host, int(port)
        self.server: Any = None
        self.writer: Any = None
        self._closed = False

    @property
    def port(self) -> int | None:
        """The port the server listens on (after ``start``)."""
        return int(self.server.port) if self.server is not None else None

    def start(self, info: StreamInfo) -> None:
        import foxglove
        from foxglove import channels as fc

        super().start(info)
        self.ctx = foxglove.Context()
        ctx = self.ctx
        self.ch = {
            "image": fc.RawImageChannel(TOPICS["image"], context=ctx),
            "calibration": fc.CameraCalibrationChannel(TOPICS["calibration"], context=ctx),
            "depth": fc.RawImageChannel(TOPICS["depth"], context=ctx),
            "annotations": fc.ImageAnnotationsChannel(TOPICS["annotations"], context=ctx),
            "pose": fc.PoseInFrameChannel(TOPICS["pose"], context=ctx),
            "pose_cam": fc.PoseInFrameChannel(TOPICS["pose_cam"], context=ctx),
            "tf": fc.FrameTransformsChannel(TOPICS["tf"], context=ctx),
            "target": foxglove.Channel(
                TOPICS["target"], schema=TARGET_JSON_SCHEMA, message_encoding="json", context=ctx
            ),
        }
        if self.mcap_path is not None:
            self.mcap_path.parent.mkdir(parents=True, exist_ok=True)
            self.writer = foxglove.open_mcap(self.mcap_path, allow_overwrite=True, context=ctx)
        if self.serve:
            self.server = foxglove.start_server(
                name="tirdtrack follow", host=self.host, port=self.requested_port, context=ctx
            )
            log.info("Foxglove WebSocket server on ws://%s:%d", self.host, self.port)

    def publish(self, out: FrameOutput) -> None:
        from foxglove import messages as fm

        info, t = self.info, int(out.t_ns)
        stamp = _stamp(t)
        tir = np.ascontiguousarray(out.tir)
        enc = "mono16" if tir.dtype == np.uint16 else "mono8"
        self.ch["image"].log(
            fm.RawImage(
                timestamp=stamp,
                frame_id=FRAME_CAMERA,
                width=int(tir.shape[1]),
                height=int(tir.shape[0]),
                encoding=enc,
                step=int(tir.shape[1] * tir.itemsize),
                data=tir.astype(tir.dtype.newbyteorder("<"), copy=False).tobytes(),
            ),
            log_time=t,
        )
        cam = info.camera
        if cam is not None:
            K = cam.K
            self.ch["calibration"].log(
                fm.CameraCalibration(
                    timestamp=stamp,
                    frame_id=FRAME_CAMERA,
                    width=int(cam.width),
                    height=int(cam.height),
                    distortion_model="plumb_bob",
                    D=[float(v) for v in cam.dist],
                    K=[float(v) for v in K.ravel()],
                    R=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                    P=[float(v) for v in np.hstack([K, np.zeros((3, 1))]).ravel()],
                ),
                log_time=t,
            )
        if out.depth_m is not None:
            d = np.ascontiguousarray(out.depth_m, dtype="<f4")
            self.ch["depth"].log(
                fm.RawImage(
                    timestamp=stamp,
                    frame_id=FRAME_CAMERA,
                    width=int(d.shape[1]),
                    height=int(d.shape[0]),
                    encoding="32FC1",
                    step=int(d.shape[1] * 4),
                    data=d.tobytes(),
                ),
                log_time=t,
            )
        x, y, w, h = (float(v) for v in out.box_xywh)
        colour = fm.Color(r=0.1, g=0.9, b=0.2, a=1.0) if out.tracked else fm.Color(r=0.9, a=1.0)
        label = f"{out.score:.2f}"
        if math.isfinite(out.range_m):
            label += f"  {out.range_m:.2f} m  {math.degrees(out.bearing_rad):+.1f}°"
        self.ch["annotations"].log(
            fm.ImageAnnotations(
                points=[
                    fm.PointsAnnotation(
                        timestamp=stamp,
                        type=fm.PointsAnnotationType.LineLoop,
                        points=[
                            fm.Point2(x=x, y=y),
                            fm.Point2(x=x + w, y=y),
                            fm.Point2(x=x + w, y=y + h),
                            fm.Point2(x=x, y=y + h),
                        ],
                        outline_color=colour,
                        thickness=2.0,
                    )
                ],
                texts=[
                    fm.TextAnnotation(
                        timestamp=stamp,
                        position=fm.Point2(x=x, y=max(y - 2.0, 0.0)),
                        text=label,
                        font_size=12.0,
                        text_color=fm.Color(r=1.0, g=1.0, b=1.0, a=1.0),
                        background_color=fm.Color(r=0.0, g=0.0, b=0.0, a=0.6),
                    )
                ],
            ),
            log_time=t,
        )
        if np.all(np.isfinite(out.xyz_robot)):
            for key, frame, xyz in (
                ("pose", FRAME_ROBOT, out.xyz_robot),
                ("pose_cam", FRAME_CAMERA, out.xyz_cam),
            ):
                self.ch[key].log(
                    fm.PoseInFrame(
                        timestamp=stamp,
                        frame_id=frame,
                        pose=fm.Pose(
                            position=fm.Vector3(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2])),
                            orientation=fm.Quaternion(w=1.0),
                        ),
                    ),
                    log_time=t,
                )
        T = info.T_robot_cam
        qx, qy, qz, qw = quaternion_xyzw(T.R)
        self.ch["tf"].log(
            fm.FrameTransforms(
                transforms=[
                    fm.FrameTransform(
                        timestamp=stamp,
                        parent_frame_id=FRAME_ROBOT,
                        child_frame_id=FRAME_CAMERA,
                        translation=fm.Vector3(x=float(T.t[0]), y=float(T.t[1]), z=float(T.t[2])),
                        rotation=fm.Quaternion(x=qx, y=qy, z=qz, w=qw),
                    )
                ]
            ),
            log_time=t,
        )
        self.ch["target"].log(out.as_json(), log_time=t)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self.writer is not None:
            self.writer.close()
        if self.server is not None:
            self.server.stop()
