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
from dataclasses import asdict, fields, replace
from pathlib import Path
from typing import Callable

import torch

from svgkit import InputError, write_atomic

from ..config import PRESETS, DataConfig, ModelConfig, SvgConfig, TrainConfig, check_config

_DATA_KINDS = {"scene": DataConfig, "svg": SvgConfig}


def config_dict(cfg) -> dict:
    """A config dataclass as plain JSON-ready data (tuples as lists): what checkpoints and ONNX
    files store; :func:`config_from_dict` reads it back, checked."""
    d = asdict(cfg)
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


#: Fields added after files were written, with what their absence means when that differs from
#: the dataclass default: a model stored before ``ModelConfig.future`` predicted free points.
ADDED_LATER: dict[type, dict] = {ModelConfig: {"future": "points"}}


def config_from_dict(cls, d):
    """``cls`` from :func:`config_dict`'s data; InputError for a wrong type or an unknown field.
    A field missing from ``d`` takes its :data:`ADDED_LATER` value, else the dataclass default."""
    if not isinstance(d, dict):
        raise InputError(f"{cls.__name__} is {type(d).__name__}, expected a dict of settings")
    d = {**ADDED_LATER.get(cls, {}), **d}
    names = {f.name: f for f in fields(cls)}
    unknown = set(d) - set(names)
    if unknown:
        raise InputError(f"unknown {cls.__name__} fields {sorted(map(str, unknown))} "
                         "(a newer svgnet wrote this checkpoint?)")
    kw = {}
    for k, v in d.items():
        kw[k] = tuple(v) if isinstance(v, list) else v
    try:
        cfg = cls(**kw)
    except TypeError as e:
        raise InputError(f"{cls.__name__}: {e}") from None
    check_config(cfg)
    return cfg


#: Top-level entries: name -> (types allowed, required).
_LAYOUT = {
    "model_kind": ((str,), True),
    "model": ((dict,), True),
    "model_config": ((dict,), True),
    "data_config": ((dict,), True),
    "data_kind": ((str,), False),
    "train_config": ((dict, type(None)), False),
    "optimizer": ((dict, type(None)), False),
    "scheduler": ((dict, type(None)), False),
    "ema": ((dict, type(None)), False),
    "epoch": ((int,), False),
    "metrics": ((dict,), False),
    "extra": ((dict,), False),
}


def _first_line(e: BaseException) -> str:
    text = str(e).strip()
    return f"{type(e).__name__}: {text.splitlines()[0][:200]}" if text else type(e).__name__


def _nonfinite(tensors: dict, prefix: str = "") -> str | None:
    """The name of the first floating tensor (nested dicts/lists searched) with a NaN or inf."""
    for k, v in tensors.items() if isinstance(tensors, dict) else enumerate(tensors):
        name = f"{prefix}{k}"
        if isinstance(v, torch.Tensor):
            if (v.is_floating_point() or v.is_complex()) and v.numel() and not bool(torch.isfinite(v).all()):
                return name
        elif isinstance(v, (dict, list, tuple)):
            bad = _nonfinite(v, name + ".")
            if bad is not None:
                return bad
    return None


def _cpu_weights(module: torch.nn.Module) -> dict[str, torch.Tensor]:
    return {k: v.detach().cpu() for k, v in module.state_dict().items()}


def save(path: str | os.PathLike, *, model: torch.nn.Module, model_config: ModelConfig,
         data_config: DataConfig | SvgConfig,
         train_config: TrainConfig | None = None, optimizer: torch.optim.Optimizer | None = None,
         scheduler=None, epoch: int = 0, metrics: dict | None = None, model_kind: str = "svgnet",
         extra: dict | None = None, ema: dict | None = None, raw: torch.nn.Module | None = None) -> None:
    """Save a checkpoint atomically.

    ema : with averaged weights (``model`` is the average), the average's state
        (:meth:`svgnet.engine.ema.Ema.state_dict`); raw : then the optimizer's own weights,
        stored as ``ema["raw"]`` (last.pt, for a resumed run to go on from)."""
    target = Path(path)
    state = {
        "format": 1,
        "model_kind": model_kind,
        "model": _cpu_weights(model),
        "model_config": config_dict(model_config),
        "data_config": config_dict(data_config),
        "data_kind": "svg" if isinstance(data_config, SvgConfig) else "scene",
        "train_config": config_dict(train_config) if train_config is not None else None,
        "optimizer": optimizer.state_dict() if optimizer is not None else None,
        "scheduler": scheduler.state_dict() if scheduler is not None else None,
        "ema": None if ema is None else ema if raw is None else {**ema, "raw": _cpu_weights(raw)},
        "epoch": epoch,
        "metrics": metrics or {},
        "extra": extra or {},
    }
    buf = io.BytesIO()
    torch.save(state, buf)
    write_atomic(target, buf.getvalue())


