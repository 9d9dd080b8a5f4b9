"""NetTracker: map-back round trip, an untrained tiny model, template update and lost handling."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from tirdtrack.config.model import (
    HeadConfig,
    InputEncoding,
)
from tirdtrack.config.schema import TrackConfig
from tirdtrack.core.boxes import xywh_to_cxcywh
from tirdtrack.core.crop import box_to_crop, crop_params
from tirdtrack.core.sequence import Sequence
from tirdtrack.models import build_model, save_checkpoint
from tirdtrack.track.net_tracker import DEPTH_GATE_GROWTH_M, NetTracker
from tirdtrack.track.registry import TrackerSpec, build_tracker, track_options
from tirdtrack.track.runner import track_sequence

from .blobworld import H, W, blob_meta, blob_sequence, blob_world, tiny_config

torch.set_num_threads(1)


class OracleNet(torch.nn.Module):
    """Stands in for a TrackerNet: returns whatever crop-normalised box the test sets."""

    modalities = ("tir",)
    template_size, search_size = 32, 64
    template_factor, search_factor = 2.0, 4.0
    num_templates = 1

    def __init__(self) -> None:
        super().__init__()
        self.answer = np.zeros(4)
        self.searches: list[dict] = []

    def encode_template(self, template, mask=None):
        return SimpleNamespace(template=template)

    def forward_search(self, cache, search, mask=None):
        self.searches.append(search)
        box = torch.tensor(self.answer, dtype=torch.float32)[None]
        return {"boxes": box, "score_logits": torch.tensor([4.0])}


def test_box_mapped_into_search_crop_and_back_is_unchanged() -> None:
    seq = blob_sequence(10)
    net = OracleNet()
    tracker = NetTracker(net, InputEncoding(tir_min=6500.0, tir_max=8500.0), clip_margin_px=0.0)
    tracker.initialize(seq.frame(0), seq.gt_xywh[0], seq.meta)
    state = seq.gt_xywh[0]
    for i in range(1, 10):
        params = crop_params(state, net.search_factor, net.search_size)
        net.answer = xywh_to_cxcywh(box_to_crop(seq.gt_xywh[i], params)) / net.search_size
        out = tracker.track(seq.frame(i))
        # float32 network output: exact to float32 resolution in crop units
        np.testing.assert_allclose(out.box_xywh, seq.gt_xywh[i], atol=1e-4)
        state = out.box_xywh
    assert net.searches[0]["tir"].shape == (1, 1, 64, 64)


def test_untrained_tiny_model_gives_finite_in_image_boxes() -> None:
    torch.manual_seed(0)
    cfg = tiny_config()
    tracker = NetTracker(
        build_model(cfg),
        cfg.encoding,
        "cpu",
        update_interval=3,
        update_threshold=0.0,
        lost_threshold=0.0,
    )
    seq = blob_sequence(8)
    res = track_sequence(tracker, seq)
    b = res.boxes_xywh
    assert np.all(np.isfinite(b)) and np.all(np.isfinite(res.confidence))
    assert np.all((res.confidence >= 0) & (res.confidence <= 1))
    assert (
        np.all(b[:, :2] >= 0) and np.all(b[:, 0] + b[:, 2] <= W) and np.all(b[:, 1] + b[:, 3] <= H)
    )
    assert np.all(b[:, 2:] > 0)


def test_template_update_replaces_the_dynamic_slot_only() -> None:
    torch.manual_seed(0)
    cfg = tiny_config()
    tracker = NetTracker(
        build_model(cfg), cfg.encoding, update_interval=2, update_threshold=0.0, lost_threshold=0.0
    )
    seq = blob_sequence(4)
    tracker.initialize(seq.frame(0), seq.gt_xywh[0], seq.meta)
    first = [t.clone() for t in tracker._cache.tokens]
    tracker.track(seq.frame(1))
    assert torch.equal(tracker._cache.tokens[1], first[1])  # frame 1: not an update frame
    tracker.track(seq.frame(2))
    assert torch.equal(tracker._cache.tokens[0], first[0])  # the initial template is kept
    assert not torch.equal(tracker._cache.tokens[1], first[1])


def test_degenerate_network_box_never_breaks_the_next_crop() -> None:
    seq = blob_sequence(4)
    net = OracleNet()
    net.answer = np.array([0.5, 0.5, -0.2, 0.0])  # an untrained corner head can invert corners
    tracker = NetTracker(net, InputEncoding(tir_min=6500.0, tir_max=8500.0), clip_margin_px=0.0)
    tracker.initialize(seq.frame(0), seq.gt_xywh[0], seq.meta)
    for i in range(1, 4):
        box = tracker.track(seq.frame(i)).box_xywh
        assert np.all(np.isfinite(box)) and box[2] >= 1.0 and box[3] >= 1.0


def test_lost_keeps_last_box_and_widens_search() -> None:
    torch.manual_seed(0)
    cfg = tiny_config()
    tracker = NetTracker(
        build_model(cfg), cfg.encoding, lost_threshold=1.01, widen_factor=1.5, max_search_factor=8.0
    )
    seq = blob_sequence(6)
    tracker.initialize(seq.frame(0), seq.gt_xywh[0], seq.meta)
    factors = []
    for i in range(1, 6):
        out = tracker.track(seq.frame(i))
        np.testing.assert_array_equal(out.box_xywh, seq.gt_xywh[0])
        assert out.score < 1.01
        factors.append(tracker.search_factor)
    assert factors == pytest.approx([7.5, 8.0, 8.0, 8.0, 8.0])


def test_registry_builds_net_from_checkpoint(tmp_path: Path) -> None:
    cfg = tiny_config()
    path = save_checkpoint(tmp_path / "tiny.pt", build_model(cfg), cfg, {})
    tracker = build_tracker(TrackerSpec("net", path, "cpu", {"update_interval": 5}))
    assert isinstance(tracker, NetTracker) and tracker.update_interval == 5
    assert tracker.modalities == ("tir", "depth")


def test_track_settings_come_from_the_checkpoint_then_options(tmp_path: Path) -> None:
    from tirdtrack.config import ExperimentConfig, TrackConfig

    cfg = tiny_config()
    exp = ExperimentConfig(model=cfg, track=TrackConfig(update_interval=7, widen_factor=1.3))
    path = save_checkpoint(tmp_path / "exp.pt", build_model(cfg), exp, {})
    tracker = build_tracker(TrackerSpec("net", path))
    assert (tracker.update_interval, tracker.widen_factor) == (7, 1.3)
    tracker = build_tracker(TrackerSpec("net", path, options={"widen_factor": 1.1}))
    assert (tracker.update_interval, tracker.widen_factor) == (7, 1.1)


def test_registry_builds_net_from_exported_safetensors(tmp_path: Path) -> None:
    from tirdtrack.models import export_safetensors

    cfg = tiny_config()
    path = export_safetensors(tmp_path / "tiny.safetensors", build_model(cfg), cfg)
    tracker = build_tracker(TrackerSpec("net", path))
    assert isinstance(tracker, NetTracker) and tracker.modalities == ("tir", "depth")
    assert tracker.lost_threshold == 0.3  # TrackConfig's default: the export carries none
    # the thresholds chosen with the model travel in the export (JSON and metadata alike)
    path = export_safetensors(
        tmp_path / "tuned.safetensors", build_model(cfg), cfg, {"lost_threshold": 0.05}
    )
    assert build_tracker(TrackerSpec("net", path)).lost_threshold == 0.05
    path.with_suffix(".json").unlink()
    assert build_tracker(TrackerSpec("net", path)).lost_threshold == 0.05


def test_registry_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown tracker"):
        build_tracker(TrackerSpec("siamfc"))
    with pytest.raises(FileNotFoundError, match="checkpoint not found"):
        build_tracker(TrackerSpec("net", tmp_path / "none.pt"))
    with pytest.raises(ValueError, match="needs a checkpoint"):
        build_tracker(TrackerSpec("net"))
    with pytest.raises(ValueError, match="bad options"):
        build_tracker(TrackerSpec("hotblob", options={"colour": 1}))


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_device_is_injected_and_cuda_matches_cpu() -> None:
    cfg = tiny_config()
    torch.manual_seed(0)
    net = build_model(cfg)
    seq = blob_sequence(6)
    # full fp32 on the GPU too, so the two devices differ only by summation order
    torch.backends.cudnn.allow_tf32 = False
    torch.backends.cuda.matmul.allow_tf32 = False
    boxes = {}
    for device in ("cpu", "cuda:0"):
        tracker = NetTracker(net, cfg.encoding, device, lost_threshold=0.0)
        assert next(tracker.net.parameters()).device.type == torch.device(device).type
        boxes[device] = track_sequence(tracker, seq).boxes_xywh
    np.testing.assert_allclose(boxes["cuda:0"], boxes["cpu"], atol=0.5)


def test_rgb_network_can_read_the_thermal_frame_as_its_colour_input() -> None:
    # the paper's RGB-D baselines ran on TIR-D data with the thermal image as colour input
    torch.manual_seed(0)
    cfg = tiny_config(name="tiny_rgbd", modalities=("rgb", "depth"), num_templates=1)
    net = build_model(cfg)
    tracker = NetTracker(net, cfg.encoding, "cpu", lost_threshold=0.0, rgb_source="tir")
    assert tracker.modalities == ("tir", "depth")
    res = track_sequence(tracker, blob_sequence(5))  # the blob world has no RGB at all
    assert np.all(np.isfinite(res.boxes_xywh))
    with pytest.raises(ValueError, match="rgb_source"):
        NetTracker(net, cfg.encoding, "cpu", rgb_source="depth")
    with pytest.raises(ValueError, match="lacks"):
        track_sequence(NetTracker(net, cfg.encoding, "cpu"), blob_sequence(3))


def test_center_head_tracker_uses_a_hanning_window() -> None:
    torch.manual_seed(0)
    cfg = tiny_config(head=HeadConfig(channels=16, type="center"), num_templates=1)
    net = build_model(cfg)
    on = NetTracker(net, cfg.encoding, "cpu", lost_threshold=0.0)
    off = NetTracker(net, cfg.encoding, "cpu", lost_threshold=0.0, window=False)
    assert on._window is not None and off._window is None
    side = cfg.search_size // 16
    assert on._window.shape == (side, side) and float(on._window.min()) > 0
    res = track_sequence(on, blob_sequence(5))
    assert np.all(np.isfinite(res.boxes_xywh)) and np.all(
        (res.confidence >= 0) & (res.confidence <= 1)
    )


def test_window_influence_blends_the_hanning_window_with_a_flat_one() -> None:
    torch.manual_seed(0)
    cfg = tiny_config(head=HeadConfig(channels=16, type="center"), num_templates=1)
    net = build_model(cfg)
    full = NetTracker(net, cfg.encoding, "cpu", window_influence=1.0)._window
    half = NetTracker(net, cfg.encoding, "cpu", window_influence=0.5)._window
    assert full is not None and half is not None
    # (1 - w) + w * hann: at w = 0.5 every weight is the mean of 1 and the full window's
    torch.testing.assert_close(half, 0.5 + 0.5 * full)
    assert float(half.max()) <= 1.0 and float(half.min()) >= 0.5
    assert NetTracker(net, cfg.encoding, "cpu", window_influence=0.0)._window is None
    with pytest.raises(ValueError, match="window_influence"):
        NetTracker(net, cfg.encoding, "cpu", window_influence=1.5)
    with pytest.raises(ValueError, match="window_influence"):
        TrackConfig(window_influence=-0.1)
    # the config key reaches the tracker through the one option map
    assert track_options(TrackConfig(window_influence=0.25))["window_influence"] == 0.25


def _still_world(n: int) -> Sequence:
    """The blob world's first frame, ``n`` times: the walker (3 m) stands before a wall (6 m)."""
    gt, tir, depth = blob_world(1)
    return Sequence(
        blob_meta("still", n),
        np.repeat(gt, n, axis=0),
        {"tir": lambda i: tir[0], "depth": lambda i: depth[0]},
    )


