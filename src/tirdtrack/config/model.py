"""``ModelConfig``: the ``model:`` section of an experiment config (frozen dataclasses).

The defaults are the official STARK-S50 (stark.md §1.1): one RGB stream, ResNet-50 to layer3 with
frozen BatchNorm, hidden 256, 6 + 6 post-norm layers, corner head, 128 / 320 crops at factors 2 / 5.
Every other model (STARK-ST50, the dual-stream TIR-D tracker, the CPU real-time family, the
single-stream and RGB-D baselines) is a delta over these in ``configs/models/*.yaml``.
``tirdtrack.models.build_model`` is the one place that maps this schema to constructor arguments.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from tirdtrack.core.modalities import MODALITIES
from tirdtrack.core.modality import InputEncoding

from .values import _build

__all__ = [
    "BACKBONES",
    "BACKBONE_STRIDE",
    "BACKBONE_STRIDES",
    "INPUT_LAYERS",
    "MERGES",
    "BackboneConfig",
    "HeadConfig",
    "InputEncoding",
    "ModelConfig",
    "TransformerConfig",
    "model_config_from_dict",
    "model_config_to_dict",
]

#: Backbone trunks ``build_model`` knows (their strides: ``BACKBONE_STRIDES``).
BACKBONES = (
    "resnet18",
    "resnet34",
    "resnet50",
    "resnet101",
    "mobilenet_v3_small",
    "mobilenet_v3_large",
    "nanotrack",
    "nanotrack_v3",
)
#: Output stride of each trunk (input pixels per feature cell): crop sizes must be multiples of
#: it, and a search crop of ``search_size`` gives a ``search_size / stride`` cells-a-side map.
#: ``models.Backbone.stride`` and everything downstream read it from here.
BACKBONE_STRIDE = 16
BACKBONE_STRIDES: dict[str, int] = dict.fromkeys(BACKBONES, BACKBONE_STRIDE)
#: How a 1-channel modality (TIR, depth) reaches a 3-channel backbone: the paper's adaptation layer
#: (3×3 conv, ReLU, 1×1 conv) or plain channel replication (the ablation). RGB is always direct.
INPUT_LAYERS = ("adapter", "replicate")
#: Box heads: STARK's corner head (soft-argmax of two corner maps) or the dense centre head.
HEAD_TYPES = ("corner", "center")
#: How the query-weighted search maps of several modalities merge before the corner head.
MERGES = ("sum", "concat", "gate")


@dataclass(frozen=True)
class BackboneConfig:
    """Per-stream feature extractor (every stream gets its own copy, same architecture).

    ``trainable``: name prefixes inside the trunk whose parameters train (STARK: layer2, layer3;
    conv1/layer1 stay frozen); ``("all",)`` trains everything, ``()`` freezes the trunk.
    """

    name: str = "resnet50"
    trainable: tuple[str, ...] = ("layer2", "layer3")
    frozen_bn: bool = True


@dataclass(frozen=True)
class TransformerConfig:
    """DETR-style post-norm encoder–decoder (STARK); ``enc_layers`` is the paper's N_fus."""

    d_model: int = 256
    nhead: int = 8
    enc_layers: int = 6
    dec_layers: int = 6
    dim_feedforward: int = 2048
    dropout: float = 0.1


@dataclass(frozen=True)
class HeadConfig:
    """Box head (+ optional STARK-ST score head).

    ``type``: ``corner`` (STARK) or ``center`` (dense centre/size/offset maps, see
    ``tirdtrack.models.heads``); ``channels``: width of the first conv of each branch (then /2,
    /4, /8); ``corner_offset``: 0.0 for STARK-S/ST (cell index × stride), 0.5 for cell centres;
    ``merge``: see ``MERGES``.
    """

    channels: int = 256
    corner_offset: float = 0.0
    score_head: bool = False
    merge: str = "sum"
    type: str = "corner"


