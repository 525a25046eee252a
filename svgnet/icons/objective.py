"""Icon pretraining's objective: the reconstruction loss and the command and argument counts.

Letters: ``B`` icons in a batch, ``P`` path rows, ``S`` commands per row, ``R`` real rows
of a batch.

**Loss** (one function, :func:`loss`, for training and validation), over the real rows only
(``path_mask``; padding rows are ignored, and only real rows are encoded at all):

- command: cross-entropy of the 5 command ids over every one of the S positions of a real
  row, the END padding after its last command included (DeepSVG's loss, which also learns
  where a row stops), mean over those positions; weight ``LOSS_WEIGHTS["command"]`` = 1;
- arguments: smooth L1 (Huber, ``beta`` = 0.02 = 1 box unit of 100, quadratic below that
  and linear above: L1's precision on small errors without its kink at 0) between the
  predicted and true argument values in units of ``COORD_SCALE_M``, only on the slots the
  true command uses (``path_arg_mask``, svgkit.tensors.SLOTS), mean over those (x, y)
  values; weight ``LOSS_WEIGHTS["args"]`` = 10 (DeepSVG weighs its argument loss 2 against
  the command loss 1, but its argument loss is a 256-way cross-entropy of order 1 while an
  L1 of a few box units here is ~0.05: 10 brings the two to the same order).

The counts behind the metrics (:func:`command_counts`, summed then :func:`finish_counts`),
box units where the box is 100: ``command_accuracy`` (predicted command id == true id on
the real commands, END not counted), ``command_accuracy_with_end`` (the END padding of real
rows counted too), ``argument_error`` (mean Euclidean distance (x, y) between predicted and
true slot points, on the slots the true command uses, where the predicted command is the
true one).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from ..drawings import KEYS as PATH_KEYS
from ..model.layers import COORD_SCALE_M
from ..model.reconstruct import Reconstruction

#: Weights of the two loss terms (see the module docstring).
LOSS_WEIGHTS = {"command": 1.0, "args": 10.0}
#: Smooth L1 threshold, in units of COORD_SCALE_M: 0.02 x 50 = 1 box unit (box 100).
SMOOTH_L1_BETA = 0.02


def pack_rows(batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Only the real rows of a batch, as one icon: every key [B, P, ...] -> [1, R, ...].

    Exact, because the encoder and the decoder treat every row on its own; icons use a few of
    their P rows, so this saves most of the work.
    """
    rows = batch["path_mask"]                                                 # [B, P]
    return {k: batch[k][rows].unsqueeze(0) for k in PATH_KEYS}                # [1, R, ...]


def loss(rec: Reconstruction, batch: dict[str, torch.Tensor], weights: dict[str, float] | None = None
         ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Reconstruction loss over the real rows; see the module docstring.

    rec : logits [B, P, S, 5], args [B, P, S, 4, 2] (units of COORD_SCALE_M); batch : path_cmd
    [B, P, S], path_args [B, P, S, 4, 2] (box units), path_arg_mask [B, P, S, 4], path_mask
    [B, P]. Returns (total, {"command": ..., "args": ...}, the parts detached).
    """
    w = {**LOSS_WEIGHTS, **(weights or {})}
    rows = batch["path_mask"]                                                 # [B, P]
    logits = rec.logits.float()[rows]                                         # [R, S, 5]
    ce = F.cross_entropy(logits.reshape(-1, logits.shape[-1]), batch["path_cmd"][rows].reshape(-1))
    used = batch["path_arg_mask"] & rows[..., None, None]                     # [B, P, S, 4]
    target = batch["path_args"].float() / COORD_SCALE_M                       # [B, P, S, 4, 2]
    err = F.smooth_l1_loss(rec.args.float(), target, beta=SMOOTH_L1_BETA, reduction="none")
    args = err[used].mean() if used.any() else err.sum() * 0.0                # [U, 2] -> []
    total = w["command"] * ce + w["args"] * args
    return total, {"command": ce.detach(), "args": args.detach()}


def command_counts(rec: Reconstruction, batch: dict[str, torch.Tensor], box: float = 100.0) -> dict[str, float]:
    """Sums for the command accuracy and the argument error of one batch (add them up, then
    divide: :func:`finish_counts`). Argument distances in box units where the box is 100."""
    rows = batch["path_mask"]                                                 # [B, P]
    true, pred = batch["path_cmd"], rec.commands                              # [B, P, S]
    real = batch["path_cmd_mask"] & rows.unsqueeze(-1)                        # [B, P, S]
    in_rows = rows.unsqueeze(-1).expand_as(true)                              # [B, P, S]
    right = pred == true                                                      # [B, P, S]
    slots = batch["path_arg_mask"] & (right & real).unsqueeze(-1)             # [B, P, S, 4]
    dist = ((rec.args.float() * COORD_SCALE_M - batch["path_args"].float()).norm(dim=-1)
            * (100.0 / box))                                                  # [B, P, S, 4]
    return {"right": float((right & real).sum()), "real": float(real.sum()),
            "right_end": float((right & in_rows).sum()), "positions": float(in_rows.sum()),
            "arg_err": float(dist[slots].sum()), "slots": float(slots.sum())}


def finish_counts(sums: dict[str, float]) -> dict[str, float]:
    """Summed :func:`command_counts` -> command_accuracy, command_accuracy_with_end, argument_error."""
    return {"command_accuracy": sums["right"] / max(sums["real"], 1),
            "command_accuracy_with_end": sums["right_end"] / max(sums["positions"], 1),
            "argument_error": sums["arg_err"] / max(sums["slots"], 1)}


def icon_rows(rec: Reconstruction, packed: dict, counts: list[int]):
    """Per icon of a packed batch: (true cmd, true args, predicted cmd, predicted args), numpy,
    args in box units, rows [r, ...]."""
    tc, ta = packed["path_cmd"][0].cpu().numpy(), packed["path_args"][0].cpu().numpy()
    pc, pa = rec.commands[0].cpu().numpy(), (rec.args[0].float() * COORD_SCALE_M).cpu().numpy()
    at = 0
    for n in counts:
        yield tc[at:at + n], ta[at:at + n], pc[at:at + n], pa[at:at + n]
        at += n