def _answer(net: OracleNet, tracker: NetTracker, box: np.ndarray) -> None:
    params = crop_params(tracker._state, net.search_factor, net.search_size)
    net.answer = xywh_to_cxcywh(box_to_crop(box, params)) / net.search_size


def test_depth_gate_holds_the_state_when_the_box_jumps_to_another_range() -> None:
    seq = _still_world(40)
    enc = InputEncoding(tir_min=6500.0, tir_max=8500.0)
    net = OracleNet()
    tracker = NetTracker(net, enc, clip_margin_px=0.0, lost_threshold=0.3, depth_gate_m=0.45)
    target = seq.gt_xywh[0]
    tracker.initialize(seq.frame(0), target, seq.meta)
    # localize: the walker's surface at 3 m + the 0.1 m body half-depth
    assert tracker._target_depth == pytest.approx(3.1)
    wall = target + np.array([25.0, 0.0, 0.0, 0.0])  # same size, on the wall behind (6 m)
    _answer(net, tracker, wall)
    out = tracker.track(seq.frame(1))
    np.testing.assert_allclose(out.box_xywh, target)  # held
    assert out.score == pytest.approx(0.3)  # capped at the lost threshold: "lost"
    _answer(net, tracker, target)
    out = tracker.track(seq.frame(2))
    np.testing.assert_allclose(out.box_xywh, target, atol=1e-4)
    assert out.score == pytest.approx(1 / (1 + math.exp(-4.0)))  # the network's own score
    # the tolerance grows by DEPTH_GATE_GROWTH_M per frame without a confirmed depth: the 3 m
    # jump passes once 0.45 + 0.1 k > 3.0, i.e. on the 26th wall frame (k counts from 1)
    assert DEPTH_GATE_GROWTH_M == 0.1
    held = 0
    for i in range(3, 40):
        _answer(net, tracker, wall)
        out = tracker.track(seq.frame(i))
        if not np.allclose(out.box_xywh, target, atol=1e-4):
            break
        held += 1
    assert held == 25
    np.testing.assert_allclose(out.box_xywh, wall, atol=1e-4)
    assert tracker._target_depth == pytest.approx(6.1)
    # without the gate the first wall box is taken at once
    free = NetTracker(OracleNet(), enc, clip_margin_px=0.0, lost_threshold=0.3)
    free.initialize(seq.frame(0), target, seq.meta)
    _answer(free.net, free, wall)
    np.testing.assert_allclose(free.track(seq.frame(1)).box_xywh, wall, atol=1e-4)
    with pytest.raises(ValueError, match="depth_gate_m"):
        NetTracker(net, enc, depth_gate_m=-1.0)
    with pytest.raises(ValueError, match="depth_gate_m"):
        TrackConfig(depth_gate_m=float("nan"))


