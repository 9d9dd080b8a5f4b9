"""Camera–LiDAR calibration files: the project's YAML format and KITTI ``calib.txt``.

YAML layout (docs/calibration.md)::

    camera:
      width: 256
      height: 192
      K: [[274.5, 0, 127.5], [0, 274.5, 95.5], [0, 0, 1]]   # or fx, fy, cx, cy
      dist: [k1, k2, p1, p2, k3]                          # OpenCV order, optional
    T_cam_lidar:                                          # maps LiDAR points into the camera
      R: [[0, -1, 0], [0, 0, -1], [1, 0, 0]]
      t: [0.0, -0.08, -0.05]                              # metres
      # or  matrix: 4x4 / 3x4
    clock_offset_ns: 0   # camera clock − LiDAR clock: t_cam = t_lidar + clock_offset_ns

Every fault names the file and the key: a non-rotation R (not orthonormal, or det −1), non-positive
focal lengths, a principal point outside the image, missing or unknown keys.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tirdtrack.core.atomic import atomic_write_text
from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.errors import MAX_NESTING, DatasetError, check_nesting, read_text_bounded
from tirdtrack.core.transforms import RigidTransform, validate_rotation

__all__ = [
    "Calibration",
    "calibration_from_dict",
    "calibration_to_dict",
    "load_calibration",
    "read_kitti_calib",
    "save_calibration",
]

log = logging.getLogger(__name__)

_TOP_KEYS = {"camera", "T_cam_lidar", "clock_offset_ns"}
_CAMERA_KEYS = {"width", "height", "K", "fx", "fy", "cx", "cy", "dist"}


@dataclass(frozen=True)
class Calibration:
    """Camera intrinsics, the LiDAR→camera extrinsics and the clock offset.

    ``clock_offset_ns`` is camera clock minus LiDAR clock: a LiDAR stamp ``t`` corresponds to the
    camera time ``t + clock_offset_ns``.
    """

    camera: PinholeCamera
    T_cam_lidar: RigidTransform
    clock_offset_ns: int = 0


def _matrix(value: Any, shape: tuple[int, ...], where: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: expected numbers, got {value!r}") from exc
    if a.shape != shape:
        raise ValueError(f"{where}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{where}: contains NaN or infinite entries")
    return a


def calibration_from_dict(d: Any, source: str = "calibration") -> Calibration:
    """Build and validate a :class:`Calibration` from the YAML mapping; faults name ``source``."""
    if not isinstance(d, dict):
        raise ValueError(f"{source}: expected a mapping at the top level, got {type(d).__name__}")
    unknown = set(d) - _TOP_KEYS
    if unknown:
        raise ValueError(f"{source}: unknown keys {sorted(unknown)}; expected {sorted(_TOP_KEYS)}")
    for key in ("camera", "T_cam_lidar"):
        if key not in d:
            raise ValueError(f"{source}: missing '{key}'")
    cam = d["camera"]
    if not isinstance(cam, dict):
        raise ValueError(f"{source}: 'camera' must be a mapping")
    unknown = set(cam) - _CAMERA_KEYS
    if unknown:
        raise ValueError(f"{source}: camera: unknown keys {sorted(unknown)}")
    for key in ("width", "height"):
        if key not in cam:
            raise ValueError(f"{source}: camera: missing '{key}'")
        v = cam[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise ValueError(f"{source}: camera.{key} must be an integer (pixels), got {v!r}")
    both = sorted(k for k in ("fx", "fy", "cx", "cy") if k in cam)
    if "K" in cam and both:
        raise ValueError(f"{source}: camera: give K or fx, fy, cx, cy, not both (also {both})")
    if "K" in cam:
        K = _matrix(cam["K"], (3, 3), f"{source}: camera.K")
        if not np.allclose(K[2], [0, 0, 1]) or K[1, 0] != 0 or K[0, 1] != 0:
            raise ValueError(
                f"{source}: camera.K must be [[fx,0,cx],[0,fy,cy],[0,0,1]] (no skew), "
                f"got {K.tolist()}"
            )
        fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    else:
        missing = [k for k in ("fx", "fy", "cx", "cy") if k not in cam]
        if missing:
            raise ValueError(
                f"{source}: camera: give K or all of fx, fy, cx, cy (missing {missing})"
            )
        fx, fy, cx, cy = (
            float(_matrix(cam[k], (), f"{source}: camera.{k}")) for k in ("fx", "fy", "cx", "cy")
        )
    dist = tuple(np.ravel(_matrix(cam.get("dist", [0.0] * 5), (5,), f"{source}: camera.dist")))
    try:
        camera = PinholeCamera(fx, fy, cx, cy, cam["width"], cam["height"], dist)
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from exc
    ext = d["T_cam_lidar"]
    if not isinstance(ext, dict):
        raise ValueError(f"{source}: 'T_cam_lidar' must be a mapping with R and t, or matrix")
    if "matrix" in ext:
        rows = ext["matrix"]
        n_rows = len(rows) if isinstance(rows, list) else 0
        M = _matrix(rows, (4 if n_rows == 4 else 3, 4), f"{source}: T_cam_lidar.matrix")
        R, t = M[:3, :3], M[:3, 3]
        if M.shape == (4, 4) and not np.allclose(M[3], [0, 0, 0, 1]):
            raise ValueError(f"{source}: T_cam_lidar.matrix: last row must be [0, 0, 0, 1]")
    else:
        if "R" not in ext or "t" not in ext:
            raise ValueError(f"{source}: T_cam_lidar needs 'R' (3x3) and 't' (3), or 'matrix'")
        R = _matrix(ext["R"], (3, 3), f"{source}: T_cam_lidar.R")
        t = _matrix(ext["t"], (3,), f"{source}: T_cam_lidar.t")
    try:
        # 1e-4 admits rotations printed with ~5 decimals, as calibration tools write them.
        R = validate_rotation(R, tol=1e-4, what=f"{source}: T_cam_lidar.R")
    except ValueError as exc:
        raise ValueError(str(exc)) from exc
    # Re-orthonormalise (nearest rotation via SVD) so downstream strict checks pass.
    U, _, Vt = np.linalg.svd(R)
    T = RigidTransform(U @ Vt, t)
    offset = d.get("clock_offset_ns", 0)
    if (
        isinstance(offset, bool)
        or not isinstance(offset, int | float)
        or not np.isfinite(offset)
        or offset != int(offset)
        or abs(offset) >= 1 << 63
    ):
        raise ValueError(
            f"{source}: clock_offset_ns must be an integer (nanoseconds), got {offset!r}"
        )
    return Calibration(camera, T, int(offset))


def load_yaml_text(text: str, where: str) -> Any:
    """``yaml.safe_load`` within the nesting limit; faults (with line) name ``where``."""
    # PyYAML's parser is recursive and slow on deep documents (seconds for 1000 levels): refuse
    # deep flow brackets and deep block indentation from the text, before parsing.
    depth = deepest = 0
    for m in _FLOW_RE.finditer(_QUOTED_RE.sub("", text)):
        depth += 1 if m.group() in "[{" else -1
        deepest = max(deepest, depth)
    indent = max((len(m.group()) for m in _INDENT_RE.finditer(text)), default=0)
    if deepest > MAX_NESTING or indent > 4 * MAX_NESTING:
        raise DatasetError(where, f"YAML nested deeper than {MAX_NESTING} levels")
    try:
        d = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise DatasetError(where, f"not valid YAML: {exc}") from None
    except RecursionError:
        raise DatasetError(where, f"YAML nested deeper than {MAX_NESTING} levels") from None
    check_nesting(d, where)
    return d


def calibration_to_dict(calib: Calibration) -> dict[str, Any]:
    """Plain mapping in the YAML layout (also what ``meta.json`` stores)."""
    c = calib.camera
    return {
        "camera": {
            "width": c.width,
            "height": c.height,
            "K": c.K.tolist(),
            "dist": list(c.dist),
        },
        "T_cam_lidar": {"R": calib.T_cam_lidar.R.tolist(), "t": calib.T_cam_lidar.t.tolist()},
        "clock_offset_ns": int(calib.clock_offset_ns),
    }


def save_calibration(path: str | Path, calib: Calibration) -> Path:
    """Write the YAML file; :func:`load_calibration` reads it back exactly."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write_text(path, yaml.safe_dump(calibration_to_dict(calib), sort_keys=False))


