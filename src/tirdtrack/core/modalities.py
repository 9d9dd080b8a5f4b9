"""The modality table: one entry per modality, read by every stage that treats modalities apart.

A modality's facts used to be ``if modality == "depth"`` branches in the frame type, the crop, the
encodings, the model builder, the augmentation and the sequence-folder reader. They are written
here once; those places look them up. Adding a modality is one :class:`ModalitySpec` entry (plus
its encoding function in ``core/modality.py`` and, if it augments, its function in
``data/augment.py``) and its tests. Torch-free, so ``io/`` can read it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["MODALITIES", "MODALITY_SPECS", "ModalitySpec", "modality_spec"]


@dataclass(frozen=True)
class ModalitySpec:
    """Everything the pipeline needs to know about one modality.

    Attributes:
        name: the key in configs, sequences, token order and folder names (``"tir"``).
        frame_field: the :class:`~tirdtrack.core.sequence.Frame` attribute holding it (units in
            the name: ``depth_m``).
        image_channels: channels of a frame array: 1 = ``(H, W)``, 3 = ``(H, W, 3)``.
        memory_dtypes: dtypes a frame array may have in memory (TIR: raw counts or AGC).
        interpolation: how a crop resizes it: ``"linear"``, or ``"nearest"`` for values that must
            never be blended (a depth between a person and the wall exists nowhere).
        pad_value: the value outside the image in a crop (0 = no return / black / zero counts).
        folder: the sequence-folder sub-folder (``<folder>/000000.png``).
        file_dtype: the PNG's dtype on disk (``"meta"``: declared by ``meta.json``'s tir
            encoding, 8 or 16 bits).
        input_layer: ``"adapter"``: a 1–2 channel modality reaches a 3-channel backbone through
            the model's input layer (adaptation layer or replication); ``"direct"``: it already
            is a 3-channel image (RGB).
        augment_on: where training augmentation acts: ``"encoded"`` (the [0, 1] network input,
            TIR), ``"metric"`` (metres before encoding, depth), ``"pixels"`` (uint8, RGB).
    """

    name: str
    frame_field: str
    image_channels: int
    memory_dtypes: tuple[str, ...]
    interpolation: Literal["linear", "nearest"]
    pad_value: float
    folder: str
    file_dtype: str
    input_layer: Literal["adapter", "direct"]
    augment_on: Literal["encoded", "metric", "pixels"]


#: The modalities, in the order used everywhere (configs, tokens, file folders).
MODALITY_SPECS: dict[str, ModalitySpec] = {
    "tir": ModalitySpec(
        "tir", "tir", 1, ("uint16", "uint8"), "linear", 0.0, "tir", "meta", "adapter", "encoded"
    ),
    "depth": ModalitySpec(
        "depth", "depth_m", 1, ("float32",), "nearest", 0.0, "depth", "uint16", "adapter", "metric"
    ),
    "rgb": ModalitySpec(
        "rgb", "rgb", 3, ("uint8",), "linear", 0.0, "rgb", "uint8", "direct", "pixels"
    ),
}

MODALITIES: tuple[str, ...] = tuple(MODALITY_SPECS)


def modality_spec(name: str) -> ModalitySpec:
    """The table entry of ``name``; an unknown name fails listing the known ones."""
    spec = MODALITY_SPECS.get(name)
    if spec is None:
        raise KeyError(f"unknown modality {name!r}; expected one of {MODALITIES}")
    return spec
