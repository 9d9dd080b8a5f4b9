"""Rigid transforms in SE(3).

Naming: ``T_a_b`` maps points expressed in frame ``b`` into frame ``a`` (``p_a = T_a_b · p_b``), so
``T_cam_lidar`` takes LiDAR points into the camera frame and ``T_a_b ∘ T_b_c = T_a_c``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["RigidTransform", "rot_x", "rot_y", "rot_z", "rotation_error", "validate_rotation"]


def rotation_error(R: np.ndarray) -> float:
    """Largest absolute entry of ``RᵀR - I`` (0 for an exact rotation)."""
    R = np.asarray(R, dtype=np.float64)
    return float(np.max(np.abs(R.T @ R - np.eye(3))))


def validate_rotation(R: Any, tol: float = 1e-6, what: str = "rotation") -> np.ndarray:
    """Return ``R`` as a float64 3×3 array or raise ``ValueError`` explaining the fault.

    Checks shape, finiteness, orthonormality (``RᵀR = I`` within ``tol``) and ``det R = +1``
    (a reflection, det −1, is the typical symptom of a swapped axis in a hand-written calibration).
    """
    R = np.asarray(R, dtype=np.float64)
    if R.shape != (3, 3):
        raise ValueError(f"{what}: expected a 3x3 matrix, got shape {R.shape}")
    if not np.all(np.isfinite(R)):
        raise ValueError(f"{what}: contains NaN or infinite entries")
    err = rotation_error(R)
    if err > tol:
        raise ValueError(
            f"{what}: not orthonormal (max |RᵀR − I| = {err:.3g} > {tol:g}); "
            "a rotation's rows must be unit length and mutually perpendicular"
        )
    det = float(np.linalg.det(R))
    if det < 0:
        raise ValueError(
            f"{what}: det(R) = {det:.6f}, a reflection, not a rotation (two axes swapped?)"
        )
    return R


def rot_x(angle_rad: float) -> np.ndarray:
    """Rotation about x by ``angle_rad`` (right-handed)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=np.float64)


def rot_y(angle_rad: float) -> np.ndarray:
    """Rotation about y by ``angle_rad`` (right-handed)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.float64)


def rot_z(angle_rad: float) -> np.ndarray:
    """Rotation about z by ``angle_rad`` (right-handed)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.float64)


@dataclass(frozen=True)
class RigidTransform:
    """A proper rigid transform ``p' = R p + t``; ``R`` is validated on construction."""

    R: np.ndarray = field(default_factory=lambda: np.eye(3))
    t: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        R = validate_rotation(self.R)
        t = np.asarray(self.t, dtype=np.float64).reshape(-1)
        if t.shape != (3,) or not np.all(np.isfinite(t)):
            raise ValueError(f"translation: expected 3 finite values, got {self.t!r}")
        R.setflags(write=False)
        t.setflags(write=False)
        object.__setattr__(self, "R", R)
        object.__setattr__(self, "t", t)

    @classmethod
    def identity(cls) -> RigidTransform:
        return cls(np.eye(3), np.zeros(3))

    @classmethod
    def from_matrix(cls, T: Any, tol: float = 1e-6) -> RigidTransform:
        """From a 4×4 homogeneous or 3×4 ``[R | t]`` matrix."""
        T = np.asarray(T, dtype=np.float64)
        if T.shape == (4, 4):
            if not np.allclose(T[3], [0, 0, 0, 1], atol=tol):
                raise ValueError(f"4x4 transform: last row must be [0 0 0 1], got {T[3].tolist()}")
        elif T.shape != (3, 4):
            raise ValueError(f"transform: expected 4x4 or 3x4, got shape {T.shape}")
        validate_rotation(T[:3, :3], tol=tol)
        return cls(T[:3, :3], T[:3, 3])

    def as_matrix(self) -> np.ndarray:
        """4×4 homogeneous matrix."""
        T = np.eye(4)
        T[:3, :3] = self.R
        T[:3, 3] = self.t
        return T

    def inverse(self) -> RigidTransform:
        """``T⁻¹`` with ``R⁻¹ = Rᵀ`` and ``t⁻¹ = −Rᵀ t``."""
        return RigidTransform(self.R.T, -self.R.T @ self.t)

    def compose(self, other: RigidTransform) -> RigidTransform:
        """``self ∘ other`` (apply ``other`` first): ``T_a_b.compose(T_b_c) = T_a_c``."""
        return RigidTransform(self.R @ other.R, self.R @ other.t + self.t)

    def __matmul__(self, other: RigidTransform) -> RigidTransform:
        return self.compose(other)

    def apply(self, points: Any) -> np.ndarray:
        """Transform ``(N, 3)`` (or ``(3,)``) points; returns float64 of the same shape."""
        p = np.asarray(points, dtype=np.float64)
        if p.shape[-1] != 3:
            raise ValueError(f"points: last axis must be 3, got shape {p.shape}")
        return p @ self.R.T + self.t

    def to_dict(self) -> dict[str, list]:
        return {"R": self.R.tolist(), "t": self.t.tolist()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RigidTransform:
        return cls(np.asarray(d["R"], dtype=np.float64), np.asarray(d["t"], dtype=np.float64))