_QUOTED_RE = re.compile(r"'[^'\n]*'|\"(?:[^\"\\\n]|\\.)*\"")
_FLOW_RE = re.compile(r"[\[\]{}]")
_INDENT_RE = re.compile(r"^[ \t-]+", re.MULTILINE)
#: largest calibration file read (real ones are under 2 KiB).
MAX_CALIBRATION_BYTES = 1 << 20


def _parse_kitti(path: Path, text: str | None = None) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    if text is None:
        text = read_text_bounded(path, MAX_CALIBRATION_BYTES, "calibration file")
    for lineno, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        if ":" not in line:
            raise ValueError(f"{path}:{lineno}: expected 'NAME: numbers', got {line!r}")
        name, _, rest = line.partition(":")
        try:
            out[name.strip()] = np.array([float(v) for v in rest.split()], dtype=np.float64)
        except ValueError as exc:
            raise ValueError(f"{path}:{lineno}: {name.strip()}: non-numeric value") from exc
    return out


def read_kitti_calib(path: str | Path, width: int, height: int, camera: str = "P2") -> Calibration:
    """KITTI ``calib.txt`` → camera ``camera`` (default: left colour) and LiDAR extrinsics.

    KITTI projects with ``P2 · R0_rect · Tr_velo_to_cam``. ``P2 = K [I | K⁻¹p]`` holds the rectified
    intrinsics and, in its last column, the offset of camera 2 from the reference camera 0; it is
    folded into the translation, so ``T_cam_lidar = [I | K⁻¹p] ∘ R0_rect ∘ Tr_velo_to_cam``. The
    image is rectified, so distortion is zero. ``width``/``height`` are the image size (KITTI
    images vary, e.g. 1224×370 or 1242×375).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"KITTI calibration not found: {path}")
    vals = _parse_kitti(path)
    need = {camera: 12, "R0_rect": 9, "Tr_velo_to_cam": 12}
    for key, n in need.items():
        if key not in vals:
            raise ValueError(f"{path}: missing '{key}' (have {sorted(vals)})")
        if vals[key].size != n:
            raise ValueError(f"{path}: {key} has {vals[key].size} values, expected {n}")
    P = vals[camera].reshape(3, 4)
    K = P[:, :3]
    if abs(K[1, 0]) > 1e-9 or abs(K[2, 0]) > 1e-9 or abs(K[2, 1]) > 1e-9:
        raise ValueError(f"{path}: {camera} left 3x3 is not upper-triangular intrinsics")
    if not np.all(np.isfinite(P)):
        raise ValueError(f"{path}: {camera} holds NaN or infinite values")
    try:
        t_rect = np.linalg.solve(K, P[:, 3])
    except np.linalg.LinAlgError:
        raise ValueError(f"{path}: {camera} intrinsics are singular") from None
    R0 = vals["R0_rect"].reshape(3, 3)
    Tr = vals["Tr_velo_to_cam"].reshape(3, 4)
    try:
        R0 = validate_rotation(R0, tol=1e-4, what=f"{path}: R0_rect")
        validate_rotation(Tr[:, :3], tol=1e-4, what=f"{path}: Tr_velo_to_cam")
    except ValueError as exc:
        raise ValueError(str(exc)) from exc
    R = R0 @ Tr[:, :3]
    t = R0 @ Tr[:, 3] + t_rect
    U, _, Vt = np.linalg.svd(R)
    try:
        cam = PinholeCamera(K[0, 0], K[1, 1], K[0, 2], K[1, 2], width, height)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from exc
    return Calibration(cam, RigidTransform(U @ Vt, t), 0)


def load_calibration(path: str | Path, image_size: tuple[int, int] | None = None) -> Calibration:
    """Read a calibration file: the project's YAML, or a KITTI ``calib.txt``.

    ``image_size`` ``(width, height)`` is required for KITTI files (they do not state it).
    """
    path = Path(path)
    if not path.exists() and not path.is_symlink():
        raise FileNotFoundError(f"calibration file not found: {path}")
    text = read_text_bounded(path, MAX_CALIBRATION_BYTES, "calibration file")
    if "Tr_velo_to_cam" in text:
        if image_size is None:
            raise ValueError(f"{path}: KITTI calibration: give the image size (width, height)")
        return read_kitti_calib(path, image_size[0], image_size[1])
    d = load_yaml_text(text, str(path))
    calib = calibration_from_dict(d, str(path))
    log.debug("loaded calibration %s: %s", path, calib.camera)
    return calib
