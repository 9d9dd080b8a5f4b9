"""The TIR-D simulator: render a scenario frame by frame into thermal, LiDAR and ground truth.

Per thermal frame (25 fps) the camera's rays are cast against the static scene (cached once when
the robot stands still) and the people (culled to their projected rectangles). The z-buffer gives
the object-id buffer and the true depth; materials give radiance, which the sensor model turns
into raw counts (and the 8-bit AGC video). The target is also cast alone, so its unoccluded pixel
count, hence its visible fraction, comes for free.

The VLP-16 is simulated sector by sector (60° of azimuth, see :mod:`.lidar`) with per-point
firing times; only the sectors that can fall into the camera's field of view are cast unless full
sweeps are asked for. Each thermal frame is paired with the points fired within ±50 ms of it (one
rotation, so every direction exactly once) by the project's own sync code
(:func:`tirdtrack.convert.sync.sync_points`), deskewed to the frame time with the robot's true pose
(perfect odometry; nothing to do when the robot stands), and projected with the project's LiDAR →
depth pipeline (:func:`tirdtrack.convert.depth.cloud_to_depth`, sparse), exactly as a recorded
log is converted.

World frame: x, y on the floor, z up. Base frame: x forward, y left, z up on the floor under the
camera. Every random draw comes from a generator seeded by ``(seed, stream, index)``, so frames,
sectors and the fixed-pattern noise do not depend on which outputs are requested.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass, field, replace

import numpy as np

from tirdtrack.convert.depth import DepthOptions, cloud_to_depth
from tirdtrack.convert.sync import SyncedPoints, sync_points
from tirdtrack.core.camera import PinholeCamera
from tirdtrack.core.depth import MAX_STORABLE_RANGE_M
from tirdtrack.core.transforms import RigidTransform, rot_x, rot_z
from tirdtrack.io.pointcloud import PointCloud

from . import motion_blur
from .handheld import Handheld, euler_zyx, gait_factor
from .lidar import N_SECTORS, POINT_DTYPE, SECTOR_DEG, Vlp16
from .people import CARRIED, HEAD, N_PARTS
from .radiometry import AgcState, ThermalSensor, radiance_to_temp_c, scene_radiance
from .raycast import Capsule, Ellipsoid, HitBuffer, RayGrid, cast_batched, cast_body, cast_into
from .scenarios import ScenarioSpec
from .scene import value_noise

__all__ = ["PERSON_ID0", "Rig", "SimFrame", "Simulator"]

log = logging.getLogger(__name__)

#: Ids of people's primitives in the id buffer: ``PERSON_ID0 + 100·person + part``.
PERSON_ID0 = 1000
#: a carried bag or box (fabric, leather, cardboard) and the lenses of glasses
_CARRIED_EMISSIVITY = 0.93
_GLASS_EMISSIVITY = 0.88
_STREAM_FPN, _STREAM_FRAME, _STREAM_LIDAR, _STREAM_RGB, _STREAM_CLOTH = 1, 2, 3, 4, 5
_STREAM_WEATHER = 6
_FLOOR_ID = 4  # the room shell's z-lo face


@dataclass(frozen=True)
class Rig:
    """The robot's sensor rig (defaults: the paper's Pocket2 + VLP-16 at about 1 m).

    Attributes:
        width, height, hfov_deg, dist: thermal camera (square pixels, centred principal point,
            OpenCV ``k1, k2, p1, p2, k3`` — mild barrel distortion by default).
        fps: thermal frame rate.
        camera_height_m, camera_pitch_deg: mounting (pitch > 0 looks down).
        lidar_offset_m: LiDAR optical centre relative to the camera's, base axes (x forward,
            y left, z up); default 10 cm to the left, i.e. beside the camera.
        parallax_filter: the depth pipeline's (``convert.depth``) for the dataset's depth maps.
        vary_camera: apply the scenario's per-sequence camera variation (focus, noise, fixed
            pattern, AGC style; ``ScenarioSpec.camera``) on top of ``thermal``. A scenario's
            viewpoint (an elevated mounting, a camera in the hand) applies either way.
        handheld: the sensor head is held in the hand (:mod:`.handheld`: sway, tremor, gait);
            ``None``: rigidly mounted on the robot.
    """

    width: int = 256
    height: int = 192
    hfov_deg: float = 50.0
    dist: tuple[float, ...] = (-0.08, 0.015, 0.0, 0.0, 0.0)
    fps: float = 25.0
    camera_height_m: float = 1.0
    camera_pitch_deg: float = 0.0
    lidar_offset_m: tuple[float, float, float] = (0.0, 0.10, 0.0)
    parallax_filter: bool = True
    lidar: Vlp16 = field(default_factory=Vlp16)
    thermal: ThermalSensor = field(default_factory=ThermalSensor)
    vary_camera: bool = True
    agc: dict = field(default_factory=dict)
    handheld: Handheld | None = None

    def for_scenario(self, camera: dict) -> Rig:
        """This rig with a scenario's camera (``ScenarioSpec.camera``) applied."""
        rig = self
        if camera.get("viewpoint"):
            rig = replace(rig, **camera["viewpoint"])
        if camera.get("handheld"):
            rig = replace(rig, handheld=Handheld(**camera["handheld"]))
        if self.vary_camera and camera.get("thermal"):
            rig = replace(rig, thermal=replace(rig.thermal, **camera["thermal"]))
        if self.vary_camera and camera.get("agc"):
            rig = replace(rig, agc={**camera["agc"], **rig.agc})
        return rig

    def camera(self) -> PinholeCamera:
        return PinholeCamera.from_fov(self.width, self.height, self.hfov_deg, self.dist)

    def T_base_cam(self) -> RigidTransform:  # noqa: N802 (T_a_b: the project convention)
        # Camera axes (x right, y down, z forward) expressed in the base frame, then pitched.
        R = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
        R = R @ rot_x(np.deg2rad(-self.camera_pitch_deg))
        return RigidTransform(R, np.array([0.0, 0.0, self.camera_height_m]))

    def T_base_lidar(self) -> RigidTransform:  # noqa: N802
        off = np.asarray(self.lidar_offset_m, dtype=np.float64)
        return RigidTransform(np.eye(3), np.array([0.0, 0.0, self.camera_height_m]) + off)

    def T_cam_lidar(self) -> RigidTransform:  # noqa: N802
        return self.T_base_cam().inverse() @ self.T_base_lidar()

    def to_dict(self) -> dict:
        L, th = self.lidar, self.thermal
        return {
            "width": self.width,
            "height": self.height,
            "hfov_deg": self.hfov_deg,
            "dist": list(self.dist),
            "fps": self.fps,
            "camera_height_m": self.camera_height_m,
            "camera_pitch_deg": self.camera_pitch_deg,
            "lidar_offset_m": list(self.lidar_offset_m),
            "parallax_filter": self.parallax_filter,
            "lidar": {
                "model": "VLP-16",
                "rpm": L.rpm,
                "range_noise_m": L.range_noise_m,
                "min_range_m": L.min_range_m,
                "max_range_m": L.max_range_m,
                "dropout": L.dropout,
                "cut_deg": L.cut_deg,
                "t0_ns": L.t0_ns,
            },
            "thermal": {
                "netd_k": th.netd_k,
                "fpn_pixel_k": th.fpn_pixel_k,
                "fpn_column_k": th.fpn_column_k,
                "psf_sigma_px": th.psf_sigma_px,
                "vignetting": th.vignetting,
                "psf_tail": th.psf_tail,
                "psf_tail_sigma_px": th.psf_tail_sigma_px,
                "fpn_shading_k": th.fpn_shading_k,
            },
            "agc": dict(self.agc),
            "vary_camera": self.vary_camera,
            **({"handheld": self.handheld.to_dict()} if self.handheld else {}),
        }


