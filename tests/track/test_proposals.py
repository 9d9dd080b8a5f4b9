"""Thermal person proposals: hand-built frames with known blobs, depths and heights."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tirdtrack.core.camera import PinholeCamera
from tirdtrack.track.proposals import Proposal, choose_proposal, thermal_proposals

W, H = 256, 192
#: fy chosen so a 30 px tall person at 3 m is 1.6 m tall (30 * 3 / 56.25)
CAMERA = PinholeCamera(56.25, 56.25, W / 2, H / 2, W, H)


def _room(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    tir = 7000.0 + 20.0 * rng.standard_normal((H, W))
    depth = np.zeros((H, W), np.float32)
    depth[::4] = 8.0  # a sparse wall at 8 m
    return tir, depth


def _person(tir, depth, x, y, w, h, d, heat=800.0):
    """A warm rectangle whose LiDAR returns (the wall's scan lines) come back from ``d``."""
    tir[y : y + h, x : x + w] += heat
    region = depth[y : y + h, x : x + w]
    region[region > 0] = d


def _near(box, want) -> None:
    # a noise pixel above the threshold that touches a body may widen its box by one pixel
    np.testing.assert_allclose(box, want, atol=1.0)


def test_two_people_are_found_with_their_boxes_and_depths_and_a_radiator_is_not() -> None:
    tir, depth = _room()
    _person(tir, depth, 40, 60, 12, 30, 3.0)  # 1.6 m tall at 3 m
    _person(tir, depth, 180, 70, 8, 18, 5.0)  # 18 * 5 / 56.25 = 1.6 m at 5 m
    tir[150:158, 100:140] += 900.0  # a wide, low radiator: aspect 0.2
    props = thermal_proposals(tir, depth, CAMERA, blur_px=0.0, k_low=3.0)
    assert len(props) == 2
    by_x = sorted(props, key=lambda p: p.box_xywh[0])
    _near(by_x[0].box_xywh, [40, 60, 12, 30])
    _near(by_x[1].box_xywh, [180, 70, 8, 18])
    # localize's body centre: the surface + 0.1 m
    assert by_x[0].depth_m == pytest.approx(3.1, abs=0.05)
    assert by_x[1].depth_m == pytest.approx(5.1, abs=0.05)
    assert all(0 < p.score <= 1 for p in props)
    # 800 counts over a 20-count noise: about 40 robust spreads
    assert by_x[0].contrast == pytest.approx(40.0, rel=0.15)


def test_without_depth_the_proposals_keep_their_boxes_and_have_nan_depth() -> None:
    tir, _ = _room()
    _person(tir, np.zeros((H, W), np.float32), 40, 60, 12, 30, 3.0)
    props = thermal_proposals(tir, blur_px=0.0, k_low=3.0)
    assert len(props) == 1 and math.isnan(props[0].depth_m)
    _near(props[0].box_xywh, [40, 60, 12, 30])


def test_a_warm_blob_of_implausible_metric_height_scores_lower() -> None:
    tir, depth = _room()
    _person(tir, depth, 40, 60, 12, 30, 3.0)  # 1.6 m
    _person(tir, depth, 120, 60, 12, 30, 0.8)  # the same pixels at 0.8 m: a 0.43 m object
    props = thermal_proposals(tir, depth, CAMERA, blur_px=0.0, k_low=3.0)
    near = min(props, key=lambda p: p.depth_m)
    far = max(props, key=lambda p: p.depth_m)
    # body centre at 0.9 m: 30 * 0.9 / 56.25 = 0.48 m tall, log(0.48 / 1.6) / 0.4 = -3.0
    # sigmas: a factor exp(-4.5) = 0.011 below the plausible one
    assert near.score == pytest.approx(0.0108 * far.score, rel=0.1)


def test_body_fragments_merge_at_one_depth_but_not_across_depths() -> None:
    tir, depth = _room()
    # head (8 x 8) 3 rows above a torso (12 x 22): the 3 x 3 closing does not bridge 3 rows
    _person(tir, depth, 42, 60, 8, 8, 3.0)
    _person(tir, depth, 40, 71, 12, 22, 3.0)
    props = thermal_proposals(tir, depth, CAMERA, blur_px=0.0, k_low=3.0)
    assert len(props) == 1
    _near(props[0].box_xywh, [40, 60, 12, 33])
    tir, depth = _room()
    _person(tir, depth, 42, 60, 8, 8, 6.0)  # the "head" is something 3 m further away
    _person(tir, depth, 40, 71, 12, 22, 3.0)
    props = thermal_proposals(tir, depth, CAMERA, blur_px=0.0, k_low=3.0)
    torso = max(props, key=lambda p: p.box_xywh[3])
    _near(torso.box_xywh, [40, 71, 12, 22])


def test_a_cool_body_is_grown_from_its_warm_head_by_hysteresis() -> None:
    tir, depth = _room()
    # clothing 2.25 noise spreads above the room (45 / 20), skin 40 spreads
    _person(tir, depth, 40, 68, 12, 40, 3.0, heat=45.0)
    _person(tir, depth, 43, 60, 6, 8, 3.0)
    props = thermal_proposals(tir, depth, CAMERA, blur_px=0.0)  # k_low 1.5
    body = max(props, key=lambda p: p.box_xywh[3])
    np.testing.assert_allclose(body.box_xywh, [40, 60, 12, 48], atol=2.0)
    heads = thermal_proposals(tir, blur_px=0.0, k_low=3.0)
    assert max(p.box_xywh[3] for p in heads) <= 9  # a single threshold finds the head only
    # ... and the LiDAR returns at the head's depth grow it over the body, down to where a
    # 2.1 m person's feet would be: 2.1 * 56.25 / 3.1 = 38 px below the top (the returns are
    # on every 4th row, the last one inside at row 96)
    grown = thermal_proposals(tir, depth, CAMERA, blur_px=0.0, k_low=3.0)
    np.testing.assert_allclose(grown[0].box_xywh, [40, 60, 12, 37], atol=1.0)


def test_a_uniform_frame_has_no_proposals() -> None:
    assert thermal_proposals(np.full((H, W), 7000, np.uint16)) == []


def test_agc_frames_with_three_channels_are_read() -> None:
    tir, _ = _room()
    _person(tir, np.zeros((H, W), np.float32), 40, 60, 12, 30, 3.0)
    u8 = np.clip((tir - 6900) / 4, 0, 255).astype(np.uint8)
    props = thermal_proposals(np.dstack([u8] * 3), blur_px=0.0, k_low=3.0)
    assert len(props) == 1
    _near(props[0].box_xywh, [40, 60, 12, 30])
    with pytest.raises(ValueError, match="thermal frame must be"):
        thermal_proposals(np.zeros((2, 3, 4, 5)))


def _p(x: float, w: float, h: float, depth: float, score: float = 0.9) -> Proposal:
    return Proposal(np.array([x, 50.0, w, h]), score, depth)


def test_choose_nearest_center_largest() -> None:
    props = [_p(10, 10, 30, 5.0), _p(120, 12, 30, 4.0), _p(200, 20, 50, 6.0)]
    assert choose_proposal(props, "nearest", (W, H)) is props[1]
    assert choose_proposal(props, "center", (W, H)) is props[1]  # centre x 126 vs 128
    assert choose_proposal(props, "largest", (W, H)) is props[2]
    # without depth, "nearest" falls back to the tallest box
    flat = [_p(10, 10, 30, math.nan), _p(120, 12, 40, math.nan)]
    assert choose_proposal(flat, "nearest", (W, H)) is flat[1]
    # a depth beats no depth; low-scoring proposals compete only when nothing else does
    mixed = [_p(10, 10, 60, math.nan), _p(120, 12, 30, 7.0), _p(200, 12, 30, 2.0, score=0.05)]
    assert choose_proposal(mixed, "nearest", (W, H)) is mixed[1]
    assert choose_proposal([mixed[2]], "nearest", (W, H)) is mixed[2]
    assert choose_proposal([], "center", (W, H)) is None
    with pytest.raises(ValueError, match="init mode must be one of nearest, center, largest"):
        choose_proposal(props, "closest", (W, H))
