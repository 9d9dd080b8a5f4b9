"""The ONNX Runtime backend tracks like the torch network: same boxes, scores and ranges."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from tirdtrack.demo import shipped_model
from tirdtrack.io.dataset import open_sequence
from tirdtrack.models import build_model
from tirdtrack.models.checkpoint import safetensors_track_config
from tirdtrack.models.onnx_export import export_onnx, onnx_paths
from tirdtrack.track.calibration import record_feeds
from tirdtrack.track.net_tracker import NetTracker
from tirdtrack.track.onnx_backend import OnnxTrackerNet
from tirdtrack.track.registry import TrackerSpec, build_tracker
from tirdtrack.track.runner import track_sequence

from .blobworld import blob_sequence, tiny_config

pytest.importorskip("onnxruntime")
torch.set_num_threads(1)


@pytest.mark.slow
def test_shipped_tird_onnx_tracks_a_simulated_sequence_like_pytorch(
    shipped_onnx: Path, sim_crossing: Path
) -> None:
    seq = open_sequence(sim_crossing)
    ref_tracker = build_tracker(TrackerSpec("net", shipped_model("tird_fast")))
    ref = track_sequence(ref_tracker, seq)
    tracker = build_tracker(TrackerSpec("net", shipped_onnx, options={"threads": 1}))
    assert isinstance(tracker, NetTracker) and isinstance(tracker.net, OnnxTrackerNet)
    # the carried track config reached the tracker (what the shipped model's JSON records)
    carried = safetensors_track_config(shipped_model("tird_fast"))
    assert tracker.config == ref_tracker.config
    assert tracker.depth_window_m == carried.get("depth_window_m", 0.0)
    got = track_sequence(tracker, seq)
    assert np.abs(got.boxes_xywh - ref.boxes_xywh).max() <= 0.5
    assert np.abs(got.confidence - ref.confidence).max() <= 1e-3
    # the range comes from the same boxes and the same followed depth
    np.testing.assert_allclose(got.range_m, ref.range_m, atol=0.05, equal_nan=True)
    # the target was really tracked (not two backends agreeing on a lost state)
    assert np.isfinite(ref.range_m[1:]).mean() > 0.8


def _tiny_stark_st():
    from tests.models.models_tiny import tiny_config

    return tiny_config("stark_st50")


def test_corner_head_score_head_and_template_update_match_torch(tmp_path: Path) -> None:
    """STARK-ST family: corner head, score head, two template slots, dynamic updates."""
    cfg = _tiny_stark_st()
    torch.manual_seed(0)
    net = build_model(cfg).eval()
    path = export_onnx(tmp_path / "st.onnx", net, cfg).search
    seq = blob_sequence(10)
    opts = {"update_interval": 2, "update_threshold": 0.0, "lost_threshold": 0.0}
    # an RGB model on thermal data: the rgb stream reads the TIR frame as grey
    ref_tracker = NetTracker(net, cfg.encoding, rgb_source="tir", **opts)
    onnx_net = OnnxTrackerNet(path, threads=1)
    assert onnx_net.num_templates == 2 and onnx_net.has_score_head
    assert not onnx_net.has_center_head
    got_tracker = NetTracker(onnx_net, cfg.encoding, rgb_source="tir", **opts)
    ref = track_sequence(ref_tracker, seq)
    got = track_sequence(got_tracker, seq)
    np.testing.assert_allclose(got.boxes_xywh, ref.boxes_xywh, atol=0.05)
    np.testing.assert_allclose(got.confidence, ref.confidence, atol=1e-4)
    # slot 1 really was replaced: the cache slots differ after the updates
    cache = got_tracker._cache
    assert not np.array_equal(cache.tokens[0], cache.tokens[1])


def test_centre_head_window_decoded_as_torch_does(tmp_path: Path) -> None:
    from tests.models.models_tiny import tiny_config as tiny_model_config

    cfg = tiny_model_config("tird_fast")
    torch.manual_seed(1)
    net = build_model(cfg).eval()
    path = export_onnx(tmp_path / "tird.onnx", net, cfg).search
    onnx_net = OnnxTrackerNet(path, threads=1)
    g = torch.Generator().manual_seed(3)
    z = {m: torch.rand(1, net.in_channels[m], 32, 32, generator=g) for m in net.modalities}
    x = {m: torch.rand(1, net.in_channels[m], 64, 64, generator=g) for m in net.modalities}
    mask = torch.zeros(1, 64, 64, dtype=torch.bool)
    mask[:, :, :9] = True  # a padded left border
    window = torch.rand(4, 4, generator=g)
    with torch.inference_mode():
        ref_out = net.search(net.encode_template(z), x, mask)
    got_out = onnx_net.search(onnx_net.encode_template(z), x, mask)
    ref, got = ref_out.as_dict(), got_out.as_dict()
    for key in ("boxes", "boxes_xyxy", "score_logits", "center_logits", "size_map"):
        torch.testing.assert_close(got[key], ref[key], atol=1e-4, rtol=1e-4)
    # the tracker's window is applied by the one decode, on both backends
    ref_c, got_c = ref_out.decode(window), got_out.decode(window)
    torch.testing.assert_close(got_c.boxes_cxcywh_norm, ref_c.boxes_cxcywh_norm, atol=1e-4, rtol=0)
    torch.testing.assert_close(got_c.scores, ref_c.scores, atol=1e-4, rtol=0)


def test_static_calibration_records_the_tracker_feeds(tmp_path: Path) -> None:
    cfg = tiny_config(modalities=("tir",), num_templates=1)
    net = build_model(cfg).eval()
    path = export_onnx(tmp_path / "t.onnx", net, cfg, {"lost_threshold": 0.0}).search
    feeds = record_feeds(path, [blob_sequence(6)], max_search=3)
    assert len(feeds["template"]) == 1 and len(feeds["search"]) == 3
    assert set(feeds["search"][0]) == {"z_tokens", "z_pos", "z_token_mask", "x_tir", "x_mask"}
    assert feeds["search"][0]["x_tir"].shape == (1, 1, 64, 64)


def test_missing_template_graph_is_named(tmp_path: Path) -> None:
    cfg = tiny_config(modalities=("tir",), num_templates=1)
    paths = export_onnx(tmp_path / "t.onnx", build_model(cfg), cfg)
    meta = json.loads(paths.meta.read_text())
    assert meta["format"] == "tirdtrack-onnx"
    paths.template.unlink()
    with pytest.raises(ValueError, match=r"t\.template\.onnx is missing"):
        OnnxTrackerNet(paths.search)
    assert onnx_paths(paths.search).meta == paths.meta