@dataclass(frozen=True)
class ModelConfig:
    """The whole network: streams, transformer, heads, input encodings and crop geometry.

    ``modalities`` lists the streams in token order (e.g. ``("tir", "depth")`` gives tokens
    ``[z_T, z_D, x_T, x_D]``); ``num_templates`` = 2 for STARK-ST (initial + dynamic template).
    Crop sizes must be multiples of the backbone stride (:attr:`stride`).
    """

    name: str = "stark_s50"
    modalities: tuple[str, ...] = ("rgb",)
    #: modalities a frame may lack (e.g. ``[depth]``: thermal-only video, a LiDAR dropout); the
    #: model is trained with them dropped (``data.augment.modality_dropout``), and the tracker
    #: goes on without them instead of refusing the frame. Never the first modality.
    optional_modalities: tuple[str, ...] = ()
    input_layer: str = "adapter"
    adapter_hidden: int = 16
    modality_embed: bool = True
    num_templates: int = 1
    template_size: int = 128
    search_size: int = 320
    template_factor: float = 2.0
    search_factor: float = 5.0
    backbone: BackboneConfig = field(default_factory=BackboneConfig)
    transformer: TransformerConfig = field(default_factory=TransformerConfig)
    head: HeadConfig = field(default_factory=HeadConfig)
    encoding: InputEncoding = field(default_factory=InputEncoding)

    @property
    def stride(self) -> int:
        """The backbone's output stride (``BACKBONE_STRIDES``)."""
        return BACKBONE_STRIDES[self.backbone.name]

    def __post_init__(self) -> None:
        bad = [m for m in self.modalities if m not in MODALITIES]
        if not self.modalities or bad or len(set(self.modalities)) != len(self.modalities):
            raise ValueError(
                f"model.modalities: need distinct names from {', '.join(MODALITIES)}; "
                f"got {list(self.modalities)}"
            )
        extra = [m for m in self.optional_modalities if m not in self.modalities[1:]]
        if extra:
            raise ValueError(
                f"model.optional_modalities: {extra} must be modalities of the model other than "
                f"its first ({list(self.modalities)})"
            )
        if self.input_layer not in INPUT_LAYERS:
            raise ValueError(
                f"model.input_layer must be one of {INPUT_LAYERS}, got {self.input_layer!r}"
            )
        if self.backbone.name not in BACKBONES:
            raise ValueError(
                f"model.backbone.name must be one of {BACKBONES}, got {self.backbone.name!r}"
            )
        if self.head.type not in HEAD_TYPES:
            raise ValueError(f"model.head.type must be one of {HEAD_TYPES}, got {self.head.type!r}")
        if self.head.merge not in MERGES:
            raise ValueError(f"model.head.merge must be one of {MERGES}, got {self.head.merge!r}")
        if self.transformer.d_model % self.transformer.nhead:
            raise ValueError(
                f"model.transformer.d_model ({self.transformer.d_model}) must be "
                f"divisible by nhead ({self.transformer.nhead})"
            )
        if self.head.channels % 8 or self.head.channels < 8:
            raise ValueError(
                f"model.head.channels must be a positive multiple of 8, got {self.head.channels}"
            )
        for key in ("template_size", "search_size"):
            size = getattr(self, key)
            if size <= 0 or size % self.stride:
                raise ValueError(
                    f"model.{key} must be a positive multiple of {self.stride} (the "
                    f"{self.backbone.name} stride), got {size}"
                )
        if self.num_templates < 1:
            raise ValueError(f"model.num_templates must be >= 1, got {self.num_templates}")
        if self.adapter_hidden < 1 or self.transformer.enc_layers < 0:
            raise ValueError("model.adapter_hidden must be >= 1 and enc_layers >= 0")
        if self.transformer.dec_layers < 1:
            raise ValueError(
                f"model.transformer.dec_layers must be >= 1, got {self.transformer.dec_layers}"
            )


def model_config_to_dict(cfg: ModelConfig) -> dict[str, Any]:
    """Plain nested dict (tuples → lists) of a ModelConfig, for YAML / JSON / checkpoints."""

    def plain(value: Any) -> Any:
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
        if isinstance(value, tuple | list):
            return [plain(v) for v in value]
        return value

    return plain(cfg)


def model_config_from_dict(data: Mapping[str, Any], where: str = "model") -> ModelConfig:
    """Inverse of ``model_config_to_dict``; missing keys take defaults, unknown keys raise
    ``ValueError`` naming the key path (e.g. ``model.transformer.d_modle``). Values go through
    the one typed coercion of :mod:`tirdtrack.config.loader`, as YAML files and ``--set`` do."""
    if not isinstance(data, Mapping):
        raise ValueError(f"{where}: expected a mapping, got {type(data).__name__}")
    return _build(ModelConfig, data, where)
