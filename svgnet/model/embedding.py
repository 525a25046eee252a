"""DeepSVG-style embedding of SVG commands (Carlier et al. 2020, section 3.2 and its code).

Letters: ``B`` batch, ``P`` paths, ``S`` commands per path, ``D`` = d_m.

DeepSVG embeds a command as ``command_embed(type) + Linear(concat(arg_embed(arg_i)))`` plus a
learned position embedding, where ``arg_embed`` is a lookup table over 256 quantized values.
Our arguments are continuous metres, so the lookup table becomes a linear map: the 8 argument
values (4 slots x (x, y)), unused slots zeroed, divided by ``COORD_SCALE_M``, go through one
``Linear(8, D)`` (a lookup-then-linear on a continuous value collapses to a linear map anyway).
The command type tells the network which slots are real, so the slot mask is not an input.
A path-kind embedding (centerline, boundary, ...) is added to every command of the path.

``ModelConfig.arg_embedding`` adds a nonlinear view of the same values to that linear map,
because one linear map gives the first layer only a plane in coordinate space, and outlines
differ in small turns (``l`` and ``I``, ``O`` and ``0``):

- "fourier": ``Linear(sin, cos of pi 2^k v)`` for k = 0..5 (NeRF's positional encoding; the
  scale 1/``COORD_SCALE_M`` puts a scene's or drawing's extent at about [-1, 1], so the
  octaves resolve 1 down to 1/32 of it);
- "quantized": DeepSVG's own: each value clamped to [-1, 1], cut into 256 bins, looked up in
  one shared table of width 64 (a 257th entry for unused slots), the 8 lookups concatenated
  and mapped by ``Linear(8 x 64, D)``. The linear map stays beside it, so positions finer than
  a bin (0.4 m in a scene) are not lost.

Measured on font glyphs (README, issue 12's table), neither beat the linear map on unseen font
families, so "linear" stays the default.
"""

from __future__ import annotations

import torch
from torch import nn

from ..config import ModelConfig
from .layers import COORD_SCALE_M

#: svgkit command ids M, L, C, Z, END (svgkit.tensors.CMD_*).
N_COMMANDS = 5
#: Argument values per command: 4 slots (start, control 1, control 2, end) x (x, y).
N_ARGS = 8
#: Standard deviation of the command, position and kind tables at initialization (nanoGPT's).
#: At torch's N(0, 1) their sum drowns the coordinates' linear map (std about 0.3): after
#: resampling every glyph is the same sequence of cubics at the same positions, so the tokens
#: differed by that small part only, and from scratch the `cpu` preset read 7 % of the training
#: glyphs after 6 epochs (25 % at 0.02), the `paper` preset 4 % (33 % at lr 1e-4).
EMBED_STD = 0.02
#: "fourier": octaves of sin/cos per value. "quantized": bins per value, table width.
N_OCTAVES, N_BINS, BIN_WIDTH = 6, 256, 64


class ArgFeatures(nn.Module):
    """The nonlinear view added to the linear one: argument values [..., 8] (scaled, unused
    slots 0) and their use mask [..., 8] -> [..., D]."""

    def __init__(self, kind: str, d: int):
        super().__init__()
        self.kind = kind
        if kind == "fourier":
            self.register_buffer("freq", torch.pi * 2.0 ** torch.arange(N_OCTAVES), persistent=False)
            self.out = nn.Linear(2 * N_OCTAVES * N_ARGS, d)
        elif kind == "quantized":
            self.table = nn.Embedding(N_BINS + 1, BIN_WIDTH)
            self.out = nn.Linear(N_ARGS * BIN_WIDTH, d)
        else:
            raise ValueError(f"arg_embedding={kind!r}; choose linear, fourier or quantized")

    def forward(self, args: torch.Tensor, used: torch.Tensor) -> torch.Tensor:
        if self.kind == "fourier":
            a = args.unsqueeze(-1) * self.freq                                # [..., 8, F]
            f = torch.cat([a.sin(), a.cos()], -1) * used.unsqueeze(-1)        # [..., 8, 2F]; unused -> 0
            return self.out(f.flatten(-2))                                    # [..., 8 * 2F] -> [..., D]
        b = ((args.clamp(-1.0, 1.0) + 1.0) * (N_BINS / 2)).long().clamp(max=N_BINS - 1)  # [..., 8] 0..255
        b = torch.where(used, b, N_BINS)                                      # unused slots: entry 256
        return self.out(self.table(b).flatten(-2))                            # [..., 8 * 64] -> [..., D]