#: The files that make a folder a training run's (:func:`claim_run_folder`).
RUN_FILES = ("last.pt", "best.pt")


def claim_run_folder(out: str | os.PathLike, *, resume: bool = False, overwrite: bool = False) -> None:
    """Refuse to start a fresh run in a folder that holds an earlier run's checkpoints.

    A fresh run replaces best.pt at its first epoch and last.pt after it, so an earlier run
    in the same folder would be lost to a mistyped ``--out``. Raises InputError naming the
    folder and its files, unless ``resume`` (go on with that run) or ``overwrite`` (replace it)."""
    out = Path(out)
    if resume or overwrite:
        return
    held = [name for name in RUN_FILES if (out / name).exists()]
    if held:
        raise InputError(f"{out}: already holds a training run ({' and '.join(held)}); pass --resume to go on "
                         "with it, --overwrite to replace it, or another --out")


def readable_file(path: str | os.PathLike, what: str) -> Path:
    """``path`` when it is a file with something in it; else a one-line InputError naming it and
    ``what`` it should hold ("checkpoint", "ONNX model"): missing, unreadable or empty."""
    p = Path(path)
    try:
        size = p.stat().st_size
    except FileNotFoundError:
        raise InputError(f"{p}: no such {what}") from None
    except OSError as e:
        raise InputError(f"{p}: cannot read the {what}: {e.strerror or e}") from None
    if size == 0:
        raise InputError(f"{p}: not a readable {what}: the file is empty (0 bytes)")
    return p


def load(path: str | os.PathLike, map_location: str | torch.device = "cpu") -> dict:
    """Read a checkpoint safely; configs come back as dataclasses.

    Checks, each a one-line InputError naming the file: it exists and is not empty; torch can
    read it (``weights_only``); it is a dict of the layout of the module docstring (every entry
    of the right type, ``model`` a dict of tensors); every config rebuilds and passes
    :func:`svgnet.config.check_config` (types, ranges, sizes that would allocate gigabytes);
    no weight, and no optimizer state, holds a NaN or an infinity (flipped bits, a diverged run).
    """
    p = readable_file(path, "checkpoint")
    try:
        state = torch.load(p, map_location=map_location, weights_only=True)
    except Exception as e:  # torch raises many types for damaged or foreign files
        raise InputError(f"{p}: not a readable checkpoint: {_first_line(e)}") from None
    if not isinstance(state, dict) or state.get("format") != 1 or "model" not in state:
        raise InputError(f"{p}: not an svgnet checkpoint")
    for key, (types, required) in _LAYOUT.items():
        if key not in state:
            if required:
                raise InputError(f"{p}: not a complete svgnet checkpoint: no {key!r} entry")
            continue
        v = state[key]
        if not isinstance(v, types) or (int in types and isinstance(v, bool)):
            raise InputError(f"{p}: damaged checkpoint: {key!r} is {type(v).__name__}")
    state.setdefault("data_kind", "scene")
    for key, default in (("train_config", None), ("optimizer", None), ("scheduler", None), ("ema", None),
                         ("epoch", 0), ("metrics", {}), ("extra", {})):
        state.setdefault(key, default)
    raw = (state["ema"] or {}).get("raw")
    for what, weights in (("model", state["model"]), ("ema.raw", raw if raw is not None else {})):
        bad = next((k for k, v in weights.items() if not isinstance(k, str) or not isinstance(v, torch.Tensor)),
                   None) if isinstance(weights, dict) else "(all)"
        if bad is not None:
            raise InputError(f"{p}: damaged checkpoint: {what} entry {bad!r} is not a tensor")
    try:
        state["model_config"] = config_from_dict(ModelConfig, state["model_config"])
        kind = state["data_kind"]
        if kind not in _DATA_KINDS:
            raise InputError(f"unknown data kind {kind!r}")
        state["data_config"] = config_from_dict(_DATA_KINDS[kind], state["data_config"])
        if state.get("train_config") is not None:
            state["train_config"] = config_from_dict(TrainConfig, state["train_config"])
    except InputError as e:
        raise InputError(f"{p}: {e}") from None
    bad = _nonfinite(state["model"]) or (_nonfinite(raw) if raw is not None else None)
    if bad is not None:
        raise InputError(f"{p}: damaged checkpoint: weight {bad} holds NaN or infinite values")
    if state["optimizer"] is not None:
        bad = _nonfinite(state["optimizer"].get("state", {}))
        if bad is not None:
            raise InputError(f"{p}: damaged checkpoint: optimizer state {bad} holds NaN or infinite values")
    return state