def test_depth_gate_accepts_boxes_without_depth_and_frames_without_a_camera() -> None:
    seq = _still_world(3)
    enc = InputEncoding(tir_min=6500.0, tir_max=8500.0)
    net = OracleNet()
    tracker = NetTracker(net, enc, clip_margin_px=0.0, depth_gate_m=0.45)
    target = seq.gt_xywh[0]
    tracker.initialize(seq.frame(0), target, seq.meta)
    # a box between the LiDAR scan lines (rows 0, 6, 12, ...) holds no depth: nothing to judge
    gap = np.array([40.0, 1.0, 10.0, 4.0])
    _answer(net, tracker, gap)
    np.testing.assert_allclose(tracker.track(seq.frame(1)).box_xywh, gap, atol=1e-4)
    assert tracker._target_depth == pytest.approx(3.1)  # kept
    # no camera in the meta: no localisation, the gate is open
    blind = NetTracker(OracleNet(), enc, clip_margin_px=0.0, depth_gate_m=0.45)
    blind.initialize(seq.frame(0), target, None)
    wall = target + np.array([25.0, 0.0, 0.0, 0.0])
    _answer(blind.net, blind, wall)
    np.testing.assert_allclose(blind.track(seq.frame(1)).box_xywh, wall, atol=1e-4)
