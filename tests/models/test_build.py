"""The model config schema (``config/model.py``) as ``build_model`` consumes it."""

from __future__ import annotations

import dataclasses

import pytest

from tirdtrack.config.loader import load_config
from tirdtrack.config.model import (
    HeadConfig,
    ModelConfig,
    TransformerConfig,
    model_config_from_dict,
    model_config_to_dict,
)
from tirdtrack.models import official_stark_config

from .models_tiny import CONFIGS


@pytest.mark.parametrize(("name", "st"), [("stark_s50", False), ("stark_st50", True)])
def test_official_yaml_equals_code(name: str, st: bool) -> None:
    assert load_config(CONFIGS / f"{name}.yaml").model == official_stark_config(st)


def test_dict_round_trip_and_unknown_keys() -> None:
    cfg = load_config(CONFIGS / "rgbd_fast.yaml").model
    data = model_config_to_dict(cfg)
    assert data["modalities"] == ["rgb", "depth"] and data["backbone"]["trainable"] == ["all"]
    assert model_config_from_dict(data) == cfg
    with pytest.raises(ValueError, match=r"model\.head: unknown key 'chanels'; did you mean 'ch"):
        model_config_from_dict({"head": {"chanels": 8}})
    # the one typed coercion: JSON/YAML strings and lists become the annotated types
    typed = model_config_from_dict({"search_size": "128", "modalities": ["tir"]})
    assert typed.search_size == 128 and typed.modalities == ("tir",)
    with pytest.raises(ValueError, match=r"model\.search_size: expected an int"):
        model_config_from_dict({"search_size": "big"})


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"modalities": ("tir", "tir")}, "distinct"),
        ({"modalities": ("lidar",)}, "distinct"),
        ({"input_layer": "copy"}, "input_layer"),
        ({"search_size": 100}, "multiple of 16"),
        ({"num_templates": 0}, "num_templates"),
        ({"transformer": TransformerConfig(d_model=30, nhead=4)}, "divisible"),
        ({"head": HeadConfig(merge="max")}, "merge"),
        ({"head": HeadConfig(channels=12)}, "multiple of 8"),
    ],
)
def test_invalid_configs_fail_early(change: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(ModelConfig(), **change)


@pytest.mark.parametrize(
    ("name", "extra"),
    [
        ("tird_fast", ()),
        ("rgbd_fast", ("model.input_layer=replicate",)),
        ("stark_st50", ()),
        (
            "tird_fast",
            (
                "model.encoding.depth_valid_channel=true",
                "model.head.merge=gate",
                "model.adapter_hidden=8",
            ),
        ),
    ],
)
def test_build_model_maps_every_config_field(name: str, extra: tuple[str, ...]) -> None:
    from torch import nn

    from tirdtrack.models import build_model
    from tirdtrack.models.heads import CenterHead, CornerHead
    from tirdtrack.models.net import AdaptationLayer, ChannelReplicate

    from .models_tiny import tiny_config

    cfg = tiny_config(name, *extra)
    net = build_model(cfg)
    assert net.modalities == cfg.modalities and net.num_templates == cfg.num_templates
    assert (net.template_size, net.search_size) == (cfg.template_size, cfg.search_size)
    assert (net.template_factor, net.search_factor) == (cfg.template_factor, cfg.search_factor)
    assert net.stride == cfg.stride and net.d_model == cfg.transformer.d_model
    head = CenterHead if cfg.head.type == "center" else CornerHead
    assert type(net.box_head) is head and net.has_score_head == cfg.head.score_head
    assert net.merge.mode == cfg.head.merge and len(net.transformer.encoder.layers) == (
        cfg.transformer.enc_layers
    )
    for m in cfg.modalities:
        stream = net.streams[m]
        assert stream.backbone.name == cfg.backbone.name
        want = {"adapter": AdaptationLayer, "replicate": ChannelReplicate}[cfg.input_layer]
        assert type(stream.adapter) is (nn.Identity if m == "rgb" else want)
        channels = (
            3 if m == "rgb" else 2 if m == "depth" and cfg.encoding.depth_valid_channel else 1
        )
        assert net.in_channels[m] == channels
        if isinstance(stream.adapter, AdaptationLayer):
            # the layer itself takes the encoded channels, to the configured hidden width
            conv = stream.adapter.conv1
            assert (conv.in_channels, conv.out_channels) == (channels, cfg.adapter_hidden)
    # one stream per modality, none extra
    assert sorted(net.streams) == sorted(cfg.modalities)
    if isinstance(net.box_head, CornerHead):
        assert net.box_head.offset == cfg.head.corner_offset and net.box_head.stride == cfg.stride