def load_model(path: str | os.PathLike, device: str | torch.device, build: Callable[[dict], torch.nn.Module]):
    """The model a checkpoint describes, with its weights, in eval mode: ``(model, state)``.

    build : the loaded state -> the model to fill; each task passes its own, which raises
        InputError for a checkpoint of another task (:func:`svgnet.trajectories.train.load_model`,
        :func:`svgnet.icons.pretrain.load_autoencoder`, :func:`svgnet.glyphs.classify.load_classifier`).

    Raises InputError naming the file when the weights do not fit the stored config.
    """
    state = load(path, map_location=device)
    # First on the meta device, which allocates nothing: a config whose model does not fit
    # the stored weights (a width of a million) is reported before it can take gigabytes.
    try:
        with torch.device("meta"):
            probe = build(state)
    except InputError:
        raise
    except Exception as e:  # a config the model classes refuse
        raise InputError(f"{path}: its model config does not build: {_first_line(e)}") from None
    want = {k: tuple(v.shape) for k, v in probe.state_dict().items()}
    have = {k: tuple(v.shape) for k, v in state["model"].items()}
    missing, unexpected = sorted(set(want) - set(have)), sorted(set(have) - set(want))
    wrong = sorted(k for k in set(want) & set(have) if want[k] != have[k])
    if missing or unexpected or wrong:
        what = (f"{wrong[0]} is {list(have[wrong[0]])} in the file, {list(want[wrong[0]])} in the config" if wrong
                else f"missing {missing[0]}" if missing else f"unexpected {unexpected[0]}")
        raise InputError(f"{path}: weights do not fit its model config: {what}")
    del probe
    model = build(state)
    try:
        model.load_state_dict(state["model"])
    except RuntimeError as e:
        raise InputError(f"{path}: weights do not fit its model config: {_first_line(e)}") from None
    return model.to(device).eval(), state


def load_scene_encoder(model: torch.nn.Module, path: str, freeze: bool) -> None:
    """Copy the path (scene) encoder's weights from a pretraining or training checkpoint.

    Raises InputError naming the file when it holds no scene encoder, when this model has
    none (``--model lstm``, ``--inputs history``), or when the two encoders differ in size or
    kind (another preset, another max_commands): the message gives both sides.
    """
    state = load(path)
    prefix = "path_encoder."
    weights = {k[len(prefix):]: v for k, v in state["model"].items() if k.startswith(prefix)}
    if not weights:
        raise InputError(f"{path}: has no scene encoder weights to initialize from")
    encoder = getattr(model, "path_encoder", None)
    if encoder is None:
        raise InputError(f"{path}: this model has no scene encoder to initialize "
                         "(the LSTM baseline and --inputs history have none)")
    # What the encoder's weights depend on; n_heads changes no shape but does change the model.
    fields = ("path_encoder", "d_m", "d_z", "n_heads", "n_layers_path", "shared_layers", "max_commands",
              "n_path_kinds", "arg_embedding")

    def preset_of(cfg: ModelConfig) -> str:
        name = next((n for n, over in PRESETS.items()
                     if all(getattr(replace(ModelConfig(), **over), f) == getattr(cfg, f)
                            for f in fields if f not in ("max_commands", "arg_embedding"))), None)
        return f"the {name} preset" if name else "no preset"

    theirs, ours = state["model_config"], model.config
    own = encoder.state_dict()
    misfit = sorted({k for k in own if k not in weights or weights[k].shape != own[k].shape}
                    | (set(weights) - set(own)))
    differ = [f"{f} {getattr(theirs, f)} vs {getattr(ours, f)}" for f in fields
              if getattr(theirs, f) != getattr(ours, f)]
    if misfit or differ:
        raise InputError(f"{path}: its scene encoder does not fit this model's: the checkpoint's is "
                         f"{preset_of(theirs)}, this model's {preset_of(ours)} ("
                         + (", ".join(differ) if differ else f"{prefix}{misfit[0]} differs")
                         + "); train with the preset the encoder was trained with")
    encoder.load_state_dict(weights)
    if freeze:
        for p in encoder.parameters():
            p.requires_grad_(False)
