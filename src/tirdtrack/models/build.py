"""``build_model``: the one map from ``ModelConfig`` to constructor arguments, and ``summarize``.

(The paper's differential learning rate splits parameters in ``train.optim.param_groups``.)"""

from __future__ import annotations

from torch import nn

from tirdtrack.config.model import ModelConfig
from tirdtrack.core.modalities import modality_spec
from tirdtrack.core.modality import input_channels

from .backbone import build_backbone
from .heads import CenterHead, CornerHead, ScoreHead, SearchMerge
from .net import AdaptationLayer, ChannelReplicate, Stream, TrackerNet
from .transformer import Transformer

__all__ = ["build_model", "summarize"]


def _input_layer(modality: str, channels: int, cfg: ModelConfig) -> nn.Module:
    if modality_spec(modality).input_layer == "direct":  # already a 3-channel image
        return nn.Identity()
    if cfg.input_layer == "replicate":
        if channels != 1:
            raise ValueError(
                f"model.input_layer 'replicate' needs a 1-channel {modality} input, "
                f"got {channels} channels (disable encoding.depth_valid_channel)"
            )
        return ChannelReplicate()
    return AdaptationLayer(channels, cfg.adapter_hidden)


def build_model(cfg: ModelConfig) -> TrackerNet:
    """Build a randomly initialised ``TrackerNet`` (no download; load weights with
    ``transfer`` / ``load_checkpoint`` / ``load_official_stark``)."""
    tcfg = cfg.transformer
    streams: dict[str, Stream] = {}
    channels: dict[str, int] = {}
    # One backbone instance per stream: the paper's streams share an architecture and, after
    # thermal transfer, initial weights, but are fine-tuned apart.
    for m in cfg.modalities:
        channels[m] = input_channels(m, cfg.encoding)
        backbone = build_backbone(cfg.backbone.name, cfg.backbone.trainable, cfg.backbone.frozen_bn)
        streams[m] = Stream(_input_layer(m, channels[m], cfg), backbone, tcfg.d_model)
    return TrackerNet(
        streams=streams,
        in_channels=channels,
        transformer=Transformer(
            tcfg.d_model,
            tcfg.nhead,
            tcfg.enc_layers,
            tcfg.dec_layers,
            tcfg.dim_feedforward,
            tcfg.dropout,
        ),
        box_head=(
            CenterHead(tcfg.d_model, cfg.head.channels)
            if cfg.head.type == "center"
            else CornerHead(tcfg.d_model, cfg.head.channels, cfg.head.corner_offset, cfg.stride)
        ),
        merge=SearchMerge(cfg.head.merge, tcfg.d_model, len(cfg.modalities)),
        score_head=ScoreHead(tcfg.d_model) if cfg.head.score_head else None,
        modality_embed=cfg.modality_embed,
        num_templates=cfg.num_templates,
        template_size=cfg.template_size,
        search_size=cfg.search_size,
        template_factor=cfg.template_factor,
        search_factor=cfg.search_factor,
        optional_modalities=tuple(cfg.optional_modalities),
    )


def summarize(model: TrackerNet) -> dict[str, object]:
    """Architecture facts for ``tirdtrack model info`` and logs: modalities, crop geometry,
    parameter counts (total, trainable, per top-level part) and the fp32 state-dict size."""
    parts: dict[str, int] = {}
    for name, p in model.named_parameters():
        head = name.split(".")[0]
        part = ".".join(name.split(".")[:3]) if head == "streams" else head
        parts[part] = parts.get(part, 0) + p.numel()
    return {
        "modalities": list(model.modalities),
        "in_channels": dict(model.in_channels),
        "backbone": model.streams[model.modalities[0]].backbone.name,
        "template": f"{model.template_size} px, factor {model.template_factor}",
        "search": f"{model.search_size} px, factor {model.search_factor}",
        "num_templates": model.num_templates,
        "score_head": model.has_score_head,
        "parameters": sum(p.numel() for p in model.parameters()),
        "trainable": sum(p.numel() for p in model.parameters() if p.requires_grad),
        "state_dict_mb": sum(t.numel() * t.element_size() for t in model.state_dict().values())
        / 1e6,
        "parts": parts,
    }
