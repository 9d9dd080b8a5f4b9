"""NetTracker: map-back round trip, an untrained tiny model, template update and lost handling."""

from __future__ import annotations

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
from tirdtrack.core.sequence import Frame, Sequence
from tirdtrack.models import build_model, save_checkpoint
from tirdtrack.models.output import SearchOutput
from tirdtrack.track.net_tracker import DEPTH_GROWTH_M, DEPTH_WINDOW_FLOOR, NetTracker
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
    stride, feature_size, dynamic_slot = 16, 4, None

    def __init__(self) -> None:
        super().__init__()
        self.answer = np.zeros(4)
        self.searches: list[dict] = []

    def encode_template(self, template, mask=None):
        return SimpleNamespace(template=template)

    def search(self, cache, search, mask=None):
        self.searches.append(search)
        cx, cy, w, h = self.answer
        box = torch.tensor([[cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2]], dtype=torch.float32)
        return SearchOutput(boxes_xyxy=box, score_logits=torch.tensor([4.0]))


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
    # track settings given as options are checked by the schema, and the message names them
    cfg = tiny_config()
    path = save_checkpoint(tmp_path / "tiny.pt", build_model(cfg), cfg, {})
    with pytest.raises(ValueError, match="depth_window_m: expected a float, got 'abc'"):
        build_tracker(TrackerSpec("net", path, options={"depth_window_m": "abc"}))
    with pytest.raises(ValueError, match=r"window_influence must be in \[0, 1\]"):
        build_tracker(TrackerSpec("net", path, options={"window_influence": 3}))
    with pytest.raises(ValueError, match="tracker options: unknown key 'bogus'"):
        build_tracker(TrackerSpec("net", path, options={"bogus": 1}))
    tracker = build_tracker(
        TrackerSpec("net", path, options={"depth_window_m": 2, "rgb_source": "rgb"})
    )
    assert isinstance(tracker, NetTracker) and tracker.depth_window_m == 2.0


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


class HeatNet(OracleNet):
    """A centre-head stand-in: a heat map the test sets, decoded by the real ``SearchOutput``, so
    the tracker's window (Hanning × depth) decides which peak wins."""

    def __init__(self, heat: np.ndarray) -> None:
        super().__init__()
        self.heat = torch.tensor(heat, dtype=torch.float32)[None]  # (1, 4, 4) probabilities

    def search(self, cache, search, mask=None):
        side = self.heat.shape[-1]
        logits = torch.logit(self.heat)
        size = torch.full((1, 2, side, side), 0.25)  # a quarter of the crop
        offset = torch.full((1, 2, side, side), 0.5)  # cell centres
        return SearchOutput(center_logits=logits, size_map=size, offset_map=offset)


def _two_range_frame() -> Frame:
    """96 x 72 depth: 3 m left of x = 48, 6 m right of it; no returns in x 16-32, y 4-20; and
    image x 40-48, y 36-52 at 6 m (half of one 16-px cell of the crop below)."""
    depth = np.full((H, W), 3.0, np.float32)
    depth[:, 48:] = 6.0
    depth[4:20, 16:32] = 0.0
    depth[36:52, 40:48] = 6.0
    return Frame(0, tir=np.full((H, W), 7000, np.uint16), depth_m=depth)


def test_depth_window_weights_each_cell_by_its_share_of_returns_at_the_target_depth() -> None:
    enc = InputEncoding(tir_min=6500.0, tir_max=8500.0)
    tracker = NetTracker(HeatNet(np.full((4, 4), 0.5)), enc, depth_window_m=0.5)
    frame = _two_range_frame()
    # a 16 x 16 box centred on (48, 36), search factor 4: a 64-px crop at scale 1, x 16-80,
    # y 4-68, i.e. 4 x 4 cells of 16 px; the target (box x 24-40 on the 3 m side) at 3.1 m
    tracker.initialize(frame, np.array([24.0, 28.0, 16.0, 16.0]), blob_meta("two", 1))
    assert tracker._target_depth == pytest.approx(3.1)  # the 3 m surface + 0.1 m body half-depth
    params = crop_params(np.array([40.0, 28.0, 16.0, 16.0]), 4.0, 64)
    assert (params.x1, params.y1, params.crop_size) == (16, 4, 64)
    weights = tracker._depth_weights(frame, params).numpy()
    f = DEPTH_WINDOW_FLOOR
    expected = np.array(
        [
            [1.0, 1.0, f, f],  # cell (0, 0) has no returns: no opinion
            [1.0, 1.0, f, f],
            [1.0, f + (1 - f) * 0.5, f, f],  # half its returns at 6 m
            [1.0, 1.0, f, f],
        ]
    )
    np.testing.assert_allclose(weights, expected, rtol=1e-6)


