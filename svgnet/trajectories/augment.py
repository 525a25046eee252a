"""Training-time augmentation of scene batches: the mirror image of a scene, left for right.

A scene mirrored across the focal agent's heading (focal frame ``(x, y) -> (x, -y)``) is
another scene the same physics allows: the same roads drawn the other way round, the agents
on them mirrored too, the future with them. Its traffic keeps to the other side of the road,
which no town of a right-hand country has; what the model gains is every junction, curve and
ring seen in both senses, from the same simulated towns (README: "Mirrored scenes").

Letters: ``B`` batch; the keys are those of :mod:`svgnet.trajectories.scenes`.
"""

from __future__ import annotations

import torch

#: The sample keys holding focal-frame points (last axis x, y), metres.
POINT_KEYS = ("path_args", "hist", "agents", "future")


def mirror(batch: dict[str, torch.Tensor], which: torch.Tensor) -> dict[str, torch.Tensor]:
    """The batch with the scenes where ``which`` [B] bool is True mirrored left-right in the
    focal frame (y -> -y: map paths, histories, future; a raster's rows, SVG y-down, upside
    down); a new dict, the input is not changed. Masks, kinds and commands are the same."""
    out = dict(batch)
    sign = 1.0 - 2.0 * which.to(torch.float32)                                # [B]: 1 kept, -1 mirrored
    for k in POINT_KEYS:
        v = batch[k]
        ys = v[..., 1] * sign.to(v.dtype).view(-1, *([1] * (v.dim() - 2)))
        out[k] = torch.stack([v[..., 0], ys], dim=-1)
    if "raster" in batch:                                                     # [B, 3, R, R]
        r = batch["raster"]
        out["raster"] = torch.where(which.view(-1, 1, 1, 1), r.flip(-2), r)
    return out


def random_mirror(batch: dict[str, torch.Tensor], p: float) -> dict[str, torch.Tensor]:
    """Each scene of the batch mirrored with probability ``p`` (torch's global generator, so a
    seeded run draws the same scenes); ``p`` = 0 returns the batch itself."""
    if p <= 0:
        return batch
    which = torch.rand(len(batch["hist"])) < p                                # [B], on the CPU: seeded
    return mirror(batch, which.to(batch["hist"].device))
