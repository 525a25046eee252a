"""Reference predictors evaluated by the same metric code as SVG-Net.

- ``cv``: constant velocity: the last observed step's displacement, repeated.
- ``nn``: nearest neighbour: the future of the training scene whose focal history (in
  the focal frame) is closest in L2; with K modes, the K nearest, ranked by distance.
- ``lstm`` lives in :mod:`svgnet.model.lstm` (it is trained like SVG-Net).

All take the batch dict of :mod:`svgnet.trajectories.scenes` and return a Prediction in the focal frame.
"""

from __future__ import annotations

import torch

from ..model.svgnet import Prediction


class ConstantVelocity(torch.nn.Module):
    """Extrapolate the last observed displacement per step (metres per frame)."""

    def __init__(self, t_pred: int = 30) -> None:
        super().__init__()
        self.t_pred = t_pred

    def forward(self, batch: dict) -> Prediction:
        hist = batch["hist"]  # [B, T, 2]
        v = hist[:, -1] - hist[:, -2]  # [B, 2]
        steps = torch.arange(1, self.t_pred + 1, device=hist.device, dtype=hist.dtype)  # [H]
        traj = hist[:, -1, None] + steps[None, :, None] * v[:, None]  # [B, H, 2]
        return Prediction(traj=traj[:, None], logits=None, attention=None)


class NearestNeighbour(torch.nn.Module):
    """The futures of the K training histories nearest to the query history."""

    def __init__(self, hist: torch.Tensor, future: torch.Tensor, modes: int = 1) -> None:
        super().__init__()
        self.register_buffer("train_hist", hist.reshape(len(hist), -1).float())  # [M, 2T]
        self.register_buffer("train_future", future.float())  # [M, H, 2]
        self.modes = modes

    @classmethod
    def fit(cls, loader, modes: int = 1) -> "NearestNeighbour":
        hists, futures = [], []
        for batch in loader:
            keep = batch["future_mask"].all(dim=1)
            hists.append(batch["hist"][keep])
            futures.append(batch["future"][keep])
        return cls(torch.cat(hists), torch.cat(futures), modes)

    def forward(self, batch: dict) -> Prediction:
        q = batch["hist"].reshape(len(batch["hist"]), -1)  # [B, 2T]
        d = torch.cdist(q, self.train_hist)  # [B, M]
        k = min(self.modes, d.shape[1])
        dist, idx = d.topk(k, dim=1, largest=False)  # [B, K]
        traj = self.train_future[idx]  # [B, K, H, 2]
        logits = -dist if k > 1 else None
        return Prediction(traj=traj, logits=logits, attention=None)
