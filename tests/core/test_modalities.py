"""The modality table: one entry per modality, and the stages that read it agree with it."""

from __future__ import annotations

import numpy as np
import pytest

from tirdtrack.core.crop import NEAREST_MODALITIES, crop_modalities, crop_params
from tirdtrack.core.modalities import MODALITIES, MODALITY_SPECS, modality_spec
from tirdtrack.core.modality import InputEncoding, input_channels
from tirdtrack.core.sequence import Frame


def test_table_order_and_lookups() -> None:
    assert MODALITIES == ("tir", "depth", "rgb") == tuple(MODALITY_SPECS)
    assert {"depth"} == NEAREST_MODALITIES
    assert modality_spec("depth").frame_field == "depth_m"
    with pytest.raises(KeyError, match="unknown modality 'lidar'"):
        modality_spec("lidar")


def test_frame_reads_each_modality_through_its_field() -> None:
    tir, depth, rgb = np.ones((2, 3), np.uint16), np.full((2, 3), 2.0, np.float32), None
    frame = Frame(0, tir=tir, depth_m=depth, rgb=rgb)
    assert frame.get("tir") is tir and frame.get("depth") is depth and frame.get("rgb") is None
    with pytest.raises(KeyError, match="unknown modality"):
        frame.get("lidar")


def test_channels_and_crop_interpolation_follow_the_table() -> None:
    enc = InputEncoding()
    assert [input_channels(m, enc) for m in MODALITIES] == [1, 1, 3]
    assert input_channels("depth", InputEncoding(depth_valid_channel=True)) == 2
    # a 2-px checkerboard, cropped 4 → 2 px: nearest keeps values that exist, linear blends
    img = np.kron(np.array([[0.0, 4.0], [4.0, 0.0]], np.float32), np.ones((2, 2), np.float32))
    p = crop_params(np.array([0.0, 0.0, 2.0, 2.0]), 2.0, 3)
    out = crop_modalities({"tir": img, "depth": img}, p)
    assert set(np.unique(out["depth"])) <= {0.0, 4.0}
    assert not set(np.unique(out["tir"])) <= {0.0, 4.0}
