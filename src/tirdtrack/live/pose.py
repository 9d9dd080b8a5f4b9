"""Where the target is in 3D: camera frame from the box and its range, robot frame by
``T_robot_cam``.

The tracker reports ``range_m`` (Euclidean, camera centre to the body centre) and the box; the
camera-frame point is the box centre's (undistorted) ray scaled to that range, which is exactly
the point ``track.localize`` found (it puts the target on that ray). ``T_robot_cam`` maps camera
coordinates (x right, y down, z forward) to the robot's base frame (REP 103: x forward, y left,
z up). Where it comes from, first found wins: the ``--T-robot-cam`` option, ``meta.extra
["T_robot_cam"]``, the simulator's rig (``provenance["rig"]``: camera height and pitch), else the
bare optical-to-body rotation at the origin (a warning says so).
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.sequence import SequenceMeta
from tirdtrack.core.transforms import RigidTransform, rot_x, rot_y, rot_z

__all__ = [
    "OPTICAL_TO_BODY",
    "parse_transform",
    "robot_from_camera",
    "target_xyz_cam",
]

log = logging.getLogger(__name__)

#: camera optical axes (x right, y down, z forward) in a REP 103 body frame (x fwd, y left, z up)
OPTICAL_TO_BODY = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def target_xyz_cam(box_xywh: np.ndarray, range_m: float, camera: PinholeCamera) -> np.ndarray:
    """``(3,)`` camera-frame point at ``range_m`` on the box centre's ray; NaN without range."""
    if not math.isfinite(range_m):
        return np.full(3, np.nan)
    x, y, w, h = (float(v) for v in box_xywh)
    # the OpenCV pixel-centre convention localize uses: the centre of pixel i is u = i
    ray = camera.unproject(np.array([[x + 0.5 * w - 0.5, y + 0.5 * h - 0.5]]), np.array([1.0]))[0]
    return ray / np.linalg.norm(ray) * float(range_m)


def parse_transform(text: str) -> RigidTransform:
    """``T_robot_cam`` from ``x,y,z,roll,pitch,yaw`` (m, degrees; the camera's body axes, REP 103
    order ``R = Rz(yaw) Ry(pitch) Rx(roll)``, then the optical rotation) or a JSON/YAML file with
    ``R`` (3×3) and ``t`` (3).

    Raises:
        ValueError: neither six numbers nor a readable file with R and t.
    """
    path = Path(text)
    if path.is_file():
        import yaml

        try:
            data = yaml.safe_load(path.read_text())
            data = data.get("T_robot_cam", data) if isinstance(data, Mapping) else data
            return RigidTransform.from_dict(dict(data))
        except (OSError, ValueError, TypeError, KeyError, AttributeError, yaml.YAMLError) as exc:
            raise ValueError(f"{path}: expected a mapping with R (3x3) and t (3): {exc}") from exc
    try:
        vals = [float(v) for v in text.replace(" ", "").split(",")]
    except ValueError:
        vals = []
    if len(vals) != 6 or not all(math.isfinite(v) for v in vals):
        raise ValueError(
            f"T_robot_cam {text!r}: expected x,y,z,roll,pitch,yaw (m, deg) or a file with R and t"
        )
    x, y, z, roll, pitch, yaw = vals
    body = rot_z(math.radians(yaw)) @ rot_y(math.radians(pitch)) @ rot_x(math.radians(roll))
    return RigidTransform(body @ OPTICAL_TO_BODY, np.array([x, y, z]))


def robot_from_camera(
    meta: SequenceMeta | None, given: RigidTransform | None = None
) -> tuple[RigidTransform, str]:
    """``(T_robot_cam, where it came from)`` for a source (see the module text)."""
    if given is not None:
        return given, "option"
    extra: Mapping[str, Any] = meta.extra if meta is not None else {}
    if isinstance(extra.get("T_robot_cam"), Mapping):
        return RigidTransform.from_dict(dict(extra["T_robot_cam"])), "meta.extra"
    rig = meta.provenance.get("rig") if meta is not None else None
    if isinstance(rig, str):
        try:
            rig = json.loads(rig)
        except ValueError:
            rig = None
    if isinstance(rig, Mapping) and "camera_height_m" in rig:
        # the simulator's rig: the camera at camera_height_m above the base, pitched down by
        # camera_pitch_deg (sim.simulator.Rig.T_base_cam)
        pitch = math.radians(float(rig.get("camera_pitch_deg", 0.0)))
        R = OPTICAL_TO_BODY @ rot_x(-pitch)
        return RigidTransform(R, np.array([0.0, 0.0, float(rig["camera_height_m"])])), "rig"
    log.warning(
        "no T_robot_cam in the source or options: using the optical-to-body rotation at the "
        "origin (robot frame = camera position, REP 103 axes)"
    )
    return RigidTransform(OPTICAL_TO_BODY, np.zeros(3)), "default"
