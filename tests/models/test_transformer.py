"""Post-norm encoder/decoder layers: parity with PyTorch's own Transformer layers (a peer
implementation with the same parameter names) when positions are zero, and STARK's layout."""

from __future__ import annotations

import torch
from torch import nn

from tirdtrack.models.transformer import (
    Transformer,
    TransformerDecoderLayer,
    TransformerEncoderLayer,
)


def test_encoder_layer_matches_torch_post_norm() -> None:
    ours = TransformerEncoderLayer(16, 4, 32, 0.0).eval()
    peer = nn.TransformerEncoderLayer(16, 4, 32, 0.0, norm_first=False).eval()
    peer.load_state_dict(ours.state_dict())  # same names: self_attn, linear1/2, norm1/2
    src = torch.randn(7, 2, 16)
    mask = torch.zeros(2, 7, dtype=torch.bool)
    mask[1, 5:] = True
    with torch.no_grad():
        torch.testing.assert_close(
            ours(src, torch.zeros_like(src), mask), peer(src, src_key_padding_mask=mask)
        )


def test_decoder_layer_matches_torch_post_norm() -> None:
    ours = TransformerDecoderLayer(16, 4, 32, 0.0).eval()
    peer = nn.TransformerDecoderLayer(16, 4, 32, 0.0, norm_first=False).eval()
    peer.load_state_dict(ours.state_dict())
    tgt, memory = torch.randn(1, 2, 16), torch.randn(9, 2, 16)
    with torch.no_grad():
        torch.testing.assert_close(
            ours(tgt, memory, torch.zeros_like(memory), torch.zeros_like(tgt), None),
            peer(tgt, memory),
        )


def test_positions_enter_queries_and_keys_only() -> None:
    layer = TransformerEncoderLayer(8, 1, 16, 0.0).eval()
    src = torch.randn(5, 1, 8)
    pos = torch.randn(5, 1, 8)
    with torch.no_grad():
        # Feeding src + pos as the input also puts pos into the values (and the residual); our
        # layer keeps it out of them, so the two must differ.
        assert not torch.allclose(
            layer(src, pos, None), layer(src + pos, torch.zeros_like(pos), None)
        )
    stark = Transformer(256, 8, 6, 6, 2048, 0.1)
    assert sum(p.numel() for p in stark.parameters()) == 17_363_456  # stark.md §4.2
    assert "decoder.norm.weight" in stark.state_dict()
    assert not any(k.startswith("encoder.norm") for k in stark.state_dict())
    hs, memory = stark.eval()(
        torch.randn(464, 2, 256), torch.randn(464, 2, 256), torch.randn(1, 256)
    )
    assert hs.shape == (1, 2, 256) and memory.shape == (464, 2, 256)
