"""Weight transfer (paper §IV-D): intended tensors copied (by hash), new ones untouched."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
import torch
import torchvision

from tirdtrack.models import build_model, save_checkpoint, to_official_state_dict, transfer_weights

from .models_tiny import tiny_config


def _hash(t: torch.Tensor) -> str:
    return hashlib.sha256(t.detach().contiguous().numpy().tobytes()).hexdigest()


def _hashes(net: torch.nn.Module) -> dict[str, str]:
    return {k: _hash(v) for k, v in net.state_dict().items()}


#: The STARK heads (corner + score), whose tensor names these tests check by hand.
STARK_HEADS = ("model.head.type=corner", "model.head.score_head=true")


def _stark_t(tmp_path: Path, *overrides: str) -> tuple[Path, dict[str, str]]:
    torch.manual_seed(11)
    cfg = tiny_config("stark_t_fast", "model.transformer.enc_layers=3", *STARK_HEADS, *overrides)
    src = build_model(cfg)
    return save_checkpoint(tmp_path / "stark_t.pth", src, cfg), _hashes(src)


def test_thermal_transfer_into_both_streams(tmp_path: Path) -> None:
    path, src = _stark_t(tmp_path)
    torch.manual_seed(12)
    net = build_model(tiny_config("tird_fast", *STARK_HEADS))
    before = _hashes(net)
    report = transfer_weights(net, path)
    after = _hashes(net)
    loaded = dict(report.loaded)
    for name, value in after.items():
        if ".backbone." in name or ".proj." in name:
            # Both the TIR and the depth stream get the thermal stream's weights.
            source = name.replace("streams.depth.", "streams.tir.")
            assert value == src[source], name
            assert loaded[name] == source
    for name in (
        "transformer.encoder.layers.1.linear1.weight",
        "query_embed.weight",
        "box_head.conv1_tl.0.weight",
        "score_head.layers.2.weight",
    ):
        assert after[name] == src[name]
    # Fresh: adapters, modality embeddings (defaults), and the merge.
    for name in (
        "streams.tir.adapter.conv1.weight",
        "streams.depth.adapter.conv2.bias",
        "modality_embed.weight",
    ):
        assert after[name] == before[name] and name in report.new
    assert "transformer.encoder.layers.2.linear1.weight" in report.skipped  # source has 3 layers
    assert "streams.tir.adapter.conv1.weight" in report.skipped
    assert len(report.loaded) + len(report.new) == len(after)


def test_parts_select_what_moves(tmp_path: Path) -> None:
    path, src = _stark_t(tmp_path)
    net = build_model(tiny_config("tird_fast", *STARK_HEADS))
    before = _hashes(net)
    transfer_weights(net, path, parts=("backbone", "adapter"))
    after = _hashes(net)
    assert after["streams.depth.adapter.conv1.weight"] == src["streams.tir.adapter.conv1.weight"]
    assert after["streams.tir.proj.weight"] == before["streams.tir.proj.weight"]
    assert after["box_head.conv5_tl.weight"] == before["box_head.conv5_tl.weight"]
    with pytest.raises(ValueError, match="unknown parts"):
        transfer_weights(net, path, parts=("everything",))


def test_shape_mismatch_is_refused_naming_tensors(tmp_path: Path) -> None:
    path, _ = _stark_t(tmp_path, "model.transformer.d_model=48", "model.transformer.nhead=2")
    net = build_model(tiny_config("tird_fast"))
    before = _hashes(net)
    with pytest.raises(ValueError, match=r"streams\.tir\.proj\.weight.*shapes differ"):
        transfer_weights(net, path)
    assert _hashes(net) == before  # nothing half-copied


def test_rgb_transfer_from_official_format(tmp_path: Path) -> None:
    torch.manual_seed(13)
    rgb = build_model(tiny_config("stark_s50"))
    path = tmp_path / "STARKS_ep0500.pth.tar"
    torch.save({"net": to_official_state_dict(rgb), "net_type": "STARKS"}, path)
    net = build_model(tiny_config("tird_r50"))
    report = transfer_weights(net, path)
    src, after = _hashes(rgb), _hashes(net)
    for m in ("tir", "depth"):
        key = f"streams.{m}.backbone.body.layer3.0.conv2.weight"
        assert after[key] == src["streams.rgb.backbone.body.layer3.0.conv2.weight"]
    assert after["transformer.decoder.norm.weight"] == src["transformer.decoder.norm.weight"]
    assert "official" in report.source


def test_torchvision_imagenet_file(tmp_path: Path) -> None:
    torch.manual_seed(14)
    tv = torchvision.models.resnet18(weights=None)
    path = tmp_path / "resnet18.pth"
    torch.save(tv.state_dict(), path)
    net = build_model(tiny_config("tird_r50"))
    before = _hashes(net)
    report = transfer_weights(net, path)
    after = _hashes(net)
    for m in ("tir", "depth"):
        assert after[f"streams.{m}.backbone.body.conv1.weight"] == _hash(tv.conv1.weight)
        assert after[f"streams.{m}.backbone.body.layer2.1.bn2.running_var"] == _hash(
            tv.layer2[1].bn2.running_var
        )
        assert after[f"streams.{m}.proj.weight"] == before[f"streams.{m}.proj.weight"]
    assert "fc.weight" in report.skipped and "layer4.0.conv1.weight" in report.skipped
    mobile = torchvision.models.mobilenet_v3_small(weights=None)
    mpath = tmp_path / "mnv3.pth"
    torch.save(mobile.state_dict(), mpath)
    fast = build_model(tiny_config("tird_fast"))
    transfer_weights(fast, mpath)
    assert _hashes(fast)["streams.depth.backbone.body.4.block.0.0.weight"] == _hash(
        mobile.features[4].block[0][0].weight
    )


def test_fresh_and_bad_sources(tmp_path: Path) -> None:
    net = build_model(tiny_config("tird_fast"))
    report = transfer_weights(net, None)
    assert not report.loaded and len(report.new) == len(net.state_dict())
    with pytest.raises(FileNotFoundError):
        transfer_weights(net, tmp_path / "none.pth")
    junk = tmp_path / "junk.pth"
    junk.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match=r"junk\.pth"):
        transfer_weights(net, junk)
    two = tmp_path / "two.pth"
    cfg = tiny_config("tird_fast")
    save_checkpoint(two, build_model(cfg), cfg)
    with pytest.raises(ValueError, match="source_stream"):
        transfer_weights(net, two)
    transfer_weights(net, two, source_stream="depth")


def test_streams_select_which_streams_are_filled(tmp_path: Path) -> None:
    """The depth-branch ablation: TIR stream from the thermal model, depth stream as built."""
    path, src = _stark_t(tmp_path)
    torch.manual_seed(12)
    net = build_model(tiny_config("tird_fast", *STARK_HEADS))
    before = _hashes(net)
    report = transfer_weights(net, path, streams=("tir",))
    after = _hashes(net)
    name = "streams.depth.backbone.body.0.0.weight"
    assert name in after, sorted(after)[:5]
    for n in after:
        if n.startswith("streams.depth."):
            assert after[n] == before[n] and n in report.new, n
        elif n.startswith("streams.tir.backbone.") or n.startswith("streams.tir.proj."):
            assert after[n] == src[n], n
    # The shared parts still move.
    assert after["query_embed.weight"] == src["query_embed.weight"]
    with pytest.raises(ValueError, match=r"streams \['rgb'\] are not in the model"):
        transfer_weights(net, path, streams=("rgb",))
