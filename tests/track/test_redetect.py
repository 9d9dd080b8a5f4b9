"""Long-term tracking: calibration, second peaks, distractor memory, re-detection in NetTracker."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from tirdtrack.config.model import InputEncoding
from tirdtrack.config.schema import TrackConfig
from tirdtrack.core.boxes import box_iou
from tirdtrack.core.sequence import Frame
from tirdtrack.models.output import SearchOutput
from tirdtrack.track.net_tracker import NetTracker
from tirdtrack.track.proposals import Proposal
from tirdtrack.track.redetect import DistractorMemory, LongTerm, PresenceCalibration, secondary_peak

from .blobworld import CAMERA, H, W, blob_meta

ENC = InputEncoding(tir_min=6500.0, tir_max=8500.0)


def test_calibration_interpolates_between_knots_and_clamps() -> None:
    cal = PresenceCalibration((0.0, 0.0, 0.2, 0.5, 1.0, 1.0))
    assert cal(0.1) == pytest.approx(0.25)
    assert cal(0.6) == pytest.approx(0.75)
    assert cal(-1.0) == 0.0 and cal(2.0) == 1.0
    assert PresenceCalibration()(0.37) == 0.37
    for bad, msg in (
        ((0.0, 0.1), "even number"),
        ((0.0, 0.1, 0.5), "even number"),
        ((0.5, 0.1, 0.2, 0.4), "x must increase"),
        ((0.0, 0.5, 1.0, 0.4), "must not decrease"),
        ((0.0, 0.0, 1.0, 1.5), "in \\[0, 1\\]"),
    ):
        with pytest.raises(ValueError, match=msg):
            PresenceCalibration(bad)
    with pytest.raises(ValueError, match="score_calibration needs an even number"):
        TrackConfig(score_calibration=(0.1, 0.2, 0.3))
    with pytest.raises(ValueError, match="redetect_k must be >= 1"):
        TrackConfig(redetect_k=0)


def test_secondary_peak_ignores_the_first_peaks_neighbours() -> None:
    p = np.full((5, 5), 0.01)
    p[1, 1], p[1, 2], p[3, 4] = 0.8, 0.7, 0.4  # (1, 2) touches the first peak
    logits = np.log(p / (1 - p))
    assert secondary_peak(logits) == pytest.approx(0.4 / 0.8)
    assert secondary_peak(logits, min_cells=3) == pytest.approx(0.4 / 0.8)
    assert secondary_peak(logits, min_cells=4) == 0.0  # the whole map is the first peak's


def _prop(cx: float, depth: float, w: float = 10.0, h: float = 24.0) -> Proposal:
    return Proposal(np.array([cx - w / 2, 20.0, w, h]), 0.9, depth)


def test_distractor_memory_follows_the_others_and_skips_the_target() -> None:
    mem = DistractorMemory()
    target = np.array([10.0, 20.0, 10.0, 24.0])
    mem.update([_prop(15.0, 3.0), _prop(60.0, 5.0)], target)  # the first one is the target
    assert len(mem.tracks) == 1 and mem.tracks[0].depth_m == 5.0
    mem.update([_prop(15.0, 3.0), _prop(56.0, 5.0)], target)  # walking left at 4 px/frame
    np.testing.assert_allclose(mem.tracks[0].velocity, [-2.0, 0.0])  # half the new step
    box_there = np.array([49.0, 20.0, 10.0, 24.0])  # centre 54: the prediction 56 - 2
    assert mem.match(box_there, 5.0) == pytest.approx(math.exp(-0.5 * (2 / 13.0) ** 2), rel=1e-3)
    assert mem.match(box_there, 3.0) < 0.01  # same place, target's depth: not the distractor
    assert mem.match(np.array([0.0, 20.0, 10.0, 24.0])) < 0.01  # far away
    for _ in range(mem.max_age + 1):
        mem.update([], target)
    assert mem.tracks == []


def _walker_frame(i: int, cx: float | None) -> Frame:
    """96 x 72, noisy room at 7000 counts, a static warm box (+300) and a walker (+600, 10 x 24
    px at 3 m) centred at ``cx`` (absent when None); LiDAR rows every 6 px at 6 m."""
    rng = np.random.default_rng(i)
    img = 7000.0 + 30.0 * rng.standard_normal((H, W))
    img[50:60, 80:90] += 300.0
    depth = np.zeros((H, W), np.float32)
    depth[::6] = 6.0
    if cx is not None:
        x0 = int(cx - 5)
        img[22:46, x0 : x0 + 10] += 600.0
        region = depth[22:46, x0 : x0 + 10]
        region[region > 0] = 3.0
    return Frame(i, tir=np.clip(img, 0, 65535).astype(np.uint16), depth_m=depth)


class WarmNet(torch.nn.Module):
    """A stand-in network that "sees" the walker: boxes the encoded crop's pixels above 0.5
    (the walker at 0.55, not the warm box at 0.4, the room at 0.25) with logit +4, and answers
    logit -4 where the crop holds none."""

    modalities = ("tir",)
    template_size, search_size = 32, 64
    template_factor, search_factor = 2.0, 4.0
    num_templates = 1
    stride, feature_size, dynamic_slot = 16, 4, None

    def __init__(self) -> None:
        super().__init__()
        self.calls = 0

    def encode_template(self, template, mask=None):
        return SimpleNamespace()

    def search(self, cache, search, mask=None):
        self.calls += 1
        crop = search["tir"][0, 0].numpy()
        ys, xs = np.nonzero(crop > 0.5)
        s = crop.shape[0]
        if len(xs) < 10:
            xyxy = [0.4, 0.35, 0.6, 0.65]
            return SearchOutput(boxes_xyxy=torch.tensor([xyxy]), score_logits=torch.tensor([-4.0]))
        x0, x1, y0, y1 = xs.min(), xs.max() + 1, ys.min(), ys.max() + 1
        xyxy = [x0 / s, y0 / s, x1 / s, y1 / s]
        return SearchOutput(
            boxes_xyxy=torch.tensor([xyxy], dtype=torch.float32),
            score_logits=torch.tensor([4.0]),
        )


def _run(tracker: NetTracker, net: WarmNet) -> tuple[list[np.ndarray], list[int]]:
    """The walker at x = 15 for frames 0-5, gone for 6-11, back at x = 75 from frame 12 on."""
    centers = [15.0] * 6 + [None] * 6 + [75.0] * 10
    tracker.initialize(
        _walker_frame(0, 15.0), np.array([10.0, 22.0, 10.0, 24.0]), blob_meta("w", 22)
    )
    boxes, calls = [], []
    for i in range(1, len(centers)):
        before = net.calls
        boxes.append(tracker.track(_walker_frame(i, centers[i])).box_xywh)
        calls.append(net.calls - before)
    return boxes, calls


def test_without_redetection_the_walker_is_not_found_on_the_other_side() -> None:
    net = WarmNet()
    boxes, calls = _run(NetTracker(net, ENC, lost_threshold=0.5), net)
    assert boxes[-1][0] < 30  # still holding the last box on the left
    assert set(calls) == {1}


def test_redetection_finds_the_walker_across_the_frame_within_its_budget() -> None:
    net = WarmNet()
    tracker = NetTracker(
        net, ENC, lost_threshold=0.5, redetect=True, redetect_after=3, redetect_k=2
    )
    boxes, calls = _run(tracker, net)
    truth = np.array([70.0, 22.0, 10.0, 24.0])
    # lost from frame 6; back at frame 12, which is a re-detection frame (lost 6 >= 3)
    assert float(box_iou(boxes[11][None], truth[None])[0]) > 0.8  # crop resampling: < 1 px
    assert float(box_iou(boxes[-1][None], truth[None])[0]) > 0.8
    assert max(calls) <= 1 + 2  # the local step plus at most k verifications
    lt = tracker._longterm
    assert lt is not None and lt.recovered == 1 and lt.verified <= 2 * lt.redetections


def test_calibrated_score_is_reported_but_thresholds_stay_on_the_raw_score() -> None:
    net = WarmNet()
    cal = (0.0, 0.0, 0.5, 0.1, 1.0, 0.9)  # sigmoid(4) = 0.982 -> 0.871
    tracker = NetTracker(net, ENC, lost_threshold=0.5, score_calibration=cal)
    tracker.initialize(
        _walker_frame(0, 15.0), np.array([10.0, 22.0, 10.0, 24.0]), blob_meta("w", 2)
    )
    res = tracker.track(_walker_frame(1, 15.0))
    raw = 1 / (1 + math.exp(-4.0))
    assert res.score == pytest.approx(0.1 + (raw - 0.5) / 0.5 * 0.8)
    assert tracker._lost == 0  # 0.871 would pass 0.5 anyway; the raw 0.98 decided


def test_a_box_that_jumps_onto_a_remembered_distractor_counts_as_lost() -> None:
    lt = LongTerm(redetect=False, distractors=True)
    tracker = SimpleNamespace(camera=CAMERA)
    lt.reset(np.array([10.0, 22.0, 10.0, 24.0]), 3.1)
    assert lt.distractors is not None
    lt.distractors.update([_prop(60.0, 6.1)], np.array([10.0, 22.0, 10.0, 24.0]))
    depth = np.zeros((H, W), np.float32)
    depth[::6] = 6.0
    frame = Frame(1, tir=np.zeros((H, W), np.uint16), depth_m=depth)
    # the local box on the distractor (at 6 m, where the target was at 3.1 m): suspect
    assert lt.suspect(tracker, frame, np.array([55.0, 20.0, 10.0, 24.0]))
    # the box where the target was: not suspect
    assert not lt.suspect(tracker, frame, np.array([10.0, 22.0, 10.0, 24.0]))


def test_redetection_refuses_a_confirmed_candidate_at_another_range() -> None:
    net = WarmNet()
    tracker = NetTracker(net, ENC, lost_threshold=0.5, redetect=True, redetect_after=3)
    centers = [15.0] * 6 + [None] * 6 + [75.0] * 4
    meta = blob_meta("w", len(centers))
    tracker.initialize(_walker_frame(0, 15.0), np.array([10.0, 22.0, 10.0, 24.0]), meta)
    lt = tracker._longterm
    assert lt is not None
    for i in range(1, len(centers)):
        if i == 6:  # lost from here: as if the target had been at 6 m (the walker is at 3.1 m)
            lt.last_depth = 6.0
        box = tracker.track(_walker_frame(i, centers[i])).box_xywh
    assert box[0] < 30 and lt.recovered == 0 and lt.verified > 0


class CountNet(WarmNet):
    """Like ``WarmNet``, but its confidence grows with the warm area it sees: logit
    ``(n - 40) / 40`` for ``n`` warm crop pixels (a 16 x 6 warm strip: ~0.8, the walker: ~0.99)."""

    def search(self, cache, search, mask=None):
        out = super().search(cache, search, mask)
        n = int((search["tir"][0, 0].numpy() > 0.5).sum())
        return SearchOutput(boxes_xyxy=out.boxes_xyxy, score_logits=torch.tensor([(n - 40) / 40.0]))


def _strip_frame(i: int) -> Frame:
    """The walker at x = 75 and a warm 16 x 6 strip (no person: too flat to be proposed)."""
    frame = _walker_frame(i, 75.0)
    assert frame.tir is not None
    tir = frame.tir.astype(np.float64)
    tir[10:16, 10:26] += 600.0
    frame.tir = tir.astype(np.uint16)
    return frame


@pytest.mark.parametrize("redetect", [False, True])
def test_an_unsupported_confident_box_is_challenged_by_a_person_proposal(redetect: bool) -> None:
    net = CountNet()
    tracker = NetTracker(net, ENC, lost_threshold=0.1, redetect=redetect, redetect_after=3)
    strip = np.array([10.0, 10.0, 16.0, 6.0])
    tracker.initialize(_strip_frame(0), strip, blob_meta("s", 12))
    # support is checked on frames 5 and 10: unsupported for 5 frames at 5, challenged there
    for i in range(1, 12):
        box = tracker.track(_strip_frame(i)).box_xywh
    walker = np.array([70.0, 22.0, 10.0, 24.0])
    iou = float(box_iou(box[None], walker[None])[0])
    if redetect:
        assert iou > 0.8 and tracker._longterm is not None and tracker._longterm.recovered == 1
    else:
        assert iou == 0.0


def test_a_second_peak_or_a_distractor_beside_the_box_makes_a_frame_ambiguous() -> None:
    lt = LongTerm(redetect=False, distractors=True)
    box = np.array([10.0, 20.0, 10.0, 24.0])
    one = np.full((1, 6, 6), -6.0)
    one[0, 1, 1] = 2.0
    two = one.copy()
    two[0, 4, 4] = 1.5  # sigmoid 0.82 against 0.88: 0.93 of the first
    assert not lt.ambiguous({"center_logits": torch.tensor(one)}, box)
    assert lt.ambiguous({"center_logits": torch.tensor(two)}, box)
    assert lt.distractors is not None
    lt.distractors.update([_prop(40.0, 5.0)], box)  # a person 25 px from the box centre
    assert lt.ambiguous({}, box)
    lt.distractors.update([_prop(40.0, 5.0)], box)
    far = np.array([70.0, 20.0, 10.0, 24.0])
    assert not lt.ambiguous({}, far + np.array([10.0, 0, 0, 0]))
