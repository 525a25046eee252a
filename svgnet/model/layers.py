"""Building blocks shared by every part of SVG-Net: residual MLPs and a readable transformer.

Letters: ``R`` independent rows (sequences) of a batch, ``L`` tokens per row, ``D`` width,
``F`` feed-forward width, ``A`` attention heads.

The transformer is written out (nanoGPT style) instead of ``nn.TransformerEncoder`` because
the decoder must return the attention of one token over all tokens, and because rows whose
tokens are all padding (a path row with no commands, an agent with no observed frame) must
give finite numbers instead of the NaN that ``softmax`` over an all ``-inf`` row gives.
Layers are pre-LayerNorm as in DeepSVG's ``TransformerEncoderLayerImproved``; the stack ends
with a LayerNorm.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

#: Coordinates enter the network divided by this (metres) and predictions leave multiplied
#: by it, so that the network works with numbers of order 1. 50 m is about the map radius
#: (DataConfig.path_radius = 60 m) and the distance a car covers in the 3 s horizon.
COORD_SCALE_M = 50.0


def masked_mean(x: torch.Tensor, mask: torch.Tensor, dim: int) -> torch.Tensor:
    """Mean of ``x`` over ``dim`` where ``mask`` is True; 0 (not NaN) where no entry is.

    ``mask`` has the shape of ``x`` without its last (feature) dimension.
    """
    w = mask.unsqueeze(-1).to(x.dtype)                                  # [..., L, 1]
    return (x * w).sum(dim) / w.sum(dim).clamp(min=1.0)


class ResidualBlock(nn.Module):
    """``x + Linear(ReLU(Linear(x)))``: one block of the paper's Residual_n networks."""

    def __init__(self, dim: int, dropout: float = 0.0):
        super().__init__()
        self.fc1 = nn.Linear(dim, dim)
        self.fc2 = nn.Linear(dim, dim)
        self.drop = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.drop(self.fc2(F.relu(self.fc1(x))))


def residual_mlp(dim: int, n_blocks: int, dropout: float = 0.0) -> nn.Sequential:
    """The paper's ``Residual_n``: ``n`` residual blocks of constant width ``dim``."""
    return nn.Sequential(*[ResidualBlock(dim, dropout) for _ in range(n_blocks)])


def mlp(dims: list[int]) -> nn.Sequential:
    """Linear layers of widths ``dims[0] -> ... -> dims[-1]`` with ReLU between them (not after)."""
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(dims[:-1], dims[1:])):
        layers.append(nn.Linear(a, b))
        if i < len(dims) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class SelfAttention(nn.Module):
    """Multi-head self-attention with a key padding mask; also returns the head-averaged weights."""

    def __init__(self, d: int, n_heads: int, dropout: float = 0.0):
        super().__init__()
        if d % n_heads:
            raise ValueError(f"width {d} is not divisible by {n_heads} heads")
        self.n_heads = n_heads
        self.qkv = nn.Linear(d, 3 * d)
        self.proj = nn.Linear(d, d)
        self.drop = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor, key_mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """x [R, L, D], key_mask [R, L] (True = a real token) -> ([R, L, D], weights [R, L, L]).

        Padding keys get weight exactly 0. A row with no real key attends uniformly (finite
        output, which the caller masks out later).
        """
        R, L, D = x.shape
        A = self.n_heads
        q, k, v = self.qkv(x).view(R, L, 3, A, D // A).permute(2, 0, 3, 1, 4)  # 3 x [R, A, L, D/A]
        scores = q @ k.transpose(-2, -1) / math.sqrt(D // A)                  # [R, A, L, L]
        # The most negative finite number, not -inf: an all-padding row stays finite.
        scores = scores.masked_fill(~key_mask[:, None, None, :], torch.finfo(scores.dtype).min)
        weights = scores.softmax(dim=-1)                                      # [R, A, L, L]
        y = self.drop(weights) @ v                                            # [R, A, L, D/A]
        y = y.transpose(1, 2).reshape(R, L, D)                                # [R, L, D]
        return self.proj(y), weights.mean(dim=1)                              # [R, L, D], [R, L, L]


class TransformerLayer(nn.Module):
    """Pre-LayerNorm transformer encoder layer: attention then a ReLU feed-forward, both residual."""

    def __init__(self, d: int, n_heads: int, d_ff: int, dropout: float = 0.0):
        super().__init__()
        self.ln1 = nn.LayerNorm(d)
        self.attn = SelfAttention(d, n_heads, dropout)
        self.ln2 = nn.LayerNorm(d)
        self.ff = nn.Sequential(nn.Linear(d, d_ff), nn.ReLU(), nn.Linear(d_ff, d))
        self.drop = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor, key_mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """x [R, L, D], key_mask [R, L] -> ([R, L, D], attention weights [R, L, L])."""
        a, weights = self.attn(self.ln1(x), key_mask)
        x = x + self.drop(a)
        x = x + self.drop(self.ff(self.ln2(x)))
        return x, weights


class Transformer(nn.Module):
    """``n_layers`` transformer layers and a final LayerNorm.

    ``shared=True`` is ALBERT's cross-layer sharing: one layer's weights applied ``n_layers``
    times (the paper's "Albert network" ablation).
    """

    def __init__(self, d: int, n_heads: int, d_ff: int, n_layers: int, dropout: float = 0.0,
                 shared: bool = False):
        super().__init__()
        self.n_layers = n_layers
        n_distinct = 1 if shared else n_layers
        self.layers = nn.ModuleList([TransformerLayer(d, n_heads, d_ff, dropout) for _ in range(n_distinct)])
        self.ln = nn.LayerNorm(d)

    def forward(self, x: torch.Tensor, key_mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """x [R, L, D], key_mask [R, L] -> ([R, L, D], the last layer's attention [R, L, L])."""
        weights = x.new_zeros(())
        for i in range(self.n_layers):
            x, weights = self.layers[i % len(self.layers)](x, key_mask)
        return self.ln(x), weights