def test_depth_window_picks_the_peak_at_the_targets_range_over_a_nearer_twin() -> None:
    enc = InputEncoding(tir_min=6500.0, tir_max=8500.0)
    frame = _two_range_frame()
    heat = np.full((4, 4), 0.01)
    heat[1, 0] = 0.8  # the target, at 3 m, off-centre
    heat[1, 2] = 0.8  # a twin of the same temperature at 6 m, nearer the centre of the crop
    meta = blob_meta("two", 2)
    start = np.array([40.0, 28.0, 16.0, 16.0])  # search crop x 16-80, y 4-68 as above
    picks = {}
    for d in (0.0, 1.0):
        tracker = NetTracker(HeatNet(heat), enc, clip_margin_px=0.0, depth_window_m=d)
        tracker.initialize(frame, start, meta)
        tracker._target_depth = 3.1  # as if followed there (the start box straddles both)
        picks[d] = tracker.track(frame).box_xywh
    # cell (1, c) centre in the crop: (16 c + 8, 24); box 16 x 16 (a quarter of 64 px)
    np.testing.assert_allclose(picks[0.0], [16 + 40 - 8, 4 + 24 - 8, 16, 16])  # Hanning: the twin
    np.testing.assert_allclose(picks[1.0], [16 + 8 - 8, 4 + 24 - 8, 16, 16])  # depth: the target


def test_followed_depth_ignores_boxes_at_another_range_until_the_tolerance_grows() -> None:
    enc = InputEncoding(tir_min=6500.0, tir_max=8500.0)
    frame = _two_range_frame()
    net = OracleNet()
    tracker = NetTracker(net, enc, clip_margin_px=0.0, depth_window_m=0.45)
    target = np.array([56.0, 28.0, 16.0, 16.0])  # on the 6 m side
    tracker.initialize(frame, target, blob_meta("two", 40))
    assert tracker._target_depth == pytest.approx(6.1)
    near = np.array([20.0, 52.0, 16.0, 16.0])  # on the 3 m side, 3 m nearer
    assert DEPTH_GROWTH_M == 0.1
    taken = None
    for k in range(1, 40):
        params = crop_params(tracker._state, net.search_factor, net.search_size)
        net.answer = xywh_to_cxcywh(box_to_crop(near, params)) / net.search_size
        tracker.track(frame)  # the box moves there (a window never holds), the depth does not
        if tracker._target_depth != pytest.approx(6.1):
            taken = k
            break
    # a new depth is taken once 0.45 + 0.1 k >= 3.0: on the 26th frame (k counts from 1)
    assert taken == 26 and tracker._target_depth == pytest.approx(3.1)
    with pytest.raises(ValueError, match="depth_window_m"):
        NetTracker(net, enc, depth_window_m=-1.0)
    with pytest.raises(ValueError, match="depth_window_m"):
        TrackConfig(depth_window_m=float("nan"))
    assert track_options(TrackConfig(depth_window_m=1.0))["depth_window_m"] == 1.0


def test_reported_range_follows_the_target_depth_not_the_nearest_surface() -> None:
    from tirdtrack.track.localize import localize

    enc = InputEncoding(tir_min=6500.0, tir_max=8500.0)
    frame = _two_range_frame()
    meta = blob_meta("two", 2)
    straddle = np.array([40.0, 20.0, 16.0, 14.0])  # half on the 3 m side, half on the 6 m side
    nearest = localize(straddle, frame.depth_m, meta.camera)
    behind = localize(straddle, frame.depth_m, meta.camera, prior_depth_m=6.1)
    assert nearest.depth_m == pytest.approx(3.1) and behind.depth_m == pytest.approx(6.1)
    ranges = {}
    for d in (0.0, 1.0):
        net = OracleNet()
        tracker = NetTracker(net, enc, clip_margin_px=0.0, depth_window_m=d)
        tracker.initialize(frame, np.array([56.0, 20.0, 16.0, 14.0]), meta)  # at 6 m
        params = crop_params(tracker._state, net.search_factor, net.search_size)
        net.answer = xywh_to_cxcywh(box_to_crop(straddle, params)) / net.search_size
        ranges[d] = tracker.track(frame).range_m
    # without a followed depth the range is the nearer surface's (an occluder's); with it, the
    # target's behind it
    assert ranges[0.0] == pytest.approx(nearest.range_m)
    assert ranges[1.0] == pytest.approx(behind.range_m)


def test_depth_window_reuses_the_depth_streams_crop_and_gets_the_same_weights() -> None:
    torch.manual_seed(0)
    cfg = tiny_config(head=HeadConfig(channels=16, type="center"), num_templates=1)
    tracker = NetTracker(build_model(cfg), cfg.encoding, "cpu", depth_window_m=1.0)
    seq = blob_sequence(3)
    tracker.initialize(seq.frame(0), seq.gt_xywh[0], seq.meta)
    tracker.track(seq.frame(1))
    params, crops = tracker._crops
    assert params is not None and "depth" in crops  # the TIR-D model cropped depth itself
    reused = tracker._depth_weights(seq.frame(1), params)
    tracker._crops = (None, {})
    fresh = tracker._depth_weights(seq.frame(1), params)
    assert reused is not None and fresh is not None
    torch.testing.assert_close(reused, fresh)
    assert float(fresh.min()) >= DEPTH_WINDOW_FLOOR and float(fresh.max()) <= 1.0


