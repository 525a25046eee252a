"""DeepSVG-style embedding of SVG commands (Carlier et al. 2020, section 3.2 and its code).

Letters: ``B`` batch, ``P`` paths, ``S`` commands per path, ``D`` = d_m.

DeepSVG embeds a command as ``command_embed(type) + Linear(concat(arg_embed(arg_i)))`` plus a
learned position embedding, where ``arg_embed`` is a lookup table over 256 quantized values.
Our arguments are continuous metres, so the lookup table becomes a linear map: the 8 argument
values (4 slots x (x, y)), unused slots zeroed, divided by ``COORD_SCALE_M``, go through one
``Linear(8, D)`` (a lookup-then-linear on a continuous value collapses to a linear map anyway).
The command type tells the network which slots are real, so the slot mask is not an input.
A path-kind embedding (centerline, boundary, ...) is added to every command of the path.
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


class CommandEmbedding(nn.Module):
    """Commands of every path -> one d_m vector per command."""

    def __init__(self, config: ModelConfig):
        super().__init__()
        self.command = nn.Embedding(N_COMMANDS, config.d_m)
        self.args = nn.Linear(N_ARGS, config.d_m)
        self.position = nn.Embedding(config.max_commands, config.d_m)  # DeepSVG's PositionalEncodingLUT
        self.kind = nn.Embedding(config.n_path_kinds, config.d_m)

    def _check(self, S: int) -> None:
        if S > self.position.num_embeddings:
            raise ValueError(f"{S} commands per path, but the model was built for max_commands="
                             f"{self.position.num_embeddings}")

    def forward(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """path_cmd [B, P, S], path_args [B, P, S, 4, 2], path_arg_mask, path_kind -> [B, P, S, D]."""
        cmd = batch["path_cmd"]                                               # [B, P, S]
        B, P, S = cmd.shape
        self._check(S)
        used = batch["path_arg_mask"].unsqueeze(-1)                           # [B, P, S, 4, 1]
        args = torch.where(used, batch["path_args"], 0.0)                     # [B, P, S, 4, 2]
        args = args.reshape(B, P, S, N_ARGS) / COORD_SCALE_M                  # [B, P, S, 8]
        x = self.command(cmd) + self.args(args)                               # [B, P, S, D]
        x = x + self.position(torch.arange(S, device=cmd.device))             # [S, D] broadcast
        kind = batch["path_kind"].clamp(min=0)  # padding rows may carry -1; they are masked later
        return x + self.kind(kind).unsqueeze(2)                               # [B, P, 1, D] broadcast

    def tokens(self, batch: dict[str, torch.Tensor], flat: torch.Tensor) -> torch.Tensor:
        """The commands at ``flat`` [n] (positions in the flattened [B, P, S] grid) -> [n, D]:
        :meth:`forward` at those positions only, without building the [B, P, S, D] grid."""
        cmd = batch["path_cmd"]                                               # [B, P, S]
        S = cmd.shape[2]
        self._check(S)
        used = batch["path_arg_mask"].reshape(-1, 4, 1).index_select(0, flat)  # [n, 4, 1]
        args = batch["path_args"].reshape(-1, 4, 2).index_select(0, flat)     # [n, 4, 2]
        args = torch.where(used, args, 0.0).reshape(-1, N_ARGS) / COORD_SCALE_M  # [n, 8]
        row = torch.div(flat, S, rounding_mode="floor")                       # [n] b * P + p
        x = self.command(cmd.reshape(-1).index_select(0, flat)) + self.args(args)  # [n, D]
        x = x + self.position(flat - row * S)                                 # [n, D]
        kind = batch["path_kind"].reshape(-1).index_select(0, row).clamp(min=0)  # [n]
        return x + self.kind(kind)                                            # [n, D]
