"""History encoders f_Hist: an observed trajectory -> one latent of width d_z.

Letters: ``B`` batch, ``N`` other agents, ``T`` observed steps, ``Z`` = d_z; ``...`` is any
leading shape ([B] for the main agent, [B, N] for the others).

Inputs are in the focal frame (metres), divided by ``COORD_SCALE_M``. Missing frames are
zeroed, and because a zero reads as "at the focal agent's last position", the validity of
each frame is given too: the flattened input is (x_1, y_1, ..., x_T, y_T, v_1, ..., v_T),
3 T = 60 values for T = 20 (the paper's d_h = 2 T = 40 plus the T validity flags).

"residual" (the paper): ``Lin(Residual_n(X))``, n = n_res_history residual blocks of the
input's width, then a Linear to d_z.

"transformer" (the paper's "Transformer encoders" ablation): each frame (x, y) -> Linear to
d_z plus a learned time embedding, a transformer over the T frames (padding frames masked;
as deep as the residual encoder it replaces: n_res_history layers), mean over the valid
frames, Linear to d_z.

SVG-Net uses two instances, with separate weights: one for the main agent, one for the others.
"""

from __future__ import annotations

import torch
from torch import nn

from ..config import ModelConfig
from .layers import COORD_SCALE_M, Transformer, masked_mean, residual_mlp


def history_features(xy: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """xy [..., T, 2] metres, mask [..., T] -> [..., 3 T]: scaled coordinates (0 where missing), flags."""
    xy = torch.where(mask.unsqueeze(-1), xy, 0.0) / COORD_SCALE_M            # [..., T, 2]
    return torch.cat([xy.flatten(-2), mask.to(xy.dtype)], dim=-1)            # [..., 3T]


class ResidualHistoryEncoder(nn.Module):
    def __init__(self, config: ModelConfig):
        super().__init__()
        d_in = 3 * config.t_obs
        self.blocks = residual_mlp(d_in, config.n_res_history, config.dropout)
        self.out = nn.Linear(d_in, config.d_z)

    def forward(self, xy: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """xy [..., T, 2], mask [..., T] -> [..., Z]."""
        return self.out(self.blocks(history_features(xy, mask)))             # [..., 3T] -> [..., Z]


class TransformerHistoryEncoder(nn.Module):
    def __init__(self, config: ModelConfig):
        super().__init__()
        self.inp = nn.Linear(2, config.d_z)
        self.time = nn.Embedding(config.t_obs, config.d_z)
        self.transformer = Transformer(config.d_z, config.n_heads, config.d_f, config.n_res_history,
                                       config.dropout, config.shared_layers)
        self.out = nn.Linear(config.d_z, config.d_z)

    def forward(self, xy: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """xy [..., T, 2], mask [..., T] -> [..., Z]."""
        lead, T = xy.shape[:-2], xy.shape[-2]
        xy = torch.where(mask.unsqueeze(-1), xy, 0.0) / COORD_SCALE_M            # [..., T, 2]
        x = self.inp(xy.reshape(-1, T, 2)) + self.time(torch.arange(T, device=xy.device))  # [R, T, Z]
        m = mask.reshape(-1, T)                                                  # [R, T]
        h = self.transformer(x, m)                                               # [R, T, Z]
        return self.out(masked_mean(h, m, dim=1)).view(*lead, self.out.out_features)  # [..., Z]


def build_history_encoder(config: ModelConfig) -> nn.Module:
    encoders = {"residual": ResidualHistoryEncoder, "transformer": TransformerHistoryEncoder}
    if config.history_encoder not in encoders:
        raise ValueError(f"history_encoder={config.history_encoder!r}; choose one of {sorted(encoders)}")
    return encoders[config.history_encoder](config)
