"""Evaluation: a checkpoint or a baseline over a folder of scene SVGs, by one metric code.

Metrics (metres; :mod:`svgnet.metrics`, like the official Argoverse evaluators): ADE, FDE,
MR (final error > 2.0 m) for K = 1; with K > 1 also minADE, minFDE, MR over K and
brier-minFDE. Baselines: ``cv`` (constant velocity), ``nn`` (nearest neighbour over the
training scenes given with ``train_data``), and ``lstm`` checkpoints like any model.
"""

from __future__ import annotations

import os

import torch
from torch.utils.data import DataLoader

from svgkit.errors import InputError

from .baselines import ConstantVelocity, NearestNeighbour
from .cache import SceneDataset
from .config import DataConfig
from .data import collate
from .device import pick_device
from .checkpoint import load_model
from .train import validate


def evaluate(data: str | os.PathLike, *, checkpoint_path: str | os.PathLike | None = None,
             baseline: str | None = None, train_data: str | os.PathLike | None = None, modes: int = 1,
             batch_size: int = 64, data_config: DataConfig | None = None, device: str | None = None) -> dict:
    """Metrics of one predictor on ``data``; returns ``{"model": name, "scenes": n, <metrics>}``."""
    dev = pick_device(device)
    if checkpoint_path is not None:
        model, state = load_model(checkpoint_path, dev)
        dc, modes = state["data_config"], state["model_config"].modes
        name = f"{state['model_kind']} ({checkpoint_path})"
    elif baseline is not None:
        dc = data_config or DataConfig()
        if baseline == "cv":
            model, name, modes = ConstantVelocity(dc.t_pred), "constant velocity", 1
        elif baseline == "nn":
            if train_data is None:
                raise InputError("the nn baseline needs --train DATA (the scenes to look neighbours up in)")
            fit = DataLoader(SceneDataset(train_data, dc), batch_size=256, collate_fn=collate)
            model, name = NearestNeighbour.fit(fit, modes=modes), f"nearest neighbour (K={modes})"
        else:
            raise InputError(f"unknown baseline {baseline!r} (cv or nn; train an lstm with svgnet train --model lstm)")
    else:
        raise InputError("give a checkpoint or a baseline")
    ds = SceneDataset(data, dc)
    if len(ds) == 0:
        raise InputError(f"{data}: no usable scenes")
    loader = DataLoader(ds, batch_size=batch_size, collate_fn=collate)
    metrics = validate(model.to(dev), loader, dev, modes)
    metrics.pop("loss", None)  # a training quantity, not an evaluation metric
    return {"model": name, "scenes": len(ds), **metrics}


def markdown(rows: list[dict]) -> str:
    """A Markdown table of evaluation results, one row per predictor."""
    keys = [k for k in ("ADE", "FDE", "MR", "minADE", "minFDE", "brier-minFDE", "FDE@1") if any(k in r for r in rows)]
    lines = ["| model | scenes | " + " | ".join(keys) + " |", "|---|---:|" + "---:|" * len(keys)]
    for r in rows:
        vals = " | ".join(f"{r[k]:.3f}" if k in r else "" for k in keys)
        lines.append(f"| {r['model']} | {r['scenes']} | {vals} |")
    return "\n".join(lines)
