"""NanoTrack trunk import: exact parity with the original code's outputs, transfer, adapter init."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from tirdtrack.models import build_model, transfer_weights
from tirdtrack.models.nanotrack import NanoTrackTrunk, init_grey_adapter, read_nanotrack_trunk
from tirdtrack.models.net import AdaptationLayer

from .models_tiny import tiny_config


@pytest.fixture(scope="module")
def nanotrack_dir(shared_data: Path) -> Path:
    d = shared_data.parent / "models" / "nanotrack"
    if not d.is_dir():
        pytest.skip(f"NanoTrack weights not found at {d}")
    return d


@pytest.mark.parametrize("version", [1, 2, 3])
def test_trunk_matches_the_original_outputs(nanotrack_dir: Path, version: int) -> None:
    ref = torch.load(nanotrack_dir / "reference_outputs.pt", weights_only=True)
    state, name = read_nanotrack_trunk(nanotrack_dir / f"nanotrackv{version}.pth")
    assert name == ("nanotrack_v3" if version == 3 else "nanotrack")
    trunk = NanoTrackTrunk(name).eval()
    trunk.load_state_dict(state, strict=True)  # every tensor maps, name for name
    with torch.no_grad():
        for size in (127, 255):
            out = trunk(ref[f"x{size}"])
            expected = ref[f"nanotrackv{version}_x{size}"]
            assert out.shape == expected.shape
            assert float((out - expected).abs().max()) <= 1e-4


def test_torchvision_style_blocks_do_not_match(nanotrack_dir: Path) -> None:
    # the two computational differences matter: with torchvision's BN eps the outputs drift
    ref = torch.load(nanotrack_dir / "reference_outputs.pt", weights_only=True)
    state, name = read_nanotrack_trunk(nanotrack_dir / "nanotrackv2.pth")
    trunk = NanoTrackTrunk(name).eval()
    trunk.load_state_dict(state)
    for m in trunk.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            m.eps = 1e-3
    with torch.no_grad():
        diff = float((trunk(ref["x127"]) - ref["nanotrackv2_x127"]).abs().max())
    assert diff > 1e-2


def test_v3_keeps_stride_16() -> None:
    trunk = NanoTrackTrunk("nanotrack_v3").eval()
    with torch.no_grad():
        out = trunk(torch.zeros(1, 3, 160, 160))
    assert out.shape == (1, 96, 10, 10)
    assert NanoTrackTrunk("nanotrack")(torch.zeros(1, 3, 64, 64)).shape == (1, 48, 4, 4)


def test_transfer_fills_every_stream_and_greys_the_adapters(nanotrack_dir: Path) -> None:
    cfg = tiny_config("tird_nano")
    net = build_model(cfg)
    head_before = net.box_head.state_dict()["ctr.0.0.weight"].clone()
    report = transfer_weights(net, nanotrack_dir / "nanotrackv2.pth")
    state, _ = read_nanotrack_trunk(nanotrack_dir / "nanotrackv2.pth")
    sd = net.state_dict()
    for m in ("tir", "depth"):
        for k, v in state.items():
            assert torch.equal(sd[f"streams.{m}.backbone.body.{k}"], v), (m, k)
    assert len(report.loaded) == 2 * len(state)
    assert not report.skipped
    # the head is not NanoTrack's: untouched
    assert torch.equal(net.box_head.state_dict()["ctr.0.0.weight"], head_before)
    # adapters start as grey replication: a [0, 1] image comes out as 255 x image in 3 channels
    x = torch.rand(2, 1, 16, 16)
    with torch.no_grad():
        y = net.streams["tir"].adapter(x)
    assert torch.allclose(y, 255.0 * x.expand(-1, 3, -1, -1), atol=1e-4)


def test_transfer_refuses_the_other_cut(nanotrack_dir: Path) -> None:
    net = build_model(tiny_config("stark_t_nano"))
    with pytest.raises(ValueError, match="nanotrack_v3"):
        transfer_weights(net, nanotrack_dir / "nanotrackv3.pth")


def test_grey_adapter_keeps_gradients_flowing() -> None:
    adapter = AdaptationLayer(1, 8)
    init_grey_adapter(adapter, scale=2.0)
    x = torch.rand(1, 1, 8, 8)
    adapter(x).sum().backward()
    # the 1x1 conv can learn from every hidden channel, not only the replicating one
    assert (adapter.conv2.weight.grad[:, 1:].abs().sum() > 0).item()


def test_not_a_nanotrack_file(tmp_path: Path) -> None:
    bad = tmp_path / "x.pth"
    torch.save({"state_dict": {"neck.w": torch.zeros(1)}}, bad)
    with pytest.raises(ValueError, match="no 'backbone"):
        read_nanotrack_trunk(bad)
    with pytest.raises(FileNotFoundError):
        read_nanotrack_trunk(tmp_path / "missing.pth")