def test_net_tracker_settings_come_from_one_track_config() -> None:
    import dataclasses

    torch.manual_seed(0)
    cfg = tiny_config(num_templates=1)
    net = build_model(cfg)
    # keywords and a TrackConfig are the same settings: keywords override the config's fields
    base = TrackConfig(update_interval=7, lost_threshold=0.2, widen_factor=1.5)
    tracker = NetTracker(net, cfg.encoding, "cpu", base, lost_threshold=0.05)
    assert tracker.config == dataclasses.replace(base, lost_threshold=0.05)
    assert (tracker.update_interval, tracker.lost_threshold, tracker.widen_factor) == (7, 0.05, 1.5)
    # every field reaches the tracker by name (the option map the registry and CLI use)
    opts = track_options(TrackConfig(depth_window_m=0.5, rgb_source="tir"))
    assert set(opts) == {f.name for f in dataclasses.fields(TrackConfig)}
    assert NetTracker(net, cfg.encoding, "cpu", **opts).config == TrackConfig(
        depth_window_m=0.5, rgb_source="tir"
    )
    # raw command-line strings are coerced by the annotations; unknown names are rejected
    assert NetTracker(net, cfg.encoding, update_interval="25").update_interval == 25
    with pytest.raises(ValueError, match="net tracker: unknown key 'lost_treshold'; did you mean"):
        NetTracker(net, cfg.encoding, lost_treshold=0.1)


def test_a_depth_map_of_another_size_stops_with_the_frame_and_both_shapes() -> None:
    enc = InputEncoding(tir_min=6500.0, tir_max=8500.0)
    good = _two_range_frame()
    bad = Frame(1, tir=good.tir, depth_m=np.zeros((H // 2, W // 2), np.float32))
    tracker = NetTracker(OracleNet(), enc, depth_window_m=1.0)
    box = np.array([24.0, 28.0, 16.0, 16.0])
    with pytest.raises(ValueError, match=r"frame 1: depth map has shape \(36, 48\).*72 x 96"):
        tracker.initialize(bad, box, blob_meta("two", 2))
    tracker.initialize(good, box, blob_meta("two", 2))
    with pytest.raises(ValueError, match=r"frame 1: depth map has shape \(36, 48\)"):
        tracker.track(bad)
    assert tracker.track(Frame(2, tir=good.tir, depth_m=good.depth_m)).box_xywh.shape == (4,)


def test_tird_with_optional_depth_tracks_thermal_only_and_lidar_dropouts(caplog) -> None:
    torch.manual_seed(0)
    cfg = tiny_config(
        head=HeadConfig(channels=16, type="center"),
        num_templates=1,
        optional_modalities=("depth",),
    )
    net = build_model(cfg).eval()
    gt, tir, depth = blob_world(12)
    thermal = Sequence(blob_meta("thermal", 12), gt, {"tir": tir.__getitem__})
    # a model without optional modalities refuses thermal-only frames, naming what it lacks
    strict = build_model(tiny_config(head=HeadConfig(channels=16, type="center"), num_templates=1))
    with pytest.raises(ValueError, match=r"lacks \['depth'\]"):
        track_sequence(NetTracker(strict, cfg.encoding, "cpu"), thermal)
    with caplog.at_level("WARNING", logger="tirdtrack.track.net_tracker"):
        res = track_sequence(NetTracker(net, cfg.encoding, "cpu", lost_threshold=0.0), thermal)
    assert np.all(np.isfinite(res.boxes_xywh))
    notes = [r for r in caplog.records if "tracking on without it" in r.getMessage()]
    assert len(notes) == 1 and "thermal: frame 0 has no depth" in notes[0].getMessage()
    # frames whose depth is all zero (a LiDAR dropout) give the same boxes as frames without depth
    dropped = [np.zeros_like(d) for d in depth]
    blank = Sequence(
        blob_meta("blank", 12), gt, {"tir": tir.__getitem__, "depth": dropped.__getitem__}
    )
    res_blank = track_sequence(NetTracker(net, cfg.encoding, "cpu", lost_threshold=0.0), blank)
    np.testing.assert_allclose(res_blank.boxes_xywh, res.boxes_xywh, atol=1e-4)
    # and with depth present the network reads it (different heat maps, so a different score)
    full = Sequence(blob_meta("full", 12), gt, {"tir": tir.__getitem__, "depth": depth.__getitem__})
    res_full = track_sequence(NetTracker(net, cfg.encoding, "cpu", lost_threshold=0.0), full)
    assert not np.allclose(res_full.confidence[1:], res.confidence[1:])
