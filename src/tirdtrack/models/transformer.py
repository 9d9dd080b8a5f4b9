"""DETR-style post-norm transformer encoder–decoder as in STARK (stark.md §1.4).

Sequence-first tensors ``(L, B, D)`` as in DETR, so parameter names and shapes equal the official
ones (``self_attn.in_proj_weight`` …). Positions are re-added to queries and keys (never values) in
every layer; the decoder has a final LayerNorm, the encoder none. ``key_padding_mask`` (B, L) bool,
True = ignore, is passed only when some input really has padding; ``None`` keeps the graph free of
boolean ops.
"""

from __future__ import annotations

import torch
from torch import nn

__all__ = ["Transformer", "TransformerDecoderLayer", "TransformerEncoderLayer"]


class TransformerEncoderLayer(nn.Module):
    """Post-norm self-attention + FFN block."""

    def __init__(self, d_model: int, nhead: int, dim_feedforward: int, dropout: float) -> None:
        super().__init__()
        self.self_attn = nn.MultiheadAttention(d_model, nhead, dropout=dropout)
        self.linear1 = nn.Linear(d_model, dim_feedforward)
        self.dropout = nn.Dropout(dropout)
        self.linear2 = nn.Linear(dim_feedforward, d_model)
        self.norm1 = nn.LayerNorm(d_model)
        self.norm2 = nn.LayerNorm(d_model)
        self.dropout1 = nn.Dropout(dropout)
        self.dropout2 = nn.Dropout(dropout)

    def forward(
        self, src: torch.Tensor, pos: torch.Tensor, key_padding_mask: torch.Tensor | None
    ) -> torch.Tensor:
        # Positions join queries and keys only (DETR), never the values.
        qk = src + pos
        attn = self.self_attn(qk, qk, src, key_padding_mask=key_padding_mask, need_weights=False)[0]
        src = self.norm1(src + self.dropout1(attn))
        ffn = self.linear2(self.dropout(torch.relu(self.linear1(src))))
        return self.norm2(src + self.dropout2(ffn))


class TransformerDecoderLayer(nn.Module):
    """Post-norm self-attention, cross-attention and FFN block."""

    def __init__(self, d_model: int, nhead: int, dim_feedforward: int, dropout: float) -> None:
        super().__init__()
        self.self_attn = nn.MultiheadAttention(d_model, nhead, dropout=dropout)
        self.multihead_attn = nn.MultiheadAttention(d_model, nhead, dropout=dropout)
        self.linear1 = nn.Linear(d_model, dim_feedforward)
        self.dropout = nn.Dropout(dropout)
        self.linear2 = nn.Linear(dim_feedforward, d_model)
        self.norm1 = nn.LayerNorm(d_model)
        self.norm2 = nn.LayerNorm(d_model)
        self.norm3 = nn.LayerNorm(d_model)
        self.dropout1 = nn.Dropout(dropout)
        self.dropout2 = nn.Dropout(dropout)
        self.dropout3 = nn.Dropout(dropout)

    def forward(
        self,
        tgt: torch.Tensor,
        memory: torch.Tensor,
        pos: torch.Tensor,
        query_pos: torch.Tensor,
        key_padding_mask: torch.Tensor | None,
    ) -> torch.Tensor:
        q = tgt + query_pos
        attn = self.self_attn(q, q, tgt, need_weights=False)[0]
        tgt = self.norm1(tgt + self.dropout1(attn))
        attn = self.multihead_attn(
            tgt + query_pos,
            memory + pos,
            memory,
            key_padding_mask=key_padding_mask,
            need_weights=False,
        )[0]
        tgt = self.norm2(tgt + self.dropout2(attn))
        ffn = self.linear2(self.dropout(torch.relu(self.linear1(tgt))))
        return self.norm3(tgt + self.dropout3(ffn))


class _Encoder(nn.Module):
    def __init__(self, layers: list[TransformerEncoderLayer]) -> None:
        super().__init__()
        self.layers = nn.ModuleList(layers)

    def forward(
        self, src: torch.Tensor, pos: torch.Tensor, key_padding_mask: torch.Tensor | None
    ) -> torch.Tensor:
        for layer in self.layers:
            src = layer(src, pos, key_padding_mask)
        return src


class _Decoder(nn.Module):
    def __init__(self, layers: list[TransformerDecoderLayer], d_model: int) -> None:
        super().__init__()
        self.layers = nn.ModuleList(layers)
        self.norm = nn.LayerNorm(d_model)

    def forward(
        self,
        tgt: torch.Tensor,
        memory: torch.Tensor,
        pos: torch.Tensor,
        query_pos: torch.Tensor,
        key_padding_mask: torch.Tensor | None,
    ) -> torch.Tensor:
        for layer in self.layers:
            tgt = layer(tgt, memory, pos, query_pos, key_padding_mask)
        return self.norm(tgt)


class Transformer(nn.Module):
    """Encoder (``enc_layers``, may be 0) + decoder (``dec_layers``) + final decoder LayerNorm.

    Parameters with more than one dimension get Xavier-uniform init, as DETR / STARK do.
    """

    def __init__(
        self,
        d_model: int = 256,
        nhead: int = 8,
        enc_layers: int = 6,
        dec_layers: int = 6,
        dim_feedforward: int = 2048,
        dropout: float = 0.1,
    ) -> None:
        super().__init__()
        self.d_model = d_model
        self.encoder = _Encoder(
            [
                TransformerEncoderLayer(d_model, nhead, dim_feedforward, dropout)
                for _ in range(enc_layers)
            ]
        )
        self.decoder = _Decoder(
            [
                TransformerDecoderLayer(d_model, nhead, dim_feedforward, dropout)
                for _ in range(dec_layers)
            ],
            d_model,
        )
        # DETR's _reset_parameters: biases, LayerNorms and the query keep PyTorch defaults.
        for p in self.parameters():
            if p.dim() > 1:
                nn.init.xavier_uniform_(p)

    def forward(
        self,
        src: torch.Tensor,
        pos: torch.Tensor,
        query_embed: torch.Tensor,
        key_padding_mask: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Run encoder and decoder.

        Args:
            src, pos: ``(L, B, D)`` tokens and their positional (+ modality) embeddings.
            query_embed: ``(Q, D)`` learned queries (STARK: Q = 1); the decoder target starts at 0.
            key_padding_mask: ``(B, L)`` bool, True = padded token, or ``None``.

        Returns:
            ``hs`` ``(Q, B, D)`` decoder output and ``memory`` ``(L, B, D)`` encoder output.
        """
        batch = src.shape[1]
        query_pos = query_embed.unsqueeze(1).expand(-1, batch, -1)
        memory = self.encoder(src, pos, key_padding_mask)
        # The decoder target starts at zero; the learned query enters only as query_pos.
        tgt = torch.zeros_like(query_pos)
        hs = self.decoder(tgt, memory, pos, query_pos, key_padding_mask)
        return hs, memory
