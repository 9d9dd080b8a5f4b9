"""TrackerNet built from every config: shapes, template cache, masks, gradients, param groups."""

from __future__ import annotations

import pytest
import torch

from tirdtrack.config.model import ModelConfig
from tirdtrack.models import build_model

from .models_tiny import ALL_CONFIGS, inputs, tiny_config


@pytest.mark.parametrize("name", ALL_CONFIGS)
def test_output_shapes_every_config(name: str) -> None:
    cfg = tiny_config(name)
    net = build_model(cfg).eval()
    assert net.modalities == cfg.modalities
    assert (net.template_size, net.search_size) == (32, 64)
    assert (net.template_factor, net.search_factor) == (cfg.template_factor, cfg.search_factor)
    with torch.no_grad():
        out = net(inputs(net, 32), inputs(net, 64))
    assert out["boxes"].shape == (2, 4)
    assert bool(torch.isfinite(out["boxes"]).all())
    # a confidence comes from the score head, or from the centre head's peak
    assert net.has_score_head == cfg.head.score_head
    assert ("score_logits" in out) == (net.has_score_head or net.has_center_head)
    assert net.has_center_head == (cfg.head.type == "center") == ("center_logits" in out)
    if "score_logits" in out:
        assert out["score_logits"].shape == (2,)


def test_full_size_configs_declare_paper_geometry() -> None:
    fast = tiny_config("tird_fast", "model.template_size=64", "model.search_size=160")
    assert fast.modalities == ("tir", "depth") and fast.backbone.name == "mobilenet_v3_small"
    assert (fast.template_factor, fast.search_factor) == (2.0, 4.0)
    r50 = tiny_config(
        "tird_r50",
        "model.backbone.name=resnet50",
        "model.template_size=128",
        "model.search_size=320",
    )
    assert r50.transformer.enc_layers == 2 and r50.adapter_hidden == 16


def test_official_parameter_counts() -> None:
    assert sum(p.numel() for p in build_model(ModelConfig()).parameters()) == 28_095_554
    st = tiny_config(
        "stark_st50",
        *[
            f"model.{k}"
            for k in (
                "transformer.d_model=256",
                "transformer.nhead=8",
                "transformer.dim_feedforward=2048",
                "head.channels=256",
                "template_size=128",
                "search_size=320",
                "backbone.name=resnet50",
            )
        ],
    )
    assert sum(p.numel() for p in build_model(st).parameters()) == 28_227_395


def test_template_cache_equals_forward_and_st_slots() -> None:
    net = build_model(tiny_config("stark_st50")).eval()
    z, x = inputs(net, 32), inputs(net, 64)
    with torch.no_grad():
        full = net(z, x)
        cache = net.encode_template(z)
        cached = net.forward_search(cache, x)
        torch.testing.assert_close(cached["boxes"], full["boxes"])
        # (B, C, H, W) fills both slots = the official init (dynamic template := first).
        stacked = {m: torch.stack([z[m], z[m]], dim=1) for m in z}
        torch.testing.assert_close(net(stacked, x)["boxes"], full["boxes"])
        updated = net.update_template(cache, 1, inputs(net, 32, seed=5))
        assert updated.tokens[0] is cache.tokens[0]
        assert not torch.allclose(
            net.forward_search(updated, x)["score_logits"], full["score_logits"]
        )
    with pytest.raises(ValueError, match="slot"):
        net.update_template(cache, 2, z)


def test_masks_only_matter_where_padding_exists() -> None:
    net = build_model(tiny_config("tird_fast")).eval()
    z, x = inputs(net, 32), inputs(net, 64)
    with torch.no_grad():
        free = net(z, x)["boxes"]
        none_padded = net(
            z, x, torch.zeros(2, 32, 32, dtype=torch.bool), torch.zeros(2, 64, 64, dtype=torch.bool)
        )["boxes"]
        smask = torch.zeros(2, 64, 64, dtype=torch.bool)
        smask[:, :, 40:] = True
        padded = net(z, x, search_mask=smask)["boxes"]
    torch.testing.assert_close(none_padded, free)
    assert not torch.allclose(padded, free)


def test_gradients_reach_adapters_and_both_streams() -> None:
    net = build_model(tiny_config("tird_fast", "model.head.merge=gate")).train()
    out = net(inputs(net, 32), inputs(net, 64))
    (out["boxes"].sum() + out["score_logits"].sum()).backward()
    for m in ("tir", "depth"):
        stream = net.streams[m]
        assert stream.adapter.conv1.weight.grad.abs().sum() > 0
        grads = [p.grad for p in stream.backbone.parameters() if p.requires_grad]
        assert grads and all(g is not None for g in grads)
        assert sum(g.abs().sum() for g in grads) > 0
    assert net.modality_embed.weight.grad.abs().sum() > 0
    assert net.merge.proj.weight.grad.abs().sum() > 0


def test_channel_replication_and_depth_mask_channel() -> None:
    rep = build_model(tiny_config("stark_t_fast", "model.input_layer=replicate"))
    assert not list(rep.streams["tir"].adapter.parameters())
    with torch.no_grad():
        assert rep(inputs(rep, 32), inputs(rep, 64))["boxes"].shape == (2, 4)
    masked = build_model(tiny_config("stark_d_fast", "model.encoding.depth_valid_channel=true"))
    assert masked.in_channels["depth"] == 2
    assert masked.streams["depth"].adapter.conv1.weight.shape[1] == 2
    with pytest.raises(ValueError, match="replicate"):
        build_model(
            tiny_config(
                "stark_d_fast",
                "model.encoding.depth_valid_channel=true",
                "model.input_layer=replicate",
            )
        )


def test_input_checks() -> None:
    net = build_model(tiny_config("tird_fast"))
    z, x = inputs(net, 32), inputs(net, 64)
    with pytest.raises(ValueError, match="missing modalities"):
        net({"tir": z["tir"]}, x)
    with pytest.raises(ValueError, match="search"):
        net(z, {m: t[..., :48, :48] for m, t in x.items()})


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_cuda_matches_cpu() -> None:
    net = build_model(tiny_config("tird_fast")).eval()
    z, x = inputs(net, 32), inputs(net, 64)
    with torch.no_grad():
        cpu = net(z, x)
        gpu = net.cuda()({m: t.cuda() for m, t in z.items()}, {m: t.cuda() for m, t in x.items()})
    torch.testing.assert_close(gpu["boxes"].cpu(), cpu["boxes"], atol=1e-4, rtol=1e-4)


def test_the_network_exposes_stride_feature_size_and_dynamic_slot() -> None:
    st = build_model(tiny_config("stark_st50"))
    assert st.stride == st.streams["rgb"].backbone.stride == 16
    assert st.feature_size == 64 // 16 and st.dynamic_slot == 1
    fast = build_model(tiny_config("tird_fast"))
    assert fast.dynamic_slot is None and fast.feature_size == fast.search_size // fast.stride
