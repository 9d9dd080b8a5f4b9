"""Rigid transforms: composition, inversion, validation of rotations."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.core.transforms import RigidTransform, rot_x, rot_y, rot_z, validate_rotation


def test_apply_hand_value() -> None:
    T = RigidTransform(rot_z(np.pi / 2), [1.0, 0.0, 0.0])
    # (1,0,0) rotated 90° about z is (0,1,0), then shifted by (1,0,0).
    np.testing.assert_allclose(T.apply([1.0, 0.0, 0.0]), [1.0, 1.0, 0.0], atol=1e-12)


def test_compose_inverse_round_trip() -> None:
    rng = np.random.default_rng(0)
    A = RigidTransform(rot_x(0.3) @ rot_y(-1.1), rng.normal(size=3))
    Bt = RigidTransform(rot_z(2.0) @ rot_x(0.7), rng.normal(size=3))
    p = rng.normal(size=(50, 3))
    np.testing.assert_allclose((A @ Bt).apply(p), A.apply(Bt.apply(p)), atol=1e-12)
    np.testing.assert_allclose(A.inverse().apply(A.apply(p)), p, atol=1e-12)
    np.testing.assert_allclose((A @ A.inverse()).as_matrix(), np.eye(4), atol=1e-12)
    np.testing.assert_allclose(RigidTransform.from_matrix(A.as_matrix()).as_matrix(), A.as_matrix())
    np.testing.assert_allclose(RigidTransform.from_dict(A.to_dict()).as_matrix(), A.as_matrix())


def test_rejects_non_rotations() -> None:
    with pytest.raises(ValueError, match="not orthonormal"):
        validate_rotation(np.diag([1.0, 2.0, 1.0]))
    with pytest.raises(ValueError, match="reflection"):
        validate_rotation(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="3x3"):
        validate_rotation(np.eye(4))
    with pytest.raises(ValueError, match="NaN"):
        RigidTransform(np.full((3, 3), np.nan), np.zeros(3))
    with pytest.raises(ValueError, match="last row"):
        RigidTransform.from_matrix(np.ones((4, 4)))
    with pytest.raises(ValueError, match="translation"):
        RigidTransform(np.eye(3), [0.0, 1.0])
