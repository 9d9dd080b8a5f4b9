"""Real thermal + RGB frames (RGBT234 "diamond") through crop → fixed encodings → TrackerNet.

A modality combination no config ships (RGB-T) is one ``ModelConfig`` line: the network class does
not care which modalities it gets.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from tirdtrack.config.model import BackboneConfig, HeadConfig, ModelConfig, TransformerConfig
from tirdtrack.core.crop import crop_mask, crop_modalities, crop_params
from tirdtrack.core.modality import InputEncoding, encode
from tirdtrack.io import open_sequence
from tirdtrack.models import build_model


def test_rgbt_sequence_runs_through_the_model(shared_data: Path) -> None:
    seq = open_sequence(shared_data / "rgbt234_diamond")
    assert seq.meta.tir is not None and seq.meta.tir.kind == "agc"
    cfg = ModelConfig(
        name="rgbt_tiny",
        modalities=("tir", "rgb"),
        template_size=32,
        search_size=64,
        search_factor=4.0,
        encoding=InputEncoding(tir_mode="agc"),
        transformer=TransformerConfig(
            d_model=32, nhead=2, enc_layers=1, dec_layers=1, dim_feedforward=64
        ),
        head=HeadConfig(channels=16, score_head=True),
        backbone=BackboneConfig("mobilenet_v3_small", ("all",), frozen_bn=False),
    )
    net = build_model(cfg).eval()
    width, height = seq.meta.width, seq.meta.height

    def crops(i: int, factor: float, size: int) -> tuple[dict, torch.Tensor | None]:
        images = {m: seq.load(m, i) for m in net.modalities}
        params = crop_params(seq.gt_xywh[i], factor, size)
        cropped = crop_modalities(images, params)
        tensors = {m: encode(m, cropped[m], cfg.encoding, seq.meta.tir) for m in net.modalities}
        mask = torch.from_numpy(crop_mask(params, width, height))[None]
        return tensors, (mask if bool(mask.any()) else None)

    z, zmask = crops(0, cfg.template_factor, cfg.template_size)
    # AGC thermal is /255: the encoded crop's mean is the raw crop's mean / 255, exactly.
    raw = crop_modalities({"tir": seq.load("tir", 0)}, crop_params(seq.gt_xywh[0], 2.0, 32))[
        "tir"
    ].astype(np.float64)
    np.testing.assert_allclose(z["tir"].mean().item(), raw.mean() / 255.0, rtol=1e-5)
    assert z["rgb"].shape == (1, 3, 32, 32)
    with torch.no_grad():
        cache = net.encode_template(z, zmask)
        x, xmask = crops(5, cfg.search_factor, cfg.search_size)
        out = net.forward_search(cache, x, xmask)
    assert out["boxes"].shape == (1, 4) and bool(torch.isfinite(out["boxes"]).all())
    assert out["score_logits"].shape == (1,)
