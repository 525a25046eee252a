"""Training-time augmentation of scene batches: the mirror image of a scene, left for right,
and a random affine warp of its focal frame.

A scene mirrored across the focal agent's heading (focal frame ``(x, y) -> (x, -y)``) is
another scene the same physics allows: the same roads drawn the other way round, the agents
on them mirrored too, the future with them. Its traffic keeps to the other side of the road,
which no town of a right-hand country has; what the model gains is every junction, curve and
ring seen in both senses, from the same simulated towns (README: "Mirrored scenes").

A warped scene is the same scene under a random affine map of the focal frame that keeps the
focal agent's heading, ``(x, y) -> (sx x + k y, sy y)``: the roads ahead stretched or shrunk
(and the speeds on them with them), the lanes wider or narrower, the side roads turned by the
shear, so every junction is seen at angles no training town drew. The map's cubic Béziers map
exactly (an affine map of a Bézier is the Bézier of the mapped control points), so the warp of
the command tensors is the warp of the drawing (README: "Warped scenes").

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
    sign = 1.0 - 2.0 * which.to(torch.float32)                                # [B]: 1 kept, -1 mirrored
    maps = torch.diag_embed(torch.stack([torch.ones_like(sign), sign], dim=-1))  # [B, 2, 2]: diag(1, +-1)
    out = _map_points(batch, maps)                                            # exact: products with 0 and +-1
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


def warp(batch: dict[str, torch.Tensor], maps: torch.Tensor) -> dict[str, torch.Tensor]:
    """The batch with each scene's focal-frame points mapped by its 2 x 2 matrix, ``maps``
    [B, 2, 2] (point p -> maps[b] @ p, metres); a new dict, the input is not changed. Unused
    slots hold zeros and stay zeros. A raster cannot be warped exactly and is refused."""
    if "raster" in batch:
        raise ValueError("warp: a raster scene (the raster ablation) cannot be warped; train it without --warp")
    return _map_points(batch, maps)


def _map_points(batch: dict[str, torch.Tensor], maps: torch.Tensor) -> dict[str, torch.Tensor]:
    """A new dict: the batch with every :data:`POINT_KEYS` tensor mapped by ``maps`` [B, 2, 2]."""
    out = dict(batch)
    for k in POINT_KEYS:
        v = batch[k]
        m = maps.to(device=v.device, dtype=v.dtype).view(-1, *([1] * (v.dim() - 2)), 2, 2)
        x, y = v[..., 0], v[..., 1]
        # Written out, not m @ v: a broadcast batch of 2 x 2 products is 7x slower per batch.
        out[k] = torch.stack([m[..., 0, 0] * x + m[..., 0, 1] * y, m[..., 1, 0] * x + m[..., 1, 1] * y], dim=-1)
    return out


def random_maps(n: int, strength: float) -> torch.Tensor:
    """``n`` warps [n, 2, 2] keeping the +x axis: ``[[sx, k], [0, sy]]`` with sx, sy uniform in
    [1 - strength, 1 + strength] and the shear k uniform in [-strength, strength] (torch's
    global generator, on the CPU, so a seeded run draws the same maps)."""
    u = torch.rand(n, 3) * 2 - 1                                              # [n, 3] in [-1, 1]
    maps = torch.zeros(n, 2, 2)
    maps[:, 0, 0] = 1 + strength * u[:, 0]
    maps[:, 0, 1] = strength * u[:, 2]
    maps[:, 1, 1] = 1 + strength * u[:, 1]
    return maps


def random_warp(batch: dict[str, torch.Tensor], strength: float) -> dict[str, torch.Tensor]:
    """Each scene of the batch warped by its own :func:`random_maps` draw; ``strength`` = 0
    returns the batch itself."""
    if strength <= 0:
        return batch
    return warp(batch, random_maps(len(batch["hist"]), strength))
