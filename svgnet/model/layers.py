"""Building blocks shared by every part of SVG-Net: residual MLPs and a transformer that
computes only the real tokens of a padded batch.

Letters: ``R`` independent rows (sequences) of a batch, ``L`` tokens per row, ``D`` width,
``F`` feed-forward width, ``A`` attention heads, ``n`` real tokens of a batch (over all
rows), ``m`` read-out tokens.

The transformer is written out (nanoGPT style) instead of ``nn.TransformerEncoder`` because
the decoder must return the attention of one token over all tokens, and because most of a
scene batch is padding: a map path uses 2-16 of its 16 command slots (5 on average in the
simulated towns), a scene 6-16 of its 16 agent slots. It runs in one of two layouts:

- **dense** (``Transformer.forward``): a padded ``[R, L, D]`` grid and its key mask. Every
  slot is computed; padding keys get attention weight exactly 0, and a row with no real key
  gives finite numbers (0 from the attention). For short or unpadded rows (the
  reconstruction decoder, glyph classifiers, the history transformer).
- **packed** (``Transformer.packed``): only the real tokens, ``[n, D]``, with a
  :class:`Packing` that says where they sit in the ``[R, L]`` grid. Everything that acts on
  one token (LayerNorm, the qkv and output projections, the feed-forward: nearly all the
  multiply-adds) runs on the ``n`` real tokens; only the attention needs rows, and it runs
  on small grids that the Packing groups rows into by length (rows of up to 2, 4, 8, ...
  slots), so a 2-command path is not attended as 16. The result equals the dense layout's
  at the real tokens (up to float rounding), whatever the padding holds.

Attention is ``torch.nn.functional.scaled_dot_product_attention`` (fused on CPU and CUDA);
the one place that needs the weights, the decoder's read-out of the main agent, computes
them explicitly for that single query (``Transformer.packed(..., readout=...)``), and in
the last layer only the read-out tokens are computed at all. Layers are pre-LayerNorm as in
DeepSVG's ``TransformerEncoderLayerImproved``; the stack ends with a LayerNorm.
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


def feed_forward(dims: list[int]) -> nn.Sequential:
    """Linear layers of widths ``dims[0] -> ... -> dims[-1]`` with ReLU between them (not after)."""
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(dims[:-1], dims[1:])):
        layers.append(nn.Linear(a, b))
        if i < len(dims) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


#: Rows up to this many tokens are attended with elementwise products (see SelfAttention._attend).
ELEMENTWISE_MAX_L = 2


def _bucket_lengths(L: int) -> list[int]:
    """Row lengths a Packing groups rows into: 2, 4, 8, ... below L, then L."""
    out, b = [], 2
    while b < L:
        out.append(b)
        b *= 2
    return out + [L]


class _Bucket:
    """Rows of one length group: its ``t`` tokens (a slice of the packed axis) sit at ``slot``
    [t] of the flattened [r, l] grid whose key mask is ``mask`` [r, l]."""

    __slots__ = ("slot", "mask", "rows", "length")

    def __init__(self, slot, mask, length):
        self.slot, self.mask, self.length = slot, mask, length
        self.rows = mask.shape[0]


class Packing:
    """Where the real tokens of a padded ``[R, L]`` batch are, for :meth:`Transformer.packed`.

    For the attention, rows are grouped by their extent (last real slot + 1) into the lengths
    2, 4, 8, ... up to L (``buckets=False``: one group of length L), and each group is
    attended as an ``[r, l]`` grid; a row with no real token is in none, and a group with no
    row is left out. The packed tokens are the real tokens group after group, row-major
    within a group, so a group's tokens are one slice of the packed axis: ``x_packed =
    x_grid.reshape(R * L, D)[packing.flat]``. The grouping is computed once per batch (a few
    index tensors, no loop over samples) and shared by every layer.

    Parameters
    ----------
    mask : [R, L] bool, True at the real tokens (any pattern; real tokens need not come first).
    """

    def __init__(self, mask: torch.Tensor, buckets: bool = True):
        R, L = mask.shape
        self.shape, self.mask = (R, L), mask
        self.counts = mask.sum(1)                                             # [R] real tokens per row
        slots = torch.arange(1, L + 1, device=mask.device)
        extent = (mask * slots).amax(1)                                       # [R] last real slot + 1 (0: empty)
        self.buckets: list[_Bucket] = []
        flat, lo = [], 0
        for length in (_bucket_lengths(L) if buckets else [L]):
            rows = ((extent > lo) & (extent <= length)).nonzero().squeeze(1)  # [r]
            m = mask.index_select(0, rows)[:, :length]                        # [r, l]
            slot = m.reshape(-1).nonzero().squeeze(1)                         # [t] slots in the group's grid
            local = torch.div(slot, length, rounding_mode="floor")            # [t] row within the group
            lo = length
            # An empty group costs kernel launches in every layer: left out, except while
            # torch.export traces (sizes are symbolic there, and an empty group is harmless).
            if not torch.compiler.is_compiling() and slot.shape[0] == 0:
                continue
            flat.append(rows.index_select(0, local) * L + slot - local * length)  # [t] r * L + l
            self.buckets.append(_Bucket(slot, m, length))
        self.flat = torch.cat(flat) if flat else mask.new_zeros(0, dtype=torch.long)  # [n] positions in the [R, L] grid
        self.row = torch.div(self.flat, L, rounding_mode="floor")             # [n] row of each token
        self.sizes = [b.slot.shape[0] for b in self.buckets]                  # tokens per group

    @property
    def n(self) -> int:
        return self.flat.shape[0]

    def pack(self, x: torch.Tensor) -> torch.Tensor:
        """A grid [R, L, C] -> its real tokens [n, C]."""
        return x.reshape(-1, x.shape[-1]).index_select(0, self.flat)

    def unpack(self, x: torch.Tensor) -> torch.Tensor:
        """Real tokens [n, C] -> the grid [R, L, C], 0 at padding."""
        R, L = self.shape
        return x.new_zeros(R * L, x.shape[-1]).index_copy(0, self.flat, x).view(R, L, -1)

    def mean(self, x: torch.Tensor) -> torch.Tensor:
        """Real tokens [n, C] -> each row's mean [R, C] (0 for a row with no real token)."""
        total = x.new_zeros(self.shape[0], x.shape[-1]).index_add(0, self.row, x)  # [R, C]
        return total / self.counts.clamp(min=1).unsqueeze(1).to(x.dtype)


