"""Plain-MLP reference: the focal history, the 8 nearest lane centerlines and the 8 nearest
agents, flattened into one vector -> a residual MLP -> the future. SVG-Net has to beat it.

Letters: ``B`` batch, ``T`` observed steps, ``H`` predicted steps, ``K`` modes, ``P`` map
rows, ``S`` commands per row (= config.max_commands), ``N`` other agents, ``A`` agents kept
(8), ``C`` centerline rows kept (8), ``F`` input features, ``D`` = d_m (the hidden width).

Inputs, all in the focal frame (metres) divided by ``COORD_SCALE_M``; every masked value is
zeroed and every mask is a 0/1 feature of its own, so a zero never reads as "a point at the
focal agent":

- the focal history: ``history_features(hist, hist_mask)``, 3 T values;
- the A nearest agents, ``agents[:, :A]`` (the data sorts them nearest first): 3 T values
  each plus the row's flag; a batch with fewer than A agent rows is padded;
- the C nearest lane centerline rows: the first C map rows whose ``path_kind`` is a
  centerline and whose ``path_mask`` is set (padding rows carry kind 0 = centerline too),
  picked with a stable sort so the data's nearest-first order is kept. A row's geometry is
  the end point of each of its commands, ``path_args[..., 3, :]`` (the M's point, then every
  L's end point): S points of (x, y, valid) plus the row's flag. A centerline longer than S
  commands spans several consecutive rows, each of which counts as one of the C.

F = 3 T + A (3 T + 1) + C (3 S + 1) = 940 for T = 20, S = 16.

Network: ``Linear(F, D) -> ReLU -> Residual_n(D) -> ReLU -> Linear(D, K H 2 (+ K))`` with
D = d_m and n = n_res_dec, the config's scene width and decoder depth: 256 wide and 3
residual blocks (651,068 parameters at K = 1) at the default ("paper") sizes, the issue's
"hidden 256, 3 layers"; the ``cpu`` preset makes it 64 wide. The output is, for every
future step, the offset from the last observed position (in units of COORD_SCALE_M,
scaled back to metres here), plus K mode logits when K > 1, as SVG-Net's head; with
``config.future == "bezier"`` the M free control points of a Bézier future instead
(:mod:`svgnet.model.future`, the same head as SVG-Net's). Same
``forward(batch) -> Prediction`` as SVGNet and the LSTM.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from ..config import PATH_KINDS, ModelConfig
from .future import FutureHead
from .history import history_features
from .layers import COORD_SCALE_M, residual_mlp
from .svgnet import Prediction

#: Other agents and lane centerline rows the MLP sees (the issue's reference: 8 and 8).
N_AGENTS = 8
N_CENTERLINES = 8
_CENTERLINE = PATH_KINDS.index("centerline")


def nearest_centerlines(batch: dict[str, torch.Tensor], n: int, max_commands: int
                        ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The first ``n`` centerline rows of the map (nearest first) as points.

    Returns points [B, n, S, 2] (metres, focal frame; 0 where masked), their mask [B, n, S]
    and the row mask [B, n]; S = ``max_commands`` (the batch's rows are padded up to it).
    """
    is_cl = batch["path_mask"] & (batch["path_kind"] == _CENTERLINE)          # [B, P]
    order = torch.argsort((~is_cl).to(torch.uint8), dim=1, stable=True)[:, :n]  # [B, min(P, n)]
    rows = is_cl.gather(1, order)                                             # [B, min(P, n)]
    pts = batch["path_args"][..., 3, :]                                       # [B, P, S, 2] end points
    S = pts.shape[2]
    pts = pts.gather(1, order[..., None, None].expand(-1, -1, S, 2))          # [B, min(P, n), S, 2]
    mask = batch["path_cmd_mask"].gather(1, order[..., None].expand(-1, -1, S)) & rows.unsqueeze(-1)
    pad_rows, pad_pts = n - rows.shape[1], max_commands - S
    pts = F.pad(torch.where(mask.unsqueeze(-1), pts, 0.0), (0, 0, 0, pad_pts, 0, pad_rows))  # [B, n, S_max, 2]
    mask = F.pad(mask, (0, pad_pts, 0, pad_rows))                             # [B, n, S_max]
    return pts, mask, F.pad(rows, (0, pad_rows))                              # ..., [B, n]


def input_features(batch: dict[str, torch.Tensor], config: ModelConfig) -> torch.Tensor:
    """The batch -> the MLP's input [B, F] (see the module docstring)."""
    hist = history_features(batch["hist"], batch["hist_mask"])                # [B, 3T]
    pad = N_AGENTS - min(N_AGENTS, batch["agents"].shape[1])
    agents = F.pad(batch["agents"][:, :N_AGENTS], (0, 0, 0, 0, 0, pad))       # [B, A, T, 2]
    agents_mask = F.pad(batch["agents_mask"][:, :N_AGENTS], (0, 0, 0, pad))   # [B, A, T]
    agents_valid = F.pad(batch["agents_valid"][:, :N_AGENTS], (0, pad)) & agents_mask.any(-1)  # [B, A]
    agents_mask = agents_mask & agents_valid.unsqueeze(-1)
    other = torch.cat([history_features(agents, agents_mask),
                       agents_valid.unsqueeze(-1).to(hist.dtype)], -1)         # [B, A, 3T + 1]
    pts, pts_mask, rows = nearest_centerlines(batch, N_CENTERLINES, config.max_commands)
    lanes = torch.cat([(pts / COORD_SCALE_M).flatten(-2), pts_mask.to(hist.dtype),
                       rows.unsqueeze(-1).to(hist.dtype)], -1)                # [B, C, 3S + 1]
    return torch.cat([hist, other.flatten(1), lanes.flatten(1)], -1)          # [B, F]


def n_features(config: ModelConfig) -> int:
    """F, the width of :func:`input_features`."""
    return 3 * config.t_obs + N_AGENTS * (3 * config.t_obs + 1) + N_CENTERLINES * (3 * config.max_commands + 1)


class MLPBaseline(nn.Module):
    def __init__(self, config: ModelConfig):
        super().__init__()
        if config.modes < 1:
            raise ValueError(f"modes={config.modes}; need at least 1")
        self.config = config
        D, K = config.d_m, config.modes
        self.inp = nn.Linear(n_features(config), D)
        self.blocks = residual_mlp(D, config.n_res_dec, config.dropout)
        self.future = FutureHead(config.future, K, config.t_pred, config.future_segments, COORD_SCALE_M)
        self.out = nn.Linear(D, K * self.future.n_out + (K if K > 1 else 0))

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())

    def forward(self, batch: dict[str, torch.Tensor]) -> Prediction:
        """The batch dict (never modified) -> Prediction (traj [B, K, H, 2] metres)."""
        hist = batch["hist"]                                                  # [B, T, 2]
        B, K = hist.shape[0], self.config.modes
        h = self.blocks(F.relu(self.inp(input_features(batch, self.config))))  # [B, F] -> [B, D]
        out = self.out(F.relu(h))                                             # [B, K*n_out (+ K)]
        n = K * self.future.n_out
        offset, polygon = self.future(out[:, :n])                             # [B, K, H, 2] metres, [B, K, C, 2]
        last = torch.where(batch["hist_mask"][:, -1:], hist[:, -1], 0.0)      # [B, 2] (0 by construction)
        logits = out[:, n:] if K > 1 else None                                # [B, K]
        if polygon is not None:
            polygon = last.view(B, 1, 1, 2) + polygon                         # the Bézier points move with it
        return Prediction(last.view(B, 1, 1, 2) + offset, logits, bezier=polygon)
