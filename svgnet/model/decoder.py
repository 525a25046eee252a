"""Decoder: relate the latents, read out the main agent, predict its future.

Letters: ``B`` batch, ``L`` tokens (= P paths + N agents + 1 main agent), ``Z`` = d_z,
``T`` observed steps, ``H`` predicted steps, ``K`` modes.

    R = Transformer(P_hat (+) X_agents (+) X_main)          n_layers_dec layers, width d_z, FF d_f
    Y = MLP(Residual_3(R_main) (+) speed_profiler(X_main))   the paper's equation (3)

The transformer has no positional encoding, so it is equivariant to the order of the paths
and of the agents; the main agent is read out from its own (last) token, so the prediction
is invariant to that order. Only the real tokens are computed (layers.Packing: padding
paths and agents are neither queries nor keys), and the last layer computes only the main
agent's token, the one read out. The speed profiler is a
3-layer perceptron (hidden speed_hidden = 64) over the main agent's flattened history
features (history.history_features). The final MLP has hidden widths head_hidden =
(128, 128) and outputs, per mode, what ``config.future`` asks for (future.FutureHead: H x 2
coordinates, or the M free control points of a Bézier future), in units of COORD_SCALE_M,
scaled back to metres there, plus K mode logits when K > 1.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from ..config import ModelConfig
from .future import FutureHead
from .history import history_features
from .layers import COORD_SCALE_M, Packing, Transformer, feed_forward, residual_mlp


class Decoder(nn.Module):
    def __init__(self, config: ModelConfig):
        super().__init__()
        self.modes, self.t_pred = config.modes, config.t_pred
        self.transformer = Transformer(config.d_z, config.n_heads, config.d_f, config.n_layers_dec,
                                       config.dropout, config.shared_layers)
        self.residual = residual_mlp(config.d_z, config.n_res_dec, config.dropout)
        h = config.speed_hidden
        self.speed_profiler = feed_forward([3 * config.t_obs, h, h, h])
        n_logits = config.modes if config.modes > 1 else 0
        self.future = FutureHead(config.future, config.modes, config.t_pred, config.future_segments, COORD_SCALE_M)
        self.head = feed_forward([config.d_z + h, *config.head_hidden, config.modes * self.future.n_out + n_logits])

    def forward(self, tokens: torch.Tensor, key_mask: torch.Tensor, hist: torch.Tensor,
                hist_mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor, torch.Tensor | None]:
        """tokens [B, L, Z] (main agent last), key_mask [B, L], hist [B, T, 2], hist_mask [B, T]
        -> traj [B, K, H, 2] metres, logits [B, K] or None, attention of the main token [B, L]
        (None with no decoder layers), Bézier points [B, K, C, 2] metres or None (points).
        Padding tokens' contents are never read."""
        packing = Packing(key_mask, buckets=False)  # every row ends with the main token: one length
        main = packing.counts.cumsum(0) - 1                                   # [B] packed position of each main token
        r, weights = self.transformer.packed(packing.pack(tokens), packing, readout=main)  # [B, Z], [B, L]
        r_main = self.residual(r)                                             # [B, Z]
        speed = F.relu(self.speed_profiler(history_features(hist, hist_mask)))  # [B, 3T] -> [B, h]
        out = self.head(torch.cat([r_main, speed], dim=-1))                   # [B, K*n_out (+ K)]
        n = self.modes * self.future.n_out
        traj, polygon = self.future(out[:, :n])                               # [B, K, H, 2], [B, K, C, 2] or None
        logits = out[:, n:] if self.modes > 1 else None                       # [B, K]
        return traj, logits, weights, polygon                                 # attention: [B, L]