class SelfAttention(nn.Module):
    """Multi-head self-attention with a key padding mask."""

    def __init__(self, d: int, n_heads: int, dropout: float = 0.0):
        super().__init__()
        if d % n_heads:
            raise ValueError(f"width {d} is not divisible by {n_heads} heads")
        self.n_heads = n_heads
        self.qkv = nn.Linear(d, 3 * d)
        self.proj = nn.Linear(d, d)
        self.drop = nn.Dropout(dropout)

    def _attend(self, qkv: torch.Tensor, key_mask: torch.Tensor) -> torch.Tensor:
        """qkv [R, L, 3D], key_mask [R, L] -> [R, L, D] (before the output projection)."""
        R, L, D3 = qkv.shape
        A = self.n_heads
        p = self.drop.p if self.training else 0.0
        if L <= ELEMENTWISE_MAX_L:
            # Rows of 1-2 tokens (most map paths: M + L): elementwise products instead of
            # R x A matrix products of 2 x 2, which cost ~10x more in kernel overhead.
            q, k, v = qkv.view(R, L, 3, A, D3 // (3 * A)).unbind(2)          # 3 x [R, L, A, D/A]
            scores = (q.unsqueeze(2) * k.unsqueeze(1)).sum(-1) / math.sqrt(D3 // (3 * A))  # [R, Lq, Lk, A]
            scores = scores.masked_fill(~key_mask[:, None, :, None], torch.finfo(scores.dtype).min)
            weights = F.dropout(scores.softmax(dim=2), p)                     # [R, Lq, Lk, A]
            return (weights.unsqueeze(-1) * v.unsqueeze(1)).sum(2).reshape(R, L, D3 // 3)  # [R, L, D]
        q, k, v = qkv.view(R, L, 3, A, D3 // (3 * A)).permute(2, 0, 3, 1, 4)  # 3 x [R, A, L, D/A]
        y = F.scaled_dot_product_attention(q, k, v, attn_mask=key_mask[:, None, None, :], dropout_p=p)
        return y.transpose(1, 2).reshape(R, L, D3 // 3)                      # [R, A, L, D/A] -> [R, L, D]

    def forward(self, x: torch.Tensor, key_mask: torch.Tensor) -> torch.Tensor:
        """Dense: x [R, L, D], key_mask [R, L] (True = a real token) -> [R, L, D].

        Padding keys get weight exactly 0; a row with no real key gives finite numbers.
        """
        return self.proj(self._attend(self.qkv(x), key_mask))

    def packed(self, x: torch.Tensor, packing: Packing) -> torch.Tensor:
        """Packed: real tokens x [n, D] -> [n, D]; each length group attended as its own grid."""
        qkv = self.qkv(x)                                                     # [n, 3D]
        out = []
        for b, part in zip(packing.buckets, qkv.split(packing.sizes)):       # [t, 3D] each
            if not torch.compiler.is_compiling() and part.shape[0] == b.rows * b.length:
                grid = part                                                   # every slot real: the grid itself
            else:
                grid = part.new_zeros(b.rows * b.length, part.shape[1]).index_put_((b.slot,), part)
            y = self._attend(grid.view(b.rows, b.length, part.shape[1]), b.mask)  # [r, l, D]
            out.append(y.reshape(-1, x.shape[1]) if grid is part else y.reshape(-1, x.shape[1])[b.slot])
        return self.proj(torch.cat(out) if out else x[:0])                    # [n, D]

    def readout(self, x: torch.Tensor, packing: Packing, queries: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """Only the tokens ``queries`` [m] (packed positions) as queries, over all keys of
        their rows -> ([m, D], head-averaged weights [m, L] over the rows' slots, 0 at padding)."""
        D, L = x.shape[1], packing.shape[1]
        A = self.n_heads
        w_q, w_kv = self.qkv.weight.split([D, 2 * D])
        b_q, b_kv = self.qkv.bias.split([D, 2 * D])
        q = F.linear(x.index_select(0, queries), w_q, b_q).view(-1, A, 1, D // A)  # [m, A, 1, D/A]
        kv = packing.unpack(F.linear(x, w_kv, b_kv))                          # [R, L, 2D]
        rows = packing.row.index_select(0, queries)                           # [m]
        k, v = kv.index_select(0, rows).view(-1, L, 2, A, D // A).permute(2, 0, 3, 1, 4)  # 2 x [m, A, L, D/A]
        scores = q @ k.transpose(-2, -1) / math.sqrt(D // A)                  # [m, A, 1, L]
        keys = packing.mask.index_select(0, rows)                             # [m, L]
        scores = scores.masked_fill(~keys[:, None, None, :], torch.finfo(scores.dtype).min)
        weights = scores.softmax(dim=-1)                                      # [m, A, 1, L]
        y = (self.drop(weights) @ v).reshape(-1, D)                           # [m, D]
        return self.proj(y), weights.mean(dim=1)[:, 0]                        # [m, D], [m, L]


class TransformerLayer(nn.Module):
    """Pre-LayerNorm transformer encoder layer: attention then a ReLU feed-forward, both residual."""

    def __init__(self, d: int, n_heads: int, d_ff: int, dropout: float = 0.0):
        super().__init__()
        self.ln1 = nn.LayerNorm(d)
        self.attn = SelfAttention(d, n_heads, dropout)
        self.ln2 = nn.LayerNorm(d)
        self.ff = nn.Sequential(nn.Linear(d, d_ff), nn.ReLU(), nn.Linear(d_ff, d))
        self.drop = nn.Dropout(dropout)

    def _ff(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        x = x + self.drop(a)
        return x + self.drop(self.ff(self.ln2(x)))

    def forward(self, x: torch.Tensor, key_mask: torch.Tensor) -> torch.Tensor:
        """Dense: x [R, L, D], key_mask [R, L] -> [R, L, D]."""
        return self._ff(x, self.attn(self.ln1(x), key_mask))

    def packed(self, x: torch.Tensor, packing: Packing) -> torch.Tensor:
        """Packed: real tokens x [n, D] -> [n, D]."""
        return self._ff(x, self.attn.packed(self.ln1(x), packing))

    def readout(self, x: torch.Tensor, packing: Packing, queries: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """Packed, only the tokens ``queries`` [m] computed -> ([m, D], attention weights [m, L])."""
        a, weights = self.attn.readout(self.ln1(x), packing, queries)
        return self._ff(x.index_select(0, queries), a), weights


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

    def _layer(self, i: int) -> TransformerLayer:
        return self.layers[i % len(self.layers)]

    def forward(self, x: torch.Tensor, key_mask: torch.Tensor) -> torch.Tensor:
        """Dense: x [R, L, D], key_mask [R, L] -> [R, L, D] (every slot computed)."""
        for i in range(self.n_layers):
            x = self._layer(i)(x, key_mask)
        return self.ln(x)

    def packed(self, x: torch.Tensor, packing: Packing, readout: torch.Tensor | None = None
               ) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor | None]:
        """Packed: the real tokens x [n, D] of ``packing`` -> [n, D].

        With ``readout`` [m] (packed positions): the last layer computes only those tokens,
        and the result is ([m, D], their attention weights [m, L] over their rows' slots in
        the last layer, mean over heads; None with no layers).
        """
        last = self.n_layers - 1 if readout is not None else self.n_layers
        for i in range(max(last, 0)):
            x = self._layer(i).packed(x, packing)
        if readout is None:
            return self.ln(x)
        if self.n_layers == 0:
            return self.ln(x.index_select(0, readout)), None
        x, weights = self._layer(last).readout(x, packing, readout)
        return self.ln(x), weights