@dataclass
class SimFrame:
    """One simulated frame.

    Attributes:
        index, t_ns: frame number and time (ns).
        tir: ``(H, W)`` uint16 raw counts (centikelvin); ``agc``: ``(H, W)`` uint8 AGC video
            (``None`` unless asked for).
        depth_m: ``(H, W)`` float32 sparse LiDAR depth (camera z, metres, 0 = no return).
        depth_true_m: ``(H, W)`` float32 dense true depth (camera z, metres, 0 = nothing).
        ids: ``(H, W)`` int32 object ids (static ids < 1000, people ``1000 + 100·k + part``).
        box_xywh: ``(4,)`` tight box of the target's visible pixels, ``nan`` when absent.
        visible_fraction: visible / unoccluded target pixels × in-view fraction of its extent.
        visible_px, alone_px: target pixels visible, and covered with nobody in the way.
        target_xyz_cam: ``(3,)`` target torso centre in the camera frame, metres.
        temp_c: ``(H, W)`` float32 noiseless apparent temperature (for tests and figures).
        rgb: ``(H, W, 3)`` uint8 visible image when requested.
        lidar_xyz: ``(M, 3)`` float32 LiDAR points paired with the frame (LiDAR frame at the
            frame time); ``lidar_dt_ns``: ``(M,)`` their firing time minus the frame time.
    """

    index: int
    t_ns: int
    tir: np.ndarray
    agc: np.ndarray | None
    depth_m: np.ndarray
    depth_true_m: np.ndarray
    ids: np.ndarray
    box_xywh: np.ndarray
    visible_fraction: float
    visible_px: int
    alone_px: int
    target_xyz_cam: np.ndarray
    temp_c: np.ndarray
    lidar_xyz: np.ndarray
    lidar_dt_ns: np.ndarray
    rgb: np.ndarray | None = None


def _pose_transform(x: float, y: float, yaw: float) -> RigidTransform:
    return RigidTransform(rot_z(yaw), np.array([x, y, 0.0]))


