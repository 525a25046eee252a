"""Evaluation: a checkpoint or a baseline over a folder of scene SVGs, by one metric code.

Metrics (metres; :mod:`svgnet.trajectories.metrics`, like the official Argoverse evaluators): ADE, FDE,
MR (final error > 2.0 m) for K = 1; with K > 1 also minADE, minFDE, MR over K and
brier-minFDE; ``jerk`` and ``jerk_gt`` (m/s^3, the predictions' and the ground truth's). Baselines: ``cv`` (constant velocity), ``nn`` (nearest neighbour over the
training scenes given with ``train_data``), and ``lstm`` checkpoints like any model.
"""

from __future__ import annotations

import os

from torch.utils.data import DataLoader

from svgkit import InputError

from ..cache import CachedSamples
from ..config import DataConfig
from ..engine.device import pick_device
from ..engine.loop import NonFiniteOutput, collate
from .baselines import ConstantVelocity, NearestNeighbour
from .scenes import SCENES
from .train import load_model, validate
from .tta import MirrorAveraged, with_tta


def evaluate(data: str | os.PathLike, *, checkpoint_path: str | os.PathLike | None = None,
             baseline: str | None = None, train_data: str | os.PathLike | None = None, modes: int = 1,
             batch_size: int = 64, data_config: DataConfig | None = None, device: str | None = None,
             cache_dir: str | os.PathLike | None = None, tta: str = "auto") -> dict:
    """Metrics of one predictor on ``data``; returns ``{"model": name, "scenes": n, "failed": f,
    <metrics>, "failures": [[file, reason], ...]}``.

    ``scenes`` counts the scenes evaluated; ``failed`` those that could not be read (left out
    of the metrics, so the caller must report them: ``svgnet eval`` prints each and exits 1);
    ``failures`` also lists the nn baseline's training scenes that could not be read.
    ``tta``: a checkpoint's test-time mirror averaging (:mod:`svgnet.trajectories.tta`;
    "auto": for a model trained on mirrored scenes); the name says when it is on.
    Raises InputError naming the checkpoint when its model predicts NaN or infinite positions.
    """
    dev = pick_device(device)
    lost: list[tuple[str, str]] = []
    if checkpoint_path is not None:
        model, state = load_model(checkpoint_path, dev)
        model = with_tta(model, state, tta, str(checkpoint_path))
        dc, modes = state["data_config"], state["model_config"].modes
        name = f"{state['model_kind']} ({checkpoint_path})" + (", mirror-averaged" if isinstance(model, MirrorAveraged)
                                                               else "")
    elif baseline is not None:
        dc = data_config or DataConfig()
        if baseline == "cv":
            model, name, modes = ConstantVelocity(dc.t_pred), "constant velocity", 1
        elif baseline == "nn":
            if train_data is None:
                raise InputError("the nn baseline needs --train DATA (the scenes to look neighbours up in)")
            fit_set = CachedSamples(train_data, SCENES, dc, cache_dir=cache_dir, workers=os.cpu_count() or 1)
            lost = fit_set.failures  # training scenes the baseline could not look up: reported too
            fit = DataLoader(fit_set, batch_size=256, collate_fn=collate)
            model, name = NearestNeighbour.fit(fit, modes=modes), f"nearest neighbour (K={modes})"
        else:
            raise InputError(f"unknown baseline {baseline!r} (cv or nn; train an lstm with svgnet train --model lstm)")
    else:
        raise InputError("give a checkpoint or a baseline")
    if modes < 1:
        raise InputError(f"--modes is {modes}, expected at least 1")
    ds = CachedSamples(data, SCENES, dc, cache_dir=cache_dir, workers=os.cpu_count() or 1)
    if len(ds) == 0:
        raise InputError(f"{data}: no usable scenes" + (f" ({len(ds.failures)} could not be read: "
                                                        f"{ds.failures[0][1]})" if ds.failures else ""))
    loader = DataLoader(ds, batch_size=batch_size, collate_fn=collate)
    try:
        metrics = validate(model.to(dev), loader, dev, modes)
    except NonFiniteOutput as e:
        raise InputError(f"{checkpoint_path or name}: {e}") from None
    metrics.pop("loss", None)  # a training quantity, not an evaluation metric
    return {"model": name, "scenes": len(ds), "failed": len(ds.failures), **metrics,
            "failures": [list(f) for f in ds.failures + lost]}


def markdown(rows: list[dict]) -> str:
    """A Markdown table of evaluation results, one row per predictor."""
    keys = [k for k in ("ADE", "FDE", "MR", "minADE", "minFDE", "brier-minFDE", "FDE@1", "jerk", "jerk_gt")
            if any(k in r for r in rows)]
    lines = ["| model | scenes | " + " | ".join(keys) + " |", "|---|---:|" + "---:|" * len(keys)]
    for r in rows:
        vals = " | ".join(f"{r[k]:.3f}" if k in r else "" for k in keys)
        lines.append(f"| {r['model']} | {r['scenes']} | {vals} |")
    return "\n".join(lines)
