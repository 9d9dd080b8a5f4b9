"""The pair dataset: sampled frames → jittered joint crops → augmentation → encoded tensors.

One item is a dict (collated by the default ``DataLoader`` collate into batches)::

    template       {modality: (C, Ht, Wt)} or, with T > 1 templates, (T, C, Ht, Wt) float32
    template_mask  (Ht, Wt) or (T, Ht, Wt) bool, True = padding
    template_present, search_present
                   {modality: () bool}, False = that crop is blanked (a sequence without the
                   modality, or modality dropout); only for models with optional modalities
    search         {modality: (C, Hs, Ws)} float32
    search_mask    (Hs, Ws) bool
    search_box     (4,) float32 target x, y, w, h normalised by the search crop side
                   (may leave [0, 1] when jitter pushes the target out; zeros for negatives)
    label          () float32, 1 = target present, 0 = negative
    index          () int64, the sample index within the epoch

All crops of a sample (every template, the search, every modality) use the crop geometry of
``tirdtrack.core.crop``; one flip decision covers the whole sample so template and search agree.
Encodings are the model's (``tirdtrack.core.modality``), never per-frame rescaling.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from tirdtrack.config.model import BACKBONE_STRIDE
from tirdtrack.config.schema import AugmentConfig, JitterConfig
from tirdtrack.core.crop import (
    CropParams,
    box_to_crop,
    crop_mask,
    crop_modalities,
    crop_params,
    jitter_box,
)
from tirdtrack.core.modalities import modality_spec
from tirdtrack.core.modality import InputEncoding, encode
from tirdtrack.core.sequence import Sequence

from .augment import augment_depth, augment_rgb, augment_tir, flip_box_xywh_norm
from .sampler import PairSampler, SampleSpec, sample_rng

__all__ = ["CropGeometry", "PairDataset", "SampleRejectedError"]


#: modality → its augmentation (``data/augment.py``), applied where ``augment_on`` says
_AUGMENT = {"tir": augment_tir, "depth": augment_depth, "rgb": augment_rgb}


class SampleRejectedError(Exception):
    """A drawn sample cannot be used (degenerate crop, crop entirely outside the image)."""


@dataclass(frozen=True)
class CropGeometry:
    """Template/search crop sizes and factors; take them from the model so they always match."""

    template_size: int = 128
    search_size: int = 320
    template_factor: float = 2.0
    search_factor: float = 5.0
    num_templates: int = 1
    #: the model's backbone stride: a crop whose feature-resolution mask is all padding carries
    #: no content
    stride: int = BACKBONE_STRIDE

    @classmethod
    def from_model(cls, net: Any) -> CropGeometry:
        """From a ``TrackerNet`` (or anything with the same attributes)."""
        return cls(
            int(net.template_size),
            int(net.search_size),
            float(net.template_factor),
            float(net.search_factor),
            int(getattr(net, "num_templates", 1)),
            int(getattr(net, "stride", BACKBONE_STRIDE)),
        )


@dataclass
class _Crop:
    images: dict[str, np.ndarray]
    mask: np.ndarray
    params: CropParams
    #: modalities whose image is a blank stand-in (the sequence lacks them, or dropout)
    absent: frozenset[str] = frozenset()


class PairDataset(Dataset):
    """``samples_per_epoch`` pair samples, each deterministic given (seed, epoch, index).

    Args:
        sampler: draws the frames of each sample.
        geometry: crop sizes/factors (:meth:`CropGeometry.from_model`).
        modalities: the model's modalities, in its order.
        encoding: the model's input encoding.
        samples_per_epoch: dataset length.
        seed: base seed; sample ``i`` of epoch ``e`` uses ``(seed, e, i)``.
        search_jitter, template_jitter: STARK jitter parameters.
        augment: augmentation settings, ``None`` for none (validation).
        max_resample: redraws allowed for a rejected sample before failing.
        optional: modalities a sequence may lack (the model's ``optional_modalities``); their
            crops are then zeros (no return) flagged absent, as are crops dropped by
            ``augment.modality_dropout``.
    """

    def __init__(
        self,
        sampler: PairSampler,
        geometry: CropGeometry,
        modalities: tuple[str, ...],
        encoding: InputEncoding,
        samples_per_epoch: int,
        seed: int = 0,
        search_jitter: JitterConfig | None = None,
        template_jitter: JitterConfig | None = None,
        augment: AugmentConfig | None = None,
        max_resample: int = 20,
        optional: tuple[str, ...] = (),
    ) -> None:
        self.sampler = sampler
        self.geometry = geometry
        self.modalities = tuple(modalities)
        self.encoding = encoding
        self.samples_per_epoch = int(samples_per_epoch)
        self.seed = int(seed)
        self.search_jitter = search_jitter or JitterConfig(4.5, 0.5)
        self.template_jitter = template_jitter or JitterConfig()
        self.augment = augment
        self.max_resample = int(max_resample)
        self.optional = tuple(m for m in optional if m in self.modalities)
        dropped = augment.modality_dropout if augment is not None else {}
        extra = sorted(m for m, p in dropped.items() if p > 0 and m not in self.optional)
        if extra:
            raise ValueError(
                f"data.augment.modality_dropout names {extra}, which the model cannot do "
                f"without (model.optional_modalities: {list(self.optional)})"
            )
        self.epoch = 0
        for d in sampler.datasets:
            for seq in d:
                missing = [m for m in self.modalities if not seq.has(m) and m not in self.optional]
                if missing:
                    raise ValueError(
                        f"{seq.path or seq.name}: lacks modalities {missing} the model needs "
                        f"({list(self.modalities)})"
                    )

    def set_epoch(self, epoch: int) -> None:
        """Select the epoch whose samples ``__getitem__`` returns."""
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return self.samples_per_epoch

    def __getitem__(self, index: int) -> dict[str, Any]:
        if not 0 <= index < self.samples_per_epoch:
            raise IndexError(f"sample {index} out of range 0..{self.samples_per_epoch - 1}")
        pick = sample_rng(self.seed, self.epoch, index, 0)
        proc = sample_rng(self.seed, self.epoch, index, 1)
        last: SampleSpec | None = None
        for _ in range(self.max_resample + 1):
            spec = self.sampler.sample(pick)
            last = spec
            try:
                item = self.process(spec, proc)
            except SampleRejectedError:
                continue
            item["index"] = torch.tensor(index, dtype=torch.int64)
            return item
        seq = self.sampler.datasets[last.search_dataset][last.search_sequence] if last else None
        raise RuntimeError(
            f"sample {index} (epoch {self.epoch}): {self.max_resample + 1} draws rejected in a "
            f"row (last: {seq.name if seq else '?'} frame {last.search_frame if last else '?'}); "
            "check the boxes and crop factors"
        )

    # -- one sample ------------------------------------------------------------------------------
    def _crop(
        self,
        seq: Sequence,
        frame: int,
        box_xywh: np.ndarray,
        jitter: JitterConfig,
        factor: float,
        size: int,
        rng: np.random.Generator,
    ) -> _Crop:
        jittered = jitter_box(box_xywh, jitter.center, jitter.scale, rng)
        try:
            params = crop_params(jittered, factor, size)
        except ValueError as exc:
            raise SampleRejectedError(str(exc)) from exc
        loaded = {m: seq.load(m, frame) for m in self.modalities}
        height, width = loaded[self.modalities[0]].shape[:2]
        # a modality the sequence lacks (optional only): an image without returns, flagged absent
        images = {
            m: img if img is not None else np.zeros((height, width), np.float32)
            for m, img in loaded.items()
        }
        mask = crop_mask(params, width, height)
        # STARK rejects crops whose padding mask is full at image or feature resolution (the
        # model downsamples the mask by nearest interpolation, which reads every stride-th pixel)
        step = self.geometry.stride
        if mask.all() or mask[::step, ::step].all():
            raise SampleRejectedError("crop lies outside the image")
        absent = frozenset(m for m, img in loaded.items() if img is None)
        return _Crop(crop_modalities(images, params), mask, params, absent)

    def _encode(
        self,
        crop: _Crop,
        seq: Sequence,
        flip: bool,
        rng: np.random.Generator | None,
        encoding: InputEncoding | None = None,
    ) -> dict[str, torch.Tensor]:
        encoding = encoding or self.encoding
        out: dict[str, torch.Tensor] = {}
        for m in self.modalities:
            img = crop.images[m]
            if m in crop.absent:
                # nothing to augment: the blank crop, encoded as a frame without returns
                out[m] = encode(m, np.zeros_like(img), encoding, seq.meta.tir)[0]
                continue
            if flip:
                img = np.ascontiguousarray(img[:, ::-1])
            # each modality augments where its table entry says: depth in metres, RGB on its
            # pixels (both before encoding), TIR on the encoded input
            where = modality_spec(m).augment_on
            augment = rng is not None and self.augment is not None
            if augment and where != "encoded":
                img = _AUGMENT[m](img, self.augment, rng)
            x = encode(m, img, encoding, seq.meta.tir)[0]
            if augment and where == "encoded":
                x = torch.from_numpy(_AUGMENT[m](x[0].numpy(), self.augment, rng))[None]
            out[m] = x
        return out

    def process(self, spec: SampleSpec, rng: np.random.Generator) -> dict[str, Any]:
        """Crop, augment and encode the frames of ``spec``; randomness from ``rng``.

        Raises:
            SampleRejectedError: a crop is degenerate or entirely outside its image.
        """
        g = self.geometry
        seq = self.sampler.datasets[spec.dataset][spec.sequence]
        templates = [
            self._crop(
                seq,
                t,
                seq.gt_xywh[t],
                self.template_jitter,
                g.template_factor,
                g.template_size,
                rng,
            )
            for t in spec.templates
        ]
        sseq = self.sampler.datasets[spec.search_dataset][spec.search_sequence]
        search = self._crop(
            sseq,
            spec.search_frame,
            np.asarray(spec.search_box_xywh),
            self.search_jitter,
            g.search_factor,
            g.search_size,
            rng,
        )
        if spec.label > 0:
            target = sseq.gt_xywh[spec.search_frame]
            box = box_to_crop(target, search.params) / g.search_size
            if tuple(float(v) for v in target) != tuple(spec.search_box_xywh):
                # a distractor pair's crop (PairSampler.distractor_prob), centred off the target:
                # the target must lie in it, its centre off the outermost 5 %
                cx, cy = box[0] + box[2] / 2, box[1] + box[3] / 2
                if not (0.05 <= cx <= 0.95 and 0.05 <= cy <= 0.95):
                    raise SampleRejectedError("the target lies outside the distractor pair's crop")
        else:
            box = np.zeros(4)
        aug = self.augment is not None
        flip = bool(aug and rng.random() < self.augment.flip_prob)  # type: ignore[union-attr]
        if flip and spec.label > 0:
            box = flip_box_xywh_norm(box)
        aug_rng = rng if aug else None
        encoding = self.encoding
        agc_prob = self.augment.tir_agc_prob if self.augment is not None else 0.0
        # drawn only when configured, so samples of runs without it stay as they were
        use_agc = "tir" in self.modalities and bool(encoding.tir_agc_mode) and agc_prob > 0
        if use_agc and rng.random() < agc_prob:
            # the whole sample as an AGC camera would give it to the model
            encoding = replace(encoding, tir_mode=encoding.tir_agc_mode)
        dropout = self.augment.modality_dropout if self.augment is not None else {}
        drop = {m: float(dropout.get(m, 0.0)) for m in self.optional}
        if any(p > 0 for p in drop.values()):
            # drawn only when configured (samples of other runs stay as they were)
            for c in (*templates, search):
                gone = {m for m, p in drop.items() if rng.random() < p}
                c.absent = c.absent | gone
        enc_t = [self._encode(c, seq, flip, aug_rng, encoding) for c in templates]
        enc_s = self._encode(search, sseq, flip, aug_rng, encoding)

        def mask_of(c: _Crop) -> torch.Tensor:
            m = c.mask[:, ::-1] if flip else c.mask
            return torch.from_numpy(np.ascontiguousarray(m))

        if g.num_templates > 1:
            template = {m: torch.stack([e[m] for e in enc_t]) for m in self.modalities}
            template_mask = torch.stack([mask_of(c) for c in templates])
        else:
            template = enc_t[0]
            template_mask = mask_of(templates[0])
        extra: dict[str, Any] = {}
        if self.optional:
            # the template's flags are its first slot's (templates of one sample share a sequence)
            extra = {
                "template_present": {
                    m: torch.tensor(m not in templates[0].absent) for m in self.modalities
                },
                "search_present": {
                    m: torch.tensor(m not in search.absent) for m in self.modalities
                },
            }
        return {
            **extra,
            "template": template,
            "template_mask": template_mask,
            "search": enc_s,
            "search_mask": mask_of(search),
            "search_box": torch.tensor(box, dtype=torch.float32),
            "label": torch.tensor(spec.label, dtype=torch.float32),
        }