class Simulator:
    """Renders one :class:`ScenarioSpec` with a :class:`Rig`; frames are deterministic in ``seed``.

    Args:
        spec: the scenario (scene, people, robot path).
        rig: sensors and mounting.
        seed: seed of all sensor noise.
        rgb_lighting: also render a visible image under this lighting (``lit``, ``dim``,
            ``dark``, ``backlit``), or ``None``.
        agc: also produce the 8-bit AGC video (``SimFrame.agc``; ``None`` otherwise).
    """

    def __init__(
        self,
        spec: ScenarioSpec,
        rig: Rig | None = None,
        seed: int = 0,
        rgb_lighting: str | None = None,
        agc: bool = True,
    ) -> None:
        self.spec = spec
        self.rig = (rig or Rig()).for_scenario(spec.camera)
        self.seed = int(seed)
        self.rgb_lighting = rgb_lighting
        self.camera = self.rig.camera()
        self.T_base_cam = self.rig.T_base_cam()
        self.T_base_lidar = self.rig.T_base_lidar()
        self.T_cam_lidar = self.rig.T_cam_lidar()
        self._hand = self.rig.handheld
        #: nothing moves the sensors (a standing robot, a mounted rig): static renders are cached
        self._still = spec.robot.is_static and self._hand is None
        #: The dataset's depth maps: sparse, within the LiDAR's range (``convert.depth``).
        # The depth image keeps what a dataset can store (uint16 mm, 65 m), as `tirdtrack convert`
        # does with a recorded log; the raw cloud (`lidar_xyz`) keeps the VLP-16's full 100 m.
        # (Until SIM_VERSION 3 returns beyond 65.5 m wrapped around in the written uint16 image.)
        self.depth_options = DepthOptions(
            mode="sparse",
            min_range_m=self.rig.lidar.min_range_m,
            max_range_m=min(self.rig.lidar.max_range_m, MAX_STORABLE_RANGE_M),
            parallax_filter=self.rig.parallax_filter,
        )
        H, W = self.camera.height, self.camera.width
        u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
        xn, yn = self.camera.undistort_normalized(
            (u - self.camera.cx) / self.camera.fx, (v - self.camera.cy) / self.camera.fy
        )
        # Each pixel's ray goes through its undistorted normalised coordinates, so the rendered
        # image carries the lens distortion that projection with the same K, D undoes exactly.
        self._dirs_cam = np.stack([xn, yn, np.ones_like(xn)], -1)  # z = 1: t is the depth
        #: ray length per metre of depth (the medium acts along the ray)
        self._ray_len = np.linalg.norm(self._dirs_cam, axis=-1).astype(np.float32)
        self._cam_bounds = (xn.min(0), xn.max(0), yn.min(1), yn.max(1))
        self._static_prims, self._static_ids = spec.scene.static_primitives()
        self._tables = spec.scene.tables()
        bb = [p.bounds() for p in self._static_prims]
        self._static_bounds = (np.array([b[0] for b in bb]), np.array([b[1] for b in bb]))
        self._fpn = self.rig.thermal.fixed_pattern(
            H, W, np.random.default_rng([self.seed, _STREAM_FPN])
        )
        self._vig = self.rig.thermal.vignetting_gain(H, W)
        self._agc = AgcState(**self.rig.agc) if agc else None
        self._static_cache: tuple | None = None
        #: the static scene seen through the medium (weather), cached with it
        self._behind_cache: np.ndarray | None = None
        self._grid_cache: RayGrid | None = None
        self._sector_cache: dict[tuple[int, int], np.ndarray] = {}
        self._people_L = self._people_radiance()
        self._people_dL = self._people_slope()
        self._texture_amp = self._people_texture_amp()
        floor = spec.scene.room_materials[_FLOOR_ID]
        self._mirror_gain = float((1 - floor.emissivity) * floor.specular)
        self._L_amb = scene_radiance(spec.scene.reflect_c, 1.0, spec.scene.reflect_c)
        self._weather = spec.scene.weather
        #: the medium's own emission: a black body at the air's temperature
        self._L_air = float(scene_radiance(spec.scene.ambient_c, 1.0, spec.scene.ambient_c))
        #: LiDAR sectors cast for the camera (those that can fall in its field of view).
        self.fov_sectors = self._camera_sectors()

    # -- camera ------------------------------------------------------------------------------------
    def T_world_cam(self, t_s: float) -> RigidTransform:  # noqa: N802
        x, y, yaw = self.spec.robot.poses(t_s)
        T_wb = _pose_transform(x, y, yaw)
        if self._hand is None:
            return T_wb @ self.T_base_cam
        R_h, d_h = self._head(np.array([t_s]))
        T_bc = self.T_base_cam
        return T_wb @ RigidTransform(R_h[0] @ T_bc.R, T_bc.t + d_h[0])

    def _head(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The hand's motion of the sensor head at times ``t_s`` (``(n,)`` s): ``(n, 3, 3)``
        rotations and ``(n, 3)`` displacements in base axes, about the camera's optical centre."""
        robot = self.spec.robot
        gait = gait_factor(lambda t: robot.poses(t)[..., :2], t_s)
        return self._hand.offsets(t_s, gait)

    def _lidar_frames(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Full LiDAR poses at times ``t_s``: ``(n, 3, 3)`` rotations ``R_world_lidar`` and
        ``(n, 3)`` origins (a hand-held head rolls and pitches; a mounted one only yaws)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        P = self.spec.robot.poses(t)
        zero = np.zeros(len(t))
        Rz = euler_zyx(P[:, 2], zero, zero)
        centre = self.T_base_cam.t  # the optical centre: the head's pivot
        off = self.T_base_lidar.t - centre
        if self._hand is None:
            R_h, d_h = np.broadcast_to(np.eye(3), (len(t), 3, 3)), np.zeros((len(t), 3))
        else:
            R_h, d_h = self._head(t)
        p_base = centre + d_h + R_h @ off
        org = np.einsum("nij,nj->ni", Rz, p_base)
        org[:, :2] += P[:, :2]
        return Rz @ R_h, org

    def _camera_grid(self, T_wc: RigidTransform) -> RayGrid:
        d = self._dirs_cam @ T_wc.R.T
        dx, dy, dz = (np.ascontiguousarray(d[..., i], dtype=np.float32) for i in range(3))
        o = T_wc.t
        return RayGrid(
            dx,
            dy,
            dz,
            float(o[0]),
            float(o[1]),
            float(o[2]),
            T_wc.R.T,
            o,
            bounds_xy=self._cam_bounds,
        )

    def _static_render(self, grid: RayGrid) -> tuple[HitBuffer, np.ndarray, np.ndarray]:
        """Static hits, their apparent-temperature field and radiance (the scene without people)."""
        buf = cast_into(
            HitBuffer.empty(grid.shape),
            grid,
            self._static_prims,
            self._static_ids,
            self._static_bounds,
        )
        ids = np.maximum(buf.ids, 0)
        t = np.where(np.isfinite(buf.t), buf.t, 0).astype(np.float32)
        temp = self.spec.scene.surface_temp_c(
            ids, grid.ox + t * grid.dx, grid.oy + t * grid.dy, grid.oz + t * grid.dz
        )
        L = scene_radiance(temp, self._tables["emissivity"][ids], self.spec.scene.reflect_c)
        return buf, temp, L

    def _people_radiance(self) -> np.ndarray:
        """Radiance per person id (index ``id − PERSON_ID0``): the parts, then slot
        :data:`~.people.CARRIED` a carried object, 98 the lenses of glasses and 99 hair."""
        people = self.spec.scene.people
        refl = self.spec.scene.reflect_c
        L = np.zeros(100 * max(len(people), 1), np.float32)
        for k, p in enumerate(people):
            t, e = self._slot_temps(p.spec)
            L[100 * k : 100 * k + 100] = scene_radiance(t, e, refl)
        return L

    @staticmethod
    def _slot_temps(s) -> tuple[np.ndarray, np.ndarray]:
        """``(100,)`` temperatures and emissivities of one person's id slots (unused: 0 K, ε 1)."""
        t = np.full(100, -273.15)  # float64, as version 3 computed the hair (a Python float)
        e = np.ones(100, np.float32)
        t[:N_PARTS], e[:N_PARTS] = s.part_temps_c(), s.part_emissivity()
        t[CARRIED], e[CARRIED] = s.carry_c, _CARRIED_EMISSIVITY
        t[98], e[98] = s.glasses_c, _GLASS_EMISSIVITY
        t[99], e[99] = s.hair_c, s.cloth_emissivity
        return t, e

    def _people_texture_amp(self) -> np.ndarray:
        """Clothing-texture amplitude (K) per person id: cloth ~0.5–1.2 K, skin 0.25 K."""
        people = self.spec.scene.people
        out = np.zeros(100 * max(len(people), 1), np.float32)
        rng = np.random.default_rng([self.seed, _STREAM_CLOTH])
        for k, p in enumerate(people):
            e = p.spec.part_emissivity()
            amp = np.where(e >= p.spec.skin_emissivity, 0.25, rng.uniform(0.5, 1.2))
            out[100 * k : 100 * k + N_PARTS] = amp
            out[100 * k + CARRIED] = 0.4
            out[100 * k + 98] = 0.1
            out[100 * k + 99] = 0.6
        return out

    def _people_slope(self) -> np.ndarray:
        """``dL/dT`` per person id (radiance per kelvin at each part's temperature)."""
        people = self.spec.scene.people
        refl = self.spec.scene.reflect_c
        out = np.zeros(100 * max(len(people), 1), np.float32)
        for k, p in enumerate(people):
            t, e = self._slot_temps(p.spec)
            d = (scene_radiance(t + 0.5, e, refl) - scene_radiance(t - 0.5, e, refl)).astype(
                np.float32
            )
            out[100 * k : 100 * k + 100] = d
        return out

    def _clothing_texture(
        self, grid: RayGrid, both: HitBuffer, idx: np.ndarray, pid: np.ndarray, posed: list
    ) -> np.ndarray:
        """Kelvin offsets of people's pixels: folds, seams and layers anchored to the body.

        Value noise in each person's own frame (it turns and walks with them), two scales
        (7 cm and 25 cm), strongest on clothing and weak on skin.
        """
        tt = both.t.ravel()[idx]
        hx = grid.ox + tt * grid.dx.ravel()[idx]
        hy = grid.oy + tt * grid.dy.ravel()[idx]
        hz = grid.oz + tt * grid.dz.ravel()[idx]
        k = pid // 100
        poses = np.array([[p.x, p.y, p.yaw] for _, p in posed], np.float32)
        px, py, yaw = poses[k, 0], poses[k, 1], poses[k, 2]
        c, s_ = np.cos(yaw), np.sin(yaw)
        lx = c * (hx - px) + s_ * (hy - py)
        ly = -s_ * (hx - px) + c * (hy - py)
        off = np.float32(13.7) * k  # each person's own pattern
        n = 0.8 * value_noise(lx + off, ly, hz, 0.07) + 0.8 * value_noise(lx, ly + off, hz, 0.25)
        return n * self._texture_amp[pid]

    def render_camera(self, t_s: float) -> dict[str, np.ndarray | float]:
        """Ids, true depth, radiance, temperature and target masks at time ``t_s``."""
        T_wc = self.T_world_cam(t_s)
        if self._grid_cache is not None:
            grid = self._grid_cache
        else:
            grid = self._camera_grid(T_wc)
            if self._still:
                self._grid_cache = grid
        if self._static_cache is not None:
            static, static_depth, static_temp, static_L = self._static_cache
        else:
            static, static_temp, static_L = self._static_render(grid)
            # The sky has no depth (outdoor scenes): 0, as for "nothing" in depth maps.
            hit = np.isfinite(static.t) & ~self._tables["sky"][np.maximum(static.ids, 0)]
            static_depth = np.where(hit, static.t, 0).astype(np.float32)
            if self._still:
                self._static_cache = (static, static_depth, static_temp, static_L)
        people = self.spec.scene.people
        posed = [p.primitives(t_s) for p in people]
        # The target first, alone: its own pixel count is the visible fraction's denominator;
        # the bystanders are then z-buffered on top of a copy.
        alone = HitBuffer.empty(grid.shape)
        if posed:
            prims0 = posed[0][0]
            cast_body(alone, grid, prims0, [PERSON_ID0 + j for j in range(len(prims0))])
        both = alone.copy()
        for k in range(1, len(posed)):
            prims_k = posed[k][0]
            cast_body(both, grid, prims_k, [PERSON_ID0 + 100 * k + j for j in range(len(prims_k))])
        front = both.t < static.t
        # Everything below works on the people's pixels only (flat indices): a few thousand
        # pixels instead of the whole image, for every array operation.
        idx = np.flatnonzero(front)
        ids = static.ids.copy()
        depth = static_depth.copy()
        L = static_L.copy()
        temp = static_temp.copy()
        pid = both.ids.ravel()[idx] - PERSON_ID0
        ids.ravel()[idx] = pid + PERSON_ID0
        depth.ravel()[idx] = both.t.ravel()[idx]
        if idx.size:
            Lp = self._people_L[pid]
            for k, (prims, pose) in enumerate(posed):
                sel = np.flatnonzero(pid == 100 * k + HEAD)
                if not sel.size:
                    continue
                pix = idx[sel]
                tt = both.t.ravel()[pix]
                hit = np.stack(
                    [
                        grid.ox + tt * grid.dx.ravel()[pix],
                        grid.oy + tt * grid.dy.ravel()[pix],
                        grid.oz + tt * grid.dz.ravel()[pix],
                    ],
                    -1,
                )
                hair = people[k].head_is_hair(pose, hit, prims[HEAD])
                Lp[sel[hair]] = self._people_L[100 * k + 99]
                lens = people[k].head_is_glasses(hit, prims[HEAD]) & ~hair
                if lens.any():
                    Lp[sel[lens]] = self._people_L[100 * k + 98]
            Lp = Lp + self._clothing_texture(grid, both, idx, pid, posed) * self._people_dL[pid]
            L_amb = self._L_amb
            Lp = L_amb + self._grazing(grid, both, idx, pid, posed) * (Lp - L_amb)
            L.ravel()[idx] = Lp
            # Apparent temperature of a grey body = brightness temperature of its radiance.
            temp.ravel()[idx] = radiance_to_temp_c(Lp)
        if self._mirror_gain > 0 and posed:
            self._add_floor_reflections(grid, static, front, posed, L, temp)
        behind = static_L
        if self._weather.active:
            # Fog, rain or smoke along every ray (the sky, no depth, sees only the medium).
            w = self._weather
            L = w.thermal(L, depth * self._ray_len, self._L_air)
            temp = radiance_to_temp_c(L)
            if self._behind_cache is not None:
                behind = self._behind_cache
            else:
                behind = w.thermal(static_L, static_depth * self._ray_len, self._L_air)
                if self._still:
                    self._behind_cache = behind
        vis = np.zeros(grid.shape, bool)
        # The target is its body: a carried bag or box (near the air's temperature, often
        # invisible in the thermal image) is drawn and occludes, but is not in the box.
        vis.ravel()[idx[pid < N_PARTS]] = True
        return {
            "ids": ids,
            "depth": depth,
            "L": L,
            "temp": temp,
            "vis": vis,
            "alone_px": int(
                np.count_nonzero((alone.ids >= 0) & (alone.ids < PERSON_ID0 + N_PARTS))
            ),
            "T_wc": T_wc,
            "posed": posed,
            "behind": behind,
        }

    def _grazing(
        self, grid: RayGrid, both: HitBuffer, idx: np.ndarray, pid: np.ndarray, posed: list
    ) -> np.ndarray:
        """Directional emissivity ``ε(θ)/ε(0)`` of people's pixels (flat ``idx``, part ids ``pid``).

        Skin and cloth are dielectrics whose emissivity falls at grazing view angles; with a
        Schlick-style reflectance ``ρ(θ) = ρ0 + (1 − ρ0)(1 − cos θ)⁵`` this is
        ``1 − (1 − cos θ)⁵``: flat up to ~60°, then dropping, which darkens a body's silhouette
        as in real thermal video. Normals are analytic (capsule: from the nearest axis point;
        ellipsoid: the gradient of its quadratic form), computed for all pixels at once from
        per-part tables.
        """
        n_parts = 100 * len(posed)
        kind = np.zeros(n_parts, bool)  # True: ellipsoid
        a = np.zeros((n_parts, 3))
        ax = np.zeros((n_parts, 3))
        A = np.zeros((n_parts, 3, 3))
        for k, (prims, _) in enumerate(posed):
            for j, p in enumerate(prims):
                i = 100 * k + j
                if isinstance(p, Capsule):
                    a[i], ax[i] = p.p0, np.subtract(p.p1, p.p0)
                else:
                    kind[i], a[i] = True, p.center
                    R = np.asarray(p.R)
                    A[i] = (R / np.square(p.semi_axes)) @ R.T
        t = both.t.ravel()[idx].astype(np.float64)
        d = np.stack([grid.dx.ravel()[idx], grid.dy.ravel()[idx], grid.dz.ravel()[idx]], -1)
        o = np.array([grid.ox, grid.oy, grid.oz], dtype=np.float64)
        w = o + t[:, None] * d - a[pid]
        n = w.copy()
        ell = kind[pid]
        cap = ~ell
        axp = ax[pid[cap]]
        wc = w[cap]
        s_ = np.clip(np.sum(wc * axp, -1) / np.maximum(np.sum(axp * axp, -1), 1e-12), 0.0, 1.0)
        n[cap] = wc - s_[:, None] * axp
        n[ell] = np.einsum("nij,nj->ni", A[pid[ell]], w[ell])
        cos = np.abs(np.sum(n * d, -1)) / np.maximum(
            np.linalg.norm(n, axis=-1) * np.linalg.norm(d, axis=-1), 1e-12
        )
        return (1.0 - (1.0 - np.clip(cos, 0.0, 1.0)) ** 5).astype(np.float32)

    def _add_floor_reflections(
        self,
        grid: RayGrid,
        static: HitBuffer,
        front: np.ndarray,
        posed: list,
        L: np.ndarray,
        temp: np.ndarray,
    ) -> None:
        """Mirror images of the people in a polished floor, added to ``L`` and ``temp`` in place.

        A floor pixel's mirror ray meets what the camera's mirror image (through z = 0) sees:
        the people reflected to z → −z, cast on the camera's own grid (people only; the static
        scene between floor and person is ignored). Their radiance replaces the ambient in the
        specular share of the floor's reflected ``1 − ε``.
        """
        mirror = HitBuffer.empty(grid.shape)
        for k, (prims, _) in enumerate(posed):
            flipped = [
                Capsule((p.p0[0], p.p0[1], -p.p0[2]), (p.p1[0], p.p1[1], -p.p1[2]), p.radius)
                if isinstance(p, Capsule)
                else Ellipsoid((p.center[0], p.center[1], -p.center[2]), p.R, p.semi_axes)
                for p in prims
            ]
            cast_body(
                mirror, grid, flipped, [PERSON_ID0 + 100 * k + j for j in range(len(flipped))]
            )
        m = (static.ids == _FLOOR_ID) & ~front & (mirror.ids >= 0)
        if m.any():
            L_people = self._people_L[mirror.ids[m] - PERSON_ID0]
            L[m] += self._mirror_gain * (L_people - self._L_amb)
            temp[m] = radiance_to_temp_c(L[m])

    def _in_view_fraction(self, prims: list, T_wc: RigidTransform) -> float:
        """Fraction of the target's projected extent (its AABB's image box) inside the image."""
        lo = np.min([p.bounds()[0] for p in prims], axis=0)
        hi = np.max([p.bounds()[1] for p in prims], axis=0)
        corners = np.array(
            [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
        )
        pc = T_wc.inverse().apply(corners)
        pc = pc[pc[:, 2] > 0.05]
        if len(pc) == 0:
            return 0.0
        c = self.camera
        u = c.fx * pc[:, 0] / pc[:, 2] + c.cx + 0.5
        v = c.fy * pc[:, 1] / pc[:, 2] + c.cy + 0.5
        full = (u.max() - u.min()) * (v.max() - v.min())
        iu = max(0.0, min(u.max(), c.width) - max(u.min(), 0.0))
        iv = max(0.0, min(v.max(), c.height) - max(v.min(), 0.0))
        return float(iu * iv / full) if full > 0 else 0.0

    # -- LiDAR -------------------------------------------------------------------------------------
    def _camera_sectors(self) -> tuple[int, ...]:
        """Sectors whose azimuths can fall in (or within 3° of) the camera's field of view."""
        d = self._dirs_cam
        border = np.concatenate([d[0], d[-1], d[:, 0], d[:, -1]])
        dl = border @ self.T_cam_lidar.R  # camera → LiDAR frame (R_cam_lidar^T)
        az = np.rad2deg(np.arctan2(-dl[:, 1], dl[:, 0]))
        grid = np.arange(az.min() - 3.0, az.max() + 3.0 + 1e-9, 1.0)
        return tuple(sorted(set(self.rig.lidar.sector_of_azimuth(grid).tolist())))

    def _lidar_poses(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-time LiDAR poses: yaw ``(n,)`` and origins ``(n, 3)`` in the world."""
        P = self.spec.robot.poses(t_s)
        c, s = np.cos(P[:, 2]), np.sin(P[:, 2])
        tb = self.T_base_lidar.t
        org = np.stack(
            [
                P[:, 0] + c * tb[0] - s * tb[1],
                P[:, 1] + s * tb[0] + c * tb[1],
                np.full(len(P), tb[2]),
            ],
            -1,
        )
        return P[:, 2], org

    def lidar_sector(self, sweep: int, sector: int) -> np.ndarray:
        """Points of one sector (``POINT_DTYPE``, LiDAR frame at each firing time, time order)."""
        key = (sweep, sector)
        if key in self._sector_cache:
            return self._sector_cache[key]
        L = self.rig.lidar
        k0, k1 = L.sector_firings(sweep, sector)
        t_ns, az = L.firing_grid(k0, k1)
        dL = L.directions(az)
        zoff = L.ring_z_offsets_m()[:, None]
        static = self._still
        if self._hand is None:
            # The robot's pose per firing sequence: a driving robot smears a sweep as a real one
            # does.
            yaw, org = self._lidar_poses(t_ns[0] * 1e-9)
            c, s = np.cos(yaw)[None], np.sin(yaw)[None]
            dx = (c * dL[..., 0] - s * dL[..., 1]).astype(np.float32)
            dy = (s * dL[..., 0] + c * dL[..., 1]).astype(np.float32)
            dz = dL[..., 2].astype(np.float32)
            shape = dx.shape
            ox = np.broadcast_to(org[None, :, 0], shape).astype(np.float32)
            oy = np.broadcast_to(org[None, :, 1], shape).astype(np.float32)
            oz = (org[None, :, 2] + zoff).astype(np.float32)
            mid = len(yaw) // 2
            R_wl = rot_z(float(yaw[mid]))
        else:
            # A hand-held head: every firing has its own full orientation (the rings' vertical
            # offsets tilt with it).
            R_f, org = self._lidar_frames(t_ns[0] * 1e-9)
            d = np.einsum("nij,rnj->rni", R_f, dL)
            o = org[None] + zoff[..., None] * R_f[None, :, :, 2]
            dx, dy, dz = (np.ascontiguousarray(d[..., i], dtype=np.float32) for i in range(3))
            ox, oy, oz = (np.ascontiguousarray(o[..., i], dtype=np.float32) for i in range(3))
            shape = dx.shape
            mid = len(org) // 2
            R_wl = R_f[mid]
        t_mid = L.sector_mid_ns(sweep, sector) * 1e-9
        ac = np.deg2rad(L.cut_deg + SECTOR_DEG * (sector + 0.5)) + 0.0
        zp = np.array([np.cos(ac), -np.sin(ac), 0.0])
        yp = np.array([0.0, 0.0, -1.0])
        R_pl = np.stack([np.cross(yp, zp), yp, zp])
        # Per-ray origins move with the robot within the sector: pad the culling rectangles.
        grid = RayGrid(
            dx,
            dy,
            dz,
            ox,
            oy,
            oz,
            R_pl @ R_wl.T,
            org[mid],
            pad=1 if static else 3,
            margin_m=0.03 if static else 0.15,
        )
        buf = cast_into(
            HitBuffer.empty(shape), grid, self._static_prims, self._static_ids, self._static_bounds
        )
        people = self.spec.scene.people
        for k, p in enumerate(people):
            prims, _ = p.primitives(t_mid)
            cast_batched(buf, grid, prims, [PERSON_ID0 + 100 * k + j for j in range(len(prims))])
        is_person = buf.ids >= PERSON_ID0
        sid = np.clip(buf.ids, 0, len(self._tables["reflectivity"]) - 1)
        owner = np.where(is_person, (buf.ids - PERSON_ID0) // 100, -1)
        refl_people = np.array([p.spec.reflectivity for p in people] + [0.0], np.float32)
        refl = np.where(is_person, refl_people[owner], self._tables["reflectivity"][sid])
        drop = np.where(is_person, 0.0, self._tables["dropout"][sid])
        rng = np.random.default_rng([self.seed, _STREAM_LIDAR, sweep + (1 << 20), sector])
        r, intensity, keep = L.measure(buf.t.astype(np.float64), refl, drop, rng)
        if self._weather.active:
            w_rng = np.random.default_rng([self.seed, _STREAM_WEATHER, sweep + (1 << 20), sector])
            r, intensity, keep, medium = self._weather.lidar(
                r, refl, keep, intensity, w_rng, L.min_range_m
            )
            owner = np.where(medium, -1, owner)
        rr = r[keep]
        d = dL[keep]
        pts = np.empty(int(keep.sum()), POINT_DTYPE)
        pts["x"] = rr * d[:, 0]
        pts["y"] = rr * d[:, 1]
        pts["z"] = rr * d[:, 2] + np.broadcast_to(zoff, shape)[keep]
        pts["intensity"] = intensity[keep]
        pts["ring"] = np.broadcast_to(np.arange(16)[:, None], shape)[keep]
        pts["t_ns"] = t_ns[keep]
        pts["label"] = owner[keep]
        pts = pts[np.argsort(pts["t_ns"], kind="stable")]
        self._sector_cache[key] = pts
        if len(self._sector_cache) > 64:
            self._sector_cache.pop(next(iter(self._sector_cache)))
        return pts

    def pass_cloud(self, sweep: int, full: bool = False) -> PointCloud:
        """One sweep as a :class:`PointCloud`: its camera-field sectors, or all when ``full``."""
        sectors = range(N_SECTORS) if full else self.fov_sectors
        pts = np.concatenate([self.lidar_sector(sweep, j) for j in sectors])
        L = self.rig.lidar
        stamp = int(pts["t_ns"][0]) if len(pts) else int(L.t0_ns + sweep * L.sweep_ns)
        xyz = np.stack([pts["x"], pts["y"], pts["z"]], -1)
        return PointCloud(
            xyz,
            pts["intensity"].copy(),
            pts["ring"].astype(np.int16),
            (pts["t_ns"] - stamp) * 1e-9,
            stamp,
        )

    def _deskew(self, xyz: np.ndarray, dt_ns: np.ndarray, t_ns: int) -> np.ndarray:
        """Points in the LiDAR frame at their firing times → the LiDAR frame at ``t_ns``.

        ``p' = T_world_lidar(t)⁻¹ · T_world_lidar(t_i) · p`` with the robot's true planar pose;
        the same operation as ``convert.sync``'s deskew, done in closed form for a planar pose
        (that one interpolates general 3-D rotations, ~50× slower for 5,000 firing times); a
        hand-held head's full poses are applied as matrices.
        """
        if self._hand is not None:
            R_i, o_i = self._lidar_frames((t_ns + dt_ns) * 1e-9)
            R_n, o_n = self._lidar_frames(np.array([t_ns * 1e-9]))
            w = np.einsum("nij,nj->ni", R_i, xyz.astype(np.float64)) + (o_i - o_n[0])
            return (w @ R_n[0]).astype(np.float32)  # R_nᵀ · w
        yaw_i, org_i = self._lidar_poses((t_ns + dt_ns) * 1e-9)
        yaw_f, org_f = self._lidar_poses(np.array([t_ns * 1e-9]))
        c, s_ = np.cos(yaw_i), np.sin(yaw_i)
        x, y = xyz[:, 0].astype(np.float64), xyz[:, 1].astype(np.float64)
        rx = c * x - s_ * y + org_i[:, 0] - org_f[0, 0]
        ry = s_ * x + c * y + org_i[:, 1] - org_f[0, 1]
        cf, sf = np.cos(yaw_f[0]), np.sin(yaw_f[0])
        out = np.empty(xyz.shape, np.float32)
        out[:, 0] = cf * rx + sf * ry
        out[:, 1] = -sf * rx + cf * ry
        out[:, 2] = xyz[:, 2] + org_i[:, 2] - org_f[0, 2]
        return out

    def synced(self, indices: list[int]) -> Iterator[SyncedPoints]:
        """LiDAR points paired with frames ``indices`` (increasing) by the project's sync code."""
        L = self.rig.lidar
        t = np.array([self.frame_t_ns(i) for i in indices], dtype=np.int64)
        s0 = int(np.floor((t[0] - L.sweep_ns / 2 - L.t0_ns) / L.sweep_ns)) - 1

        def clouds() -> Iterator[PointCloud]:
            s = s0
            while True:
                yield self.pass_cloud(s)
                s += 1

        # Deskewing is done in frame() (planar, closed form), so no trajectory here.
        return sync_points(t, clouds(), rotation_period_ns=round(L.sweep_ns))

    # -- frames ------------------------------------------------------------------------------------
    def frame_t_ns(self, index: int) -> int:
        return round(index * 1e9 / self.rig.fps)

    def thermal_frame(self, index: int) -> SimFrame:
        """Frame ``index`` without the LiDAR (empty ``depth_m`` and points): camera only."""
        return self._camera_frame(index)[0]

    def _lagged(self, cam: dict, t_s: float) -> np.ndarray:
        """Radiance with the bolometer's lag (``sim.motion_blur``): the static scene streaked
        by the camera's rotation, each person by their motion relative to the camera."""
        tau = self.rig.thermal.time_constant_ms * 1e-3
        L = cam["L"]
        if tau <= 0:
            return L
        cam_model = self.camera
        T_wc = cam["T_wc"]
        T_cw = T_wc.inverse()
        if self._still:
            T_cw0, d_cam = T_cw, np.zeros(2)
        else:
            T_cw0 = self.T_world_cam(t_s - tau).inverse()
            # Where the scene point now at the image centre (20 m out) was imaged τ ago.
            far = T_wc.apply(np.array([[0.0, 0.0, 20.0]]))
            uv0, _ = cam_model.project(T_cw0.apply(far))
            centre = np.array([cam_model.cx, cam_model.cy])
            d_cam = centre - uv0[0] if np.isfinite(uv0).all() else np.zeros(2)
        people = self.spec.scene.people
        posed = cam["posed"]
        layers = []
        if people:
            # Each person's torso centre now and τ ago (the body moved with its floor position).
            now = np.array([prims[2].center for prims, _ in posed])
            shift = [
                (b.x - pose.x, b.y - pose.y, 0.0)
                for (_, pose), b in zip(
                    posed, (p.trajectory.pose(t_s - tau) for p in people), strict=True
                )
            ]
            uv1, _ = cam_model.project(T_cw.apply(now), min_z=0.1)
            uv0, _ = cam_model.project(T_cw0.apply(now + np.array(shift)), min_z=0.1)
            moves = (uv1 - uv0) - d_cam
            fast = np.isfinite(moves).all(1) & (np.hypot(*moves.T) >= motion_blur.MIN_STREAK_PX)
            if fast.any():
                ids = cam["ids"]
                owner = np.where(ids >= PERSON_ID0, (ids - PERSON_ID0) // 100, -1)
                layers = [(owner == k, moves[k]) for k in np.flatnonzero(fast)]
        return motion_blur.apply(L, d_cam, layers, cam["behind"])

    def _camera_frame(self, index: int) -> tuple[SimFrame, dict]:
        t_ns = self.frame_t_ns(index)
        t_s = t_ns * 1e-9
        cam = self.render_camera(t_s)
        # A generator per frame (not one per sequence): frame i is the same whether or not the
        # frames before it were rendered, which keeps random access and --rgb runs identical.
        rng = np.random.default_rng([self.seed, _STREAM_FRAME, index])
        tir = self.rig.thermal.counts(self._lagged(cam, t_s), self._fpn, self._vig, rng)
        vis = cam["vis"]
        n_vis, n_alone = int(vis.sum()), cam["alone_px"]
        posed = cam["posed"]
        T_wc = cam["T_wc"]
        box = np.full(4, np.nan)
        frac = 0.0
        xyz = np.full(3, np.nan)
        if posed:
            torso = posed[0][0][2]
            xyz = T_wc.inverse().apply(np.asarray(torso.center))
            if n_alone:
                frac = n_vis / n_alone * self._in_view_fraction(posed[0][0], T_wc)
        # Under 10 % visible the target counts as absent (benchmark convention: a sliver of a
        # sleeve is not a trackable target, and trackers should be scored for saying so).
        if n_vis and frac >= 0.1:
            rows = np.flatnonzero(vis.any(axis=1))
            cols = np.flatnonzero(vis.any(axis=0))
            box = np.array(
                [cols[0], rows[0], cols[-1] + 1 - cols[0], rows[-1] + 1 - rows[0]], dtype=np.float64
            )
        H, W = tir.shape
        f = SimFrame(
            index,
            t_ns,
            tir,
            None if self._agc is None else self._agc(tir),
            np.zeros((H, W), np.float32),
            cam["depth"],
            cam["ids"],
            box,
            float(frac),
            n_vis,
            n_alone,
            xyz,
            cam["temp"],
            np.zeros((0, 3), np.float32),
            np.zeros(0, np.int64),
        )
        return f, cam

    def frame(self, index: int, synced: SyncedPoints | None = None) -> SimFrame:
        """Render frame ``index`` (any order; the AGC adapts in call order)."""
        f, cam = self._camera_frame(index)
        t_ns = f.t_ns
        if synced is None:
            synced = next(iter(self.synced([index])))
        xyz_l = synced.xyz
        if not self._still and len(xyz_l):
            xyz_l = self._deskew(xyz_l, synced.dt_ns, t_ns)
        depth = cloud_to_depth(xyz_l, self.camera, self.T_cam_lidar, self.depth_options).depth_m
        if self.rgb_lighting is not None:
            from .rgb import render_rgb

            f.rgb = render_rgb(
                self, cam, self.rgb_lighting, np.random.default_rng([self.seed, _STREAM_RGB, index])
            )
        f.depth_m = depth.astype(np.float32)
        f.lidar_xyz = np.asarray(xyz_l, np.float32)
        f.lidar_dt_ns = synced.dt_ns
        return f

    def frames(self, n_frames: int, start: int = 0) -> Iterator[SimFrame]:
        """Frames ``start..n_frames-1`` in order (the LiDAR is cast once per sweep).

        A later ``start`` gives the same frames as the whole run (the sweeps around ``start``
        are cast again), so chunks of a sequence can be rendered apart (``sim.parallel``).
        """
        idx = list(range(start, n_frames))
        if not idx:
            return
        for i, sp in zip(idx, self.synced(idx), strict=True):
            yield self.frame(i, sp)

    def sweeps(self, n_frames: int) -> Iterator[tuple[int, np.ndarray]]:
        """Full 360° sweeps covering the frames' time span: ``(sweep index, points)``."""
        L = self.rig.lidar
        t_last = self.frame_t_ns(n_frames - 1)
        s0 = int(np.floor((0 - 50_000_000 - L.t0_ns) / L.sweep_ns))
        s1 = int(np.floor((t_last + 50_000_000 - L.t0_ns) / L.sweep_ns))
        for s in range(s0, s1 + 1):
            yield s, np.concatenate([self.lidar_sector(s, j) for j in range(N_SECTORS)])
