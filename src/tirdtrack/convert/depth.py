"""One LiDAR cloud → one depth image, the way every depth map of the project is made.

:func:`cloud_to_depth` is the single pipeline behind ``tirdtrack depth``, ``tirdtrack convert``
(:func:`tirdtrack.convert.build.build_sequence`), the simulator's depth maps and the live
follower's bag sources: range limits → projection and z-buffer (nearest return per pixel wins)
→ optional parallax filter (:mod:`.projection`) → optional completion (:mod:`.completion`,
``"completed"`` or thermal-``"guided"``) → values clipped to ``max_range_m``. The result is metric
depth (float32 metres of camera-frame z, 0 = no return); storing it as uint16 millimetres is
:func:`tirdtrack.core.depth.depth_to_raw`'s job (every writer's).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tirdtrack.convert.completion import beam_gap_px, complete_depth, complete_depth_guided
from tirdtrack.convert.projection import ProjectedPoints, visible_points
from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.depth import MAX_STORABLE_RANGE_M
from tirdtrack.core.lidar import VLP16
from tirdtrack.core.transforms import RigidTransform

__all__ = ["DEPTH_MODES", "MAX_STORABLE_RANGE_M", "CloudDepth", "DepthOptions", "cloud_to_depth"]

DEPTH_MODES = ("sparse", "completed", "guided")


@dataclass(frozen=True)
class DepthOptions:
    """How depth is made. ``mode``: ``"sparse"`` (projected returns only), ``"completed"``
    (:func:`~tirdtrack.convert.completion.complete_depth`) or ``"guided"`` (thermal-guided
    scanline interpolation, :func:`~tirdtrack.convert.completion.complete_depth_guided`; more
    accurate, but the depth then carries the thermal frame's edges). ``min_range_m``,
    ``max_range_m``: LiDAR range limits (Euclidean, from the LiDAR); depth values are also clipped
    to ``max_range_m``. ``beam_spacing_deg``: the LiDAR's scanline spacing, the completion's gap
    prior (VLP-16: 2°, Puck Hi-Res: 1.33°)."""

    mode: str = "sparse"
    min_range_m: float = VLP16.min_range_m
    max_range_m: float = MAX_STORABLE_RANGE_M
    parallax_filter: bool = True
    beam_spacing_deg: float = VLP16.beam_spacing_deg

    def __post_init__(self) -> None:
        if self.mode not in DEPTH_MODES:
            raise ValueError(f"depth mode must be sparse, completed or guided, got {self.mode!r}")

    def check_storable(self) -> None:
        """Raise unless depth made with these options fits a uint16 millimetre image."""
        if self.max_range_m > MAX_STORABLE_RANGE_M:
            raise ValueError(
                f"max_range_m {self.max_range_m} > {MAX_STORABLE_RANGE_M} m (uint16 mm)"
            )


@dataclass(frozen=True)
class CloudDepth:
    """A depth image and the projected returns it was made from.

    ``depth_m``: ``(H, W)`` float32 metres, 0 = no estimate. ``returns``: the z-buffered (and
    parallax-filtered) points behind the sparse image, one per occupied pixel (``index`` = row of
    the input cloud, to carry firing times along).
    """

    depth_m: np.ndarray
    returns: ProjectedPoints


def cloud_to_depth(
    points_lidar: np.ndarray,
    camera: PinholeCamera,
    T_cam_lidar: RigidTransform,
    options: DepthOptions | None = None,
    guide: np.ndarray | None = None,
) -> CloudDepth:
    """Depth image of one LiDAR cloud in a calibrated camera (module docstring).

    Args:
        points_lidar: ``(N, 3+)`` float, metres, LiDAR frame (x, y, z first).
        camera: target camera (intrinsics, distortion, size ``H × W``).
        T_cam_lidar: LiDAR → camera transform.
        options: mode, range limits, parallax filter, beam spacing (default :class:`DepthOptions`).
        guide: ``(H, W)`` single-channel thermal frame; required by ``mode="guided"`` only.

    Returns:
        :class:`CloudDepth`: float32 camera-frame z in metres (0 = none), values at most
        ``max_range_m``, and the projected returns.

    Raises:
        ValueError: a malformed or non-finite cloud; ``"guided"`` without a guide of the image's
            size.
    """
    opts = options or DepthOptions()
    if opts.mode == "guided" and (
        guide is None or np.shape(guide) != (camera.height, camera.width)
    ):
        got = "none" if guide is None else "x".join(map(str, np.shape(guide)[::-1]))
        raise ValueError(
            f"guided depth completion needs a {camera.width}x{camera.height} thermal guide, "
            f"got {got}"
        )
    returns = visible_points(
        points_lidar,
        camera,
        T_cam_lidar,
        min_range_m=opts.min_range_m,
        max_range_m=opts.max_range_m,
        parallax_filter=opts.parallax_filter,
    )
    d = returns.to_image(camera.height, camera.width)
    if opts.mode == "completed":
        d = complete_depth(d, beam_gap=beam_gap_px(camera, opts.beam_spacing_deg))
    elif opts.mode == "guided":
        d = complete_depth_guided(d, guide, beam_gap=beam_gap_px(camera, opts.beam_spacing_deg))
    # Camera z can exceed the LiDAR range by the sensors' offset, completion can extrapolate.
    return CloudDepth(np.minimum(d, np.float32(opts.max_range_m)), returns)
