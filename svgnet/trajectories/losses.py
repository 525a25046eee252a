"""The training loss, one function for train and val. Squared metres.

Letters: ``B`` batch, ``K`` modes, ``H`` predicted steps.

K = 1 (the paper): the MSE between prediction and ground truth over the valid future steps
(mean over the valid x and y coordinates, m^2).
K > 1: winner-takes-all. The mode with the smallest ADE over the valid steps (no gradient
through the choice) gets that same MSE; the others get none. The logits are trained with
cross-entropy towards that mode. The total is MSE + cross-entropy (weight 1). With K = 1
this is exactly the paper's loss, so one regression loss (MSE) serves both.
Samples with no valid future step contribute nothing.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from .metrics import ade


def loss(pred, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """pred (a Prediction: traj [B, K, H, 2], logits [B, K] or None), batch (future [B, H, 2],
    future_mask [B, H]) -> (total, {"mse": ..., "cls": ... when K > 1}, the parts detached)."""
    traj = pred.traj.float()                                                  # AMP: sums in float32
    target, mask = batch["future"].float(), batch["future_mask"]              # [B, H, 2], [B, H]
    B, K = traj.shape[:2]
    valid = mask.any(dim=1)                                                   # [B]
    best = ade(traj.detach(), target, mask).argmin(dim=1) if K > 1 else torch.zeros(
        B, dtype=torch.long, device=traj.device)                              # [B]
    winner = traj[torch.arange(B, device=traj.device), best]                  # [B, H, 2]
    sq = ((winner - target) ** 2).sum(-1) * mask                              # [B, H]
    mse = sq.sum() / (2 * mask.sum()).clamp(min=1)
    parts = {"mse": mse.detach()}
    total = mse
    if K > 1 and pred.logits is not None:
        ce = F.cross_entropy(pred.logits.float(), best, reduction="none")     # [B]
        cls = (ce * valid).sum() / valid.sum().clamp(min=1)
        parts["cls"] = cls.detach()
        total = total + cls
    return total, parts
