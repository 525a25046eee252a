"""Checkpoints: ``{model, optimizer, config, data_config, train_config, epoch, metrics}``.

``data_config`` is a :class:`DataConfig` (scenes) or an :class:`SvgConfig` (icons, glyphs:
pretraining and classification); ``data_kind`` says which. Settings a model has beyond
:class:`ModelConfig` (a class head's size, a decoder's) go in ``extra``.

Written to a temporary file and ``os.replace``d, so a crash never leaves half a file;
read with ``torch.load(weights_only=True)``, so a checkpoint cannot run code. Configs are
stored as plain dicts and rebuilt into their dataclasses.
"""

from __future__ import annotations

import io
import os
from dataclasses import asdict, fields
from pathlib import Path
from typing import Callable

import torch

from svgkit.errors import InputError
from svgkit.write import write_atomic

from .config import DataConfig, ModelConfig, SvgConfig, TrainConfig

_DATA_KINDS = {"scene": DataConfig, "svg": SvgConfig}


def _plain(cfg) -> dict:
    d = asdict(cfg)
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


def _rebuild(cls, d: dict):
    names = {f.name: f for f in fields(cls)}
    unknown = set(d) - set(names)
    if unknown:
        raise InputError(f"unknown {cls.__name__} fields {sorted(unknown)} (a newer svgnet wrote this checkpoint?)")
    kw = {}
    for k, v in d.items():
        kw[k] = tuple(v) if isinstance(v, list) else v
    return cls(**kw)


def save(path: str | os.PathLike, *, model: torch.nn.Module, model_config: ModelConfig,
         data_config: DataConfig | SvgConfig,
         train_config: TrainConfig | None = None, optimizer: torch.optim.Optimizer | None = None,
         scheduler=None, epoch: int = 0, metrics: dict | None = None, model_kind: str = "svgnet",
         extra: dict | None = None) -> None:
    """Save a checkpoint atomically."""
    target = Path(path)
    state = {
        "format": 1,
        "model_kind": model_kind,
        "model": {k: v.detach().cpu() for k, v in model.state_dict().items()},
        "model_config": _plain(model_config),
        "data_config": _plain(data_config),
        "data_kind": "svg" if isinstance(data_config, SvgConfig) else "scene",
        "train_config": _plain(train_config) if train_config is not None else None,
        "optimizer": optimizer.state_dict() if optimizer is not None else None,
        "scheduler": scheduler.state_dict() if scheduler is not None else None,
        "epoch": epoch,
        "metrics": metrics or {},
        "extra": extra or {},
    }
    buf = io.BytesIO()
    torch.save(state, buf)
    write_atomic(target, buf.getvalue())


def load(path: str | os.PathLike, map_location: str | torch.device = "cpu") -> dict:
    """Read a checkpoint safely; configs come back as dataclasses.

    Raises InputError naming the file when it is missing, corrupt, or not a checkpoint.
    """
    p = Path(path)
    try:
        state = torch.load(p, map_location=map_location, weights_only=True)
    except FileNotFoundError:
        raise InputError(f"{p}: no such checkpoint") from None
    except Exception as e:  # torch raises many types for damaged or foreign files
        raise InputError(f"{p}: not a readable checkpoint: {type(e).__name__}: {str(e).splitlines()[0][:200]}") from None
    if not isinstance(state, dict) or state.get("format") != 1 or "model" not in state:
        raise InputError(f"{p}: not an svgnet checkpoint")
    try:
        state["model_config"] = _rebuild(ModelConfig, state["model_config"])
        kind = state.get("data_kind", "scene")
        if kind not in _DATA_KINDS:
            raise InputError(f"unknown data kind {kind!r}")
        state["data_config"] = _rebuild(_DATA_KINDS[kind], state["data_config"])
        if state.get("train_config") is not None:
            state["train_config"] = _rebuild(TrainConfig, state["train_config"])
    except (TypeError, InputError) as e:
        raise InputError(f"{p}: {e}") from None
    return state


def load_model(path: str | os.PathLike, device: str | torch.device = "cpu",
               build: Callable[[dict], torch.nn.Module] | None = None):
    """The model a checkpoint describes, with its weights, in eval mode: ``(model, state)``.

    build : the loaded state -> the model to fill (pretraining and classification pass their
        own, which raise InputError for a checkpoint of another task); by default a
        trajectory model of :data:`svgnet.model.MODELS`.

    Raises InputError naming the file when it holds another kind of model or the weights do
    not fit the stored config.
    """
    from .model import MODELS, build_model

    state = load(path, map_location=device)
    if build is not None:
        model = build(state)
    elif state["model_kind"] in MODELS:
        model = build_model(state["model_kind"], state["model_config"])
    else:
        raise InputError(f"{path}: a {state['model_kind']!r} checkpoint, not a trajectory model "
                         f"({', '.join(MODELS)})")
    try:
        model.load_state_dict(state["model"])
    except RuntimeError as e:
        raise InputError(f"{path}: weights do not fit its model config: {str(e).splitlines()[0]}") from None
    return model.to(device).eval(), state