class CommandEmbedding(nn.Module):
    """Commands of every path -> one d_m vector per command."""

    def __init__(self, config: ModelConfig):
        super().__init__()
        self.command = nn.Embedding(N_COMMANDS, config.d_m)
        self.args = nn.Linear(N_ARGS, config.d_m)
        # Only when asked: a "linear" model keeps the state-dict keys of checkpoints before it.
        self.arg_features = (ArgFeatures(config.arg_embedding, config.d_m)
                             if config.arg_embedding != "linear" else None)
        self.position = nn.Embedding(config.max_commands, config.d_m)  # DeepSVG's PositionalEncodingLUT
        self.kind = nn.Embedding(config.n_path_kinds, config.d_m)
        for table in (self.command, self.position, self.kind):
            nn.init.normal_(table.weight, std=EMBED_STD)

    def _args(self, args: torch.Tensor, used: torch.Tensor) -> torch.Tensor:
        """Scaled argument values [..., 8] and their use mask [..., 8] -> [..., D]."""
        x = self.args(args)
        return x if self.arg_features is None else x + self.arg_features(args, used)

    def _check(self, S: int) -> None:
        if S > self.position.num_embeddings:
            raise ValueError(f"{S} commands per path, but the model was built for max_commands="
                             f"{self.position.num_embeddings}")

    def forward(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """path_cmd [B, P, S], path_args [B, P, S, 4, 2], path_arg_mask, path_kind -> [B, P, S, D]."""
        cmd = batch["path_cmd"]                                               # [B, P, S]
        B, P, S = cmd.shape
        self._check(S)
        used = batch["path_arg_mask"].unsqueeze(-1).expand(B, P, S, 4, 2)     # [B, P, S, 4, 2]
        args = torch.where(used, batch["path_args"], 0.0)                     # [B, P, S, 4, 2]
        args = args.reshape(B, P, S, N_ARGS) / COORD_SCALE_M                  # [B, P, S, 8]
        x = self.command(cmd) + self._args(args, used.reshape(B, P, S, N_ARGS))  # [B, P, S, D]
        x = x + self.position(torch.arange(S, device=cmd.device))             # [S, D] broadcast
        kind = batch["path_kind"].clamp(min=0)  # padding rows may carry -1; they are masked later
        return x + self.kind(kind).unsqueeze(2)                               # [B, P, 1, D] broadcast

    def tokens(self, batch: dict[str, torch.Tensor], flat: torch.Tensor) -> torch.Tensor:
        """The commands at ``flat`` [n] (positions in the flattened [B, P, S] grid) -> [n, D]:
        :meth:`forward` at those positions only, without building the [B, P, S, D] grid."""
        cmd = batch["path_cmd"]                                               # [B, P, S]
        S = cmd.shape[2]
        self._check(S)
        used = batch["path_arg_mask"].reshape(-1, 4, 1).index_select(0, flat).expand(-1, 4, 2)  # [n, 4, 2]
        args = batch["path_args"].reshape(-1, 4, 2).index_select(0, flat)     # [n, 4, 2]
        args = torch.where(used, args, 0.0).reshape(-1, N_ARGS) / COORD_SCALE_M  # [n, 8]
        row = torch.div(flat, S, rounding_mode="floor")                       # [n] b * P + p
        x = self.command(cmd.reshape(-1).index_select(0, flat)) + self._args(args, used.reshape(-1, N_ARGS))  # [n, D]
        x = x + self.position(flat - row * S)                                 # [n, D]
        kind = batch["path_kind"].reshape(-1).index_select(0, row).clamp(min=0)  # [n]
        return x + self.kind(kind)                                            # [n, D]
