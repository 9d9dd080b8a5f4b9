"""``TrackerNet``: one STARK-style network class for every variant (paper §IV, design.md).

A *stream* per modality — input layer (adaptation layer, channel replication, or nothing for RGB),
backbone (output stride ``stride``), 1×1 projection to ``d_model`` — turns template and search
crops into tokens.
Tokens of all templates and modalities come first, the search tokens last, e.g.
``[z_T, z_D, x_T, x_D]``; each carries its sine position plus, with several modalities, a learned
modality embedding (both added to queries/keys in every layer, as DETR treats positions). The
encoder (the paper's fusion encoder, N_fus layers) and a single-query decoder follow; each
modality's search tokens are weighted by their dot product with the decoder output (STARK's
``forward_box_head``), merged, and fed to the box head (STARK's corner head or the dense centre
head of ``heads.py``); the optional score head reads the decoder
output. Official STARK-S50/ST50 is this class with one RGB stream (``official.py`` maps names).

Missing modalities (issue 15): ``present`` flags ``{modality: (B,) bool}`` say which crops of a
batch carry a real image. An absent modality's tokens join the key-padding mask (no token attends
to them) and its search map is left out of the merge, so the output does not depend on what the
absent input holds: a TIR-D model tracks thermal-only video with the thermal half of its network.
Models list the modalities that may be absent in ``optional_modalities`` (trained with modality
dropout); the first modality is never optional.

Inputs are ``dict[modality, Tensor]`` of ``(B, C, H, W)`` float32 encoded by
``tirdtrack.core.modality`` (C = 1 for TIR, 1–2 for depth, 3 for RGB). For ``num_templates > 1``
(STARK-ST) a template tensor may be ``(B, T, C, H, W)``; a ``(B, C, H, W)`` one fills every slot,
as the official tracker duplicates the first template at initialisation.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import torch
from torch import nn

from tirdtrack.core.modality import IMAGENET_MEAN, IMAGENET_STD

from .backbone import Backbone
from .heads import CenterHead, CornerHead, ScoreHead, SearchMerge
from .output import SearchOutput
from .position import sine_position_encoding
from .transformer import Transformer

__all__ = ["AdaptationLayer", "ChannelReplicate", "Stream", "TemplateCache", "TrackerNet"]


class AdaptationLayer(nn.Module):
    """Paper §IV-B: 3×3 conv → ReLU → 1×1 conv, ``in_channels`` → 3-channel pseudo-RGB."""

    def __init__(self, in_channels: int = 1, hidden: int = 16) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(in_channels, hidden, 3, padding=1)
        self.conv2 = nn.Conv2d(hidden, 3, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.conv2(torch.relu(self.conv1(x)))


class ChannelReplicate(nn.Module):
    """Ablation input layer: copy the [0, 1] channel to 3 and apply ImageNet mean/std.

    The normalisation puts the copy in the value range an ImageNet-pretrained trunk expects, the
    same treatment an RGB crop gets; it has no parameters.
    """

    def __init__(self) -> None:
        super().__init__()
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).reshape(1, 3, 1, 1), False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).reshape(1, 3, 1, 1), False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x.expand(-1, 3, -1, -1) - self.mean) / self.std


class Stream(nn.Module):
    """Input layer + backbone + 1×1 projection: ``(B, C, H, W)`` → ``(B, D, H/s, W/s)``, ``s``
    the backbone's stride."""

    def __init__(self, input_layer: nn.Module, backbone: Backbone, d_model: int) -> None:
        super().__init__()
        self.adapter = input_layer
        self.backbone = backbone
        self.proj = nn.Conv2d(backbone.out_channels, d_model, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.proj(self.backbone(self.adapter(x)))


@dataclass(frozen=True)
class TemplateCache:
    """Encoded template slots, reused for every search frame.

    Each slot holds ``tokens`` and ``pos`` ``(Lz, B, D)`` (all modalities concatenated) and ``mask``
    ``(B, Lz)`` bool or ``None`` (no padding).
    """

    tokens: tuple[torch.Tensor, ...]
    pos: tuple[torch.Tensor, ...]
    masks: tuple[torch.Tensor | None, ...]


def masks_ref(masks: list[torch.Tensor | None]) -> torch.Tensor:
    """The first non-``None`` of per-modality token masks (all modalities share one shape)."""
    return next(mk for mk in masks if mk is not None)


class TrackerNet(nn.Module):
    """Single-/multi-stream STARK tracker network; build it with ``tirdtrack.models.build_model``.

    The interface the tracker relies on (and the ONNX backend offers too): ``modalities``,
    ``in_channels`` (per modality), ``template_size``, ``search_size``, ``template_factor``,
    ``search_factor``, ``stride`` (pixels per feature cell), ``feature_size`` (search map
    cells a side), ``num_templates``, ``dynamic_slot`` (the template slot a tracker may
    re-encode, ``None`` with one slot), ``encode_template``, ``update_template`` and ``search``
    (a typed :class:`~tirdtrack.models.output.SearchOutput`). ``forward_search`` / ``forward``
    give the same outputs as a dict for the loss and the ONNX export.
    """

    def __init__(
        self,
        streams: dict[str, Stream],
        in_channels: dict[str, int],
        transformer: Transformer,
        box_head: CornerHead | CenterHead,
        merge: SearchMerge,
        score_head: ScoreHead | None = None,
        modality_embed: bool = True,
        num_queries: int = 1,
        num_templates: int = 1,
        template_size: int = 128,
        search_size: int = 320,
        template_factor: float = 2.0,
        search_factor: float = 5.0,
        optional_modalities: tuple[str, ...] = (),
    ) -> None:
        super().__init__()
        self.modalities: tuple[str, ...] = tuple(streams)
        bad = [m for m in optional_modalities if m not in self.modalities[1:]]
        if bad:
            raise ValueError(
                f"optional modalities {bad}: each must be a modality of the model other than "
                f"its first ({list(self.modalities)})"
            )
        #: modalities a frame may lack (the model was trained with them dropped)
        self.optional_modalities: tuple[str, ...] = tuple(optional_modalities)
        self.in_channels = dict(in_channels)
        self.streams = nn.ModuleDict(streams)
        self.transformer = transformer
        self.box_head = box_head
        self.merge = merge
        self.score_head = score_head
        d_model = transformer.d_model
        self.d_model = d_model
        self.query_embed = nn.Embedding(num_queries, d_model)
        # A single stream has nothing to tell apart; official STARK has no such table.
        use_embed = modality_embed and len(self.modalities) > 1
        self.modality_embed = nn.Embedding(len(self.modalities), d_model) if use_embed else None
        self.num_templates = num_templates
        self.template_size = template_size
        self.search_size = search_size
        self.template_factor = template_factor
        self.search_factor = search_factor

    @property
    def has_score_head(self) -> bool:
        return self.score_head is not None

    @property
    def has_center_head(self) -> bool:
        return isinstance(self.box_head, CenterHead)

    @property
    def stride(self) -> int:
        """Input pixels per feature cell: the backbones' stride (all streams share it)."""
        return int(self.streams[self.modalities[0]].backbone.stride)

    @property
    def feature_size(self) -> int:
        """Cells a side of the search feature map (and of a centre head's heat map)."""
        return self.search_size // self.stride

    @property
    def dynamic_slot(self) -> int | None:
        """STARK-ST's dynamic template slot (slot 0 keeps the first frame), or ``None``."""
        return 1 if self.num_templates > 1 else None

    def _check(self, images: dict[str, torch.Tensor], size: int, what: str) -> None:
        missing = [m for m in self.modalities if m not in images]
        if missing:
            raise ValueError(
                f"{what}: missing modalities {missing}; the model needs {list(self.modalities)}"
            )
        for m in self.modalities:
            x = images[m]
            if x.shape[-3] != self.in_channels[m] or x.shape[-2:] != (size, size):
                raise ValueError(
                    f"{what}[{m!r}]: expected (..., {self.in_channels[m]}, {size}, "
                    f"{size}), got {tuple(x.shape)}"
                )

    def _absent(self, present: dict[str, torch.Tensor] | None) -> dict[str, torch.Tensor]:
        """``{modality: (B,) bool}`` True where that modality's crop is absent (only those)."""
        if not present:
            return {}
        out = {}
        for m, flags in present.items():
            if m not in self.modalities:
                raise ValueError(f"present: {m!r} is not a modality of the model")
            absent = ~flags.to(torch.bool).reshape(-1)
            if m == self.modalities[0] and bool(absent.any()):
                raise ValueError(f"present: the first modality {m!r} can never be absent")
            if bool(absent.any()):
                out[m] = absent
        return out

    def _tokens(
        self,
        images: dict[str, torch.Tensor],
        mask: torch.Tensor | None,
        present: dict[str, torch.Tensor] | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """One crop per modality → tokens, pos ``(M·HW, B, D)`` and mask ``(B, M·HW)`` or None.

        Tokens of an absent modality (``present[m]`` False) are masked like padding.
        """
        absent = self._absent(present)
        toks, poss, masks = [], [], []
        for i, m in enumerate(self.modalities):
            feat = self.streams[m](images[m])
            batch, _, height, width = feat.shape
            fmask = None
            if mask is not None:
                # Nearest downsampling of the image padding mask, as STARK's backbone does.
                fmask = nn.functional.interpolate(mask[None].float(), size=(height, width))
                fmask = fmask.to(torch.bool)[0]
            pos = sine_position_encoding(
                fmask, height, width, self.d_model // 2, device=feat.device
            )
            pos = pos.flatten(2).permute(2, 0, 1).expand(-1, batch, -1)
            if self.modality_embed is not None:
                # Both modalities share pixel positions; the embedding tells them apart. It joins
                # the positions (queries/keys only), so values stay pure image features.
                pos = pos + self.modality_embed.weight[i]
            # Row-major tokens (k = r·W + c), sequence-first, as STARK's ``adjust``.
            toks.append(feat.flatten(2).permute(2, 0, 1))
            poss.append(pos)
            kmask = fmask.flatten(1) if fmask is not None else None
            if m in absent:
                # after the positions: those stay the padding-aware ones of a present crop
                gone = absent[m].to(feat.device)[:, None].expand(batch, height * width)
                kmask = gone if kmask is None else kmask | gone
            masks.append(kmask)
        cat_mask = None
        if any(mk is not None for mk in masks):
            cat_mask = torch.cat(
                [mk if mk is not None else torch.zeros_like(masks_ref(masks)) for mk in masks],
                dim=1,
            )
        return torch.cat(toks, 0), torch.cat(poss, 0), cat_mask

    def encode_template(
        self,
        template: dict[str, torch.Tensor],
        template_mask: torch.Tensor | None = None,
        present: dict[str, torch.Tensor] | None = None,
    ) -> TemplateCache:
        """Encode the template crop(s) once.

        Args:
            template: per modality ``(B, C, Ht, Wt)`` (fills every slot) or ``(B, T, C, Ht, Wt)``.
            template_mask: ``(B, Ht, Wt)`` or ``(B, T, Ht, Wt)`` bool, True = padded pixel.
            present: ``{modality: (B,) bool}``, False = that crop is absent (every slot); a
                modality not named is present.
        """
        self._check(template, self.template_size, "template")
        first = template[self.modalities[0]]
        if first.dim() == 4:
            tok, pos, mask = self._tokens(template, template_mask, present)
            n = self.num_templates
            # Encoded once and shared by every slot: identical to encoding duplicates.
            return TemplateCache((tok,) * n, (pos,) * n, (mask,) * n)
        if first.shape[1] != self.num_templates:
            raise ValueError(
                f"template: expected {self.num_templates} template slots, got {first.shape[1]}"
            )
        slots = [
            self._tokens(
                {m: template[m][:, t] for m in self.modalities},
                template_mask[:, t] if template_mask is not None else None,
                present,
            )
            for t in range(self.num_templates)
        ]
        return TemplateCache(*(tuple(s[k] for s in slots) for k in range(3)))

    def update_template(
        self,
        cache: TemplateCache,
        slot: int,
        template: dict[str, torch.Tensor],
        template_mask: torch.Tensor | None = None,
        present: dict[str, torch.Tensor] | None = None,
    ) -> TemplateCache:
        """A new cache with slot ``slot`` re-encoded from ``(B, C, Ht, Wt)`` crops (STARK-ST)."""
        if not 0 <= slot < self.num_templates:
            raise ValueError(f"template slot {slot} out of range 0..{self.num_templates - 1}")
        self._check(template, self.template_size, "template")
        tok, pos, mask = self._tokens(template, template_mask, present)

        def put(seq: tuple, value: object) -> tuple:
            return (*seq[:slot], value, *seq[slot + 1 :])

        return replace(
            cache,
            tokens=put(cache.tokens, tok),
            pos=put(cache.pos, pos),
            masks=put(cache.masks, mask),
        )

    def search(
        self,
        cache: TemplateCache,
        search: dict[str, torch.Tensor],
        search_mask: torch.Tensor | None = None,
        present: dict[str, torch.Tensor] | None = None,
    ) -> SearchOutput:
        """Track one search crop against cached templates.

        Args:
            cache: from ``encode_template``.
            search: per modality ``(B, C, Hs, Ws)`` float32 encoded crops.
            search_mask: ``(B, Hs, Ws)`` bool, True = padded pixel, or ``None`` (no padding).
            present: ``{modality: (B,) bool}``, False = that search crop is absent: its tokens
                are masked and its map is left out of the merge.

        Returns:
            the head's outputs; ``decode(window)`` gives boxes and presence scores.
        """
        self._check(search, self.search_size, "search")
        x_tok, x_pos, x_mask = self._tokens(search, search_mask, present)
        # Templates first, search last (STARK's merge_template_search): the heads read the tail.
        src = torch.cat([*cache.tokens, x_tok], 0)
        pos = torch.cat([*cache.pos, x_pos], 0)
        mask = None
        masks = [*cache.masks, x_mask]
        # A key-padding mask only when some crop is padded; unpadded slots get all-False rows.
        if any(mk is not None for mk in masks):
            lengths = [t.shape[0] for t in (*cache.tokens, x_tok)]
            batch = x_tok.shape[1]
            mask = torch.cat(
                [
                    mk
                    if mk is not None
                    else torch.zeros(batch, n, dtype=torch.bool, device=x_tok.device)
                    for mk, n in zip(masks, lengths, strict=True)
                ],
                dim=1,
            )
        hs, memory = self.transformer(src, pos, self.query_embed.weight, mask)
        query = hs[0]  # (B, D): the single target query
        n_search = x_tok.shape[0]
        enc = memory[-n_search:].permute(1, 0, 2)  # (B, M·HW, D), search tokens last
        side = self.feature_size
        maps = []
        for part in enc.chunk(len(self.modalities), dim=1):
            # STARK: raw dot-product similarity to the query, no softmax, no scaling.
            att = part @ query.unsqueeze(-1)
            opt = (part * att).transpose(1, 2)
            maps.append(opt.reshape(opt.shape[0], self.d_model, side, side))
        absent = self._absent(present)
        keep = None
        if absent:
            keep = [
                ~absent[m] if m in absent else torch.ones_like(next(iter(absent.values())))
                for m in self.modalities
            ]
        merged = self.merge(maps, keep)
        score = self.score_head(query) if self.score_head is not None else None
        if isinstance(self.box_head, CenterHead):
            logits, size, offset = self.box_head(merged)
            return SearchOutput(
                score_logits=score, center_logits=logits, size_map=size, offset_map=offset
            )
        return SearchOutput(boxes_xyxy=self.box_head(merged), score_logits=score)

    def forward_search(
        self,
        cache: TemplateCache,
        search: dict[str, torch.Tensor],
        search_mask: torch.Tensor | None = None,
        present: dict[str, torch.Tensor] | None = None,
    ) -> dict[str, torch.Tensor]:
        """``search(...).as_dict()``: ``boxes`` ``(B, 4)`` cx, cy, w, h normalised to the search
        crop; ``boxes_xyxy`` ``(B, 4)``; ``score_logits`` ``(B,)`` when the model has a score
        head, else, with the centre head, the heat map's peak logit. The centre head adds its
        maps ``center_logits`` ``(B, H, W)``, ``size_map`` and ``offset_map`` ``(B, 2, H, W)``
        for the loss."""
        return self.search(cache, search, search_mask, present).as_dict()

    def forward(
        self,
        template: dict[str, torch.Tensor],
        search: dict[str, torch.Tensor],
        template_mask: torch.Tensor | None = None,
        search_mask: torch.Tensor | None = None,
        template_present: dict[str, torch.Tensor] | None = None,
        search_present: dict[str, torch.Tensor] | None = None,
    ) -> dict[str, torch.Tensor]:
        """``encode_template`` + ``forward_search`` (training path); see those for shapes."""
        cache = self.encode_template(template, template_mask, template_present)
        return self.forward_search(cache, search, search_mask, present=search_present)
