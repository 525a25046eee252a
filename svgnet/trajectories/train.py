"""Training SVG-Net (or the LSTM or MLP baseline) on folders of scene SVGs.

Single process (device picked automatically: CUDA, then MPS, then CPU)::

    svgnet train scenes/train --val scenes/val --out runs/svgnet --preset cpu

Several GPUs or machines with torch.distributed (DDP), one process per device::

    torchrun --nproc_per_node=4 -m cli.svgnet train scenes/train --val scenes/val --out runs/ddp

Each process takes ``--batch-size`` samples per step, so the effective batch is
``batch_size x world_size``; the learning rate is not rescaled (say so when comparing
runs). On CPUs DDP uses gloo, on CUDA nccl. Rank 0 alone logs and writes checkpoints; the
seed of rank r is ``seed + r``.

The loop is the engine's (:mod:`svgnet.engine.loop`: AdamW, the paper's step decay,
clipping, AMP, DDP, the budget, the files, resume, the integrity checks); this task gives it
the model, the batches, the loss (MSE for K = 1; for K > 1 winner-takes-all, a mean mode and
logits trained on the expected final error:
:mod:`svgnet.trajectories.losses`) and the validation metric: ``best.pt`` is the epoch of
the lowest validation FDE (minFDE for K > 1), without validation data the lowest training loss.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import torch
import torch.distributed as dist
from torch.utils.data import DataLoader, DistributedSampler

from svgkit import InputError

from ..cache import CachedSamples
from ..config import PRESETS, DataConfig, ModelConfig, TrainConfig, check_config, sized
from ..engine import checkpoint
from ..engine.device import pick_device
from ..engine.loop import NonFiniteOutput, Task, collate, fit, seed_everything, to_device
from ..model import MODELS, build_model
from .augment import random_mirror, random_warp
from .losses import loss as loss_fn
from .metrics import MetricSum
from .scenes import SCENES, SceneFiles
from .tta import MirrorAveraged

#: The share of an SVG-Net's training scenes mirrored left-right by default, and so its
#: predictions mirror-averaged (README: "Mirrored scenes"); the baselines mirror none.
MIRROR = 0.5
#: The strength of the random warp of training scenes by default, 0: none (README: "Warped scenes").
WARP = 0.0
#: The largest warp strength: a scale of 1 - 0.5 still keeps every drawing the right way up.
MAX_WARP = 0.5


@torch.no_grad()
def validate(model: torch.nn.Module, loader: DataLoader, device: torch.device, modes: int) -> dict[str, float]:
    """The metrics of :mod:`svgnet.trajectories.metrics` over a loader (summed across ranks under DDP).

    Raises NonFiniteOutput when the model predicts a NaN or an infinity for any scene
    (decided after the ranks' counts are summed, so every rank raises together).
    """
    model.eval()
    acc = MetricSum(modes=modes, device=device)
    total, n, bad = 0.0, 0, 0
    for batch in loader:
        batch = to_device(batch, device)
        pred = model(batch)
        traj = pred if isinstance(pred, torch.Tensor) else pred.traj
        bad += int((~torch.isfinite(traj.float()).flatten(1).all(dim=1)).sum())
        loss, _ = loss_fn(pred, batch)
        total += float(loss) * len(batch["hist"])
        n += len(batch["hist"])
        acc.update(pred, batch)
    if dist.is_available() and dist.is_initialized():
        acc.all_reduce()
        t = torch.tensor([total, n, bad], dtype=torch.float64, device=device)
        dist.all_reduce(t)
        total, n, bad = float(t[0]), int(t[1]), int(t[2])
    if bad:
        raise NonFiniteOutput(f"the model predicts NaN or infinite positions for {bad} of {n} scenes")
    out = acc.compute()
    out["loss"] = total / max(n, 1)
    return out


def _first_failures(failures: list[tuple[str, str]], what: str, log, limit: int = 10) -> None:
    """One warning line per unreadable file (the first ``limit``), then a count."""
    for _, reason in failures[:limit]:
        log(f"warning: {reason} (left out of the {what})")
    if len(failures) > limit:
        log(f"warning: {len(failures) - limit} more {what} files could not be read (left out)")


def _steps(mirror: float, warp: float):
    """The training step: the loss of the model on the batch, each scene mirrored with
    probability ``mirror``, then warped with strength ``warp``
    (:func:`svgnet.trajectories.augment.random_mirror`, :func:`~svgnet.trajectories.augment.random_warp`)."""
    def step(model: torch.nn.Module, batch: dict) -> tuple[torch.Tensor, dict]:
        batch = random_warp(random_mirror(batch, mirror), warp)
        return loss_fn(model(batch), batch)
    return step


def resumed_state(out: str | os.PathLike, resume: bool) -> dict | None:
    """A resumed run's last.pt (the settings it trained with), or None: a new run, no last.pt
    yet, or a damaged one (train's resume then names the file)."""
    last = Path(out) / "last.pt"
    if resume and last.exists():
        try:
            return checkpoint.load(last)
        except InputError:
            pass
    return None


def default_future(model_kind: str, prior: dict | None) -> str:
    """The future ``svgnet train`` predicts when ``--future`` is not given: a resumed run's own
    (``prior``, its last.pt's state), else "bezier" for SVG-Net (smooth, and in 40 CPU minutes
    on six towns 0.1-2 % more accurate than free points: README, "Quality on simulated data")
    and "points" for the baselines (as they were measured)."""
    if prior is not None:
        return prior["model_config"].future
    return "bezier" if model_kind == "svgnet" else "points"


def default_mirror(model_kind: str, prior: dict | None) -> float:
    """The share of training scenes mirrored when ``--mirror`` is not given: a resumed run's
    own (runs stored without it mirrored none), else :data:`MIRROR` for SVG-Net (with test-time
    mirror averaging, the more accurate in unseen towns in 40 CPU minutes: README, "Mirrored
    scenes") and 0 for the baselines (as they were measured)."""
    if prior is not None:
        return float(prior["extra"].get("mirror", 0.0))
    return MIRROR if model_kind == "svgnet" else 0.0


def default_warp(prior: dict | None) -> float:
    """The warp strength when ``--warp`` is not given: a resumed run's own (runs stored
    without it warped none), else :data:`WARP`."""
    return float(prior["extra"].get("warp", 0.0)) if prior is not None else WARP


def train(data: str | os.PathLike, out: str | os.PathLike, *, val: str | os.PathLike | None = None,
          model_kind: str = "svgnet", preset: str = "paper", model_overrides: dict | None = None,
          data_config: DataConfig | None = None, train_config: TrainConfig | None = None,
          resume: bool = False, overwrite: bool = False, device: str | None = None, workers: int = 0,
          init_scene_encoder: str | None = None, freeze_scene_encoder: bool = False,
          cache_dir: str | os.PathLike | None = None, cache: bool = True, mirror: float | None = None,
          warp: float | None = None, log=print) -> dict:
    """Train a model; returns the best score (``score`` names it). See the module docstring.

    ``model_overrides`` without ``future``: :func:`default_future` (Bézier for SVG-Net, a
    resumed run's own), the same for ``svgnet train``, ``svgnet ablate`` and library callers.
    ``mirror``: the probability that a training scene is seen mirrored left-right
    (:mod:`svgnet.trajectories.augment`); None: :func:`default_mirror`. ``warp``: the strength
    of the random affine warp of each training scene's focal frame, 0 to :data:`MAX_WARP`
    (:func:`svgnet.trajectories.augment.random_maps`); None: :func:`default_warp`.

    Raises
    ------
    svgkit.InputError : a bad config or input (the message names it); ``out`` holds a run and
        neither ``resume`` nor ``overwrite`` is set.
    TrainingError : the loss or the weights became NaN or infinite; nothing bad was saved.
    """
    tc = train_config or TrainConfig()
    dc = data_config or DataConfig()
    if model_kind not in MODELS:
        raise InputError(f"unknown model {model_kind!r} (one of {', '.join(MODELS)})")
    if preset not in PRESETS:
        raise InputError(f"unknown preset {preset!r} (one of {', '.join(PRESETS)})")
    check_config(dc, "svgnet train")
    check_config(tc, "svgnet train")
    if mirror is not None and not 0 <= mirror <= 1:
        raise InputError(f"svgnet train: mirror {mirror}: a probability in [0, 1]")
    if warp is not None and not 0 <= warp <= MAX_WARP:
        raise InputError(f"svgnet train: warp {warp}: a strength in [0, {MAX_WARP}]")
    overrides = dict(model_overrides or {})
    prior = (resumed_state(out, resume) if "future" not in overrides or mirror is None or warp is None
             else None)
    if "future" not in overrides:
        overrides["future"] = default_future(model_kind, prior)
    mirror = default_mirror(model_kind, prior) if mirror is None else float(mirror)
    warp = default_warp(prior) if warp is None else float(warp)
    try:
        mc = sized(preset, t_obs=dc.t_obs, t_pred=dc.t_pred, max_commands=dc.max_commands, **overrides)
    except TypeError as e:
        raise InputError(f"svgnet train: {e}") from None
    check_config(mc, "svgnet train")
    if model_kind == "lstm" and mc.future != "points":
        raise InputError("svgnet train: the lstm baseline predicts its future step by step: --future points")
    if mc.path_encoder == "raster" and warp > 0:
        raise InputError("svgnet train: --warp maps the vector scene exactly, not a raster; "
                         "train the raster path encoder without it")
    if mc.path_encoder == "raster":  # the cache (and the checkpoint, so eval and predict) carry rasters
        dc = replace(dc, raster=mc.raster)
    out = Path(out)
    checkpoint.claim_run_folder(out, resume=resume, overwrite=overwrite)  # before the cache build

    distributed = int(os.environ.get("WORLD_SIZE", "1")) > 1
    rank = 0
    if distributed:
        backend = "nccl" if torch.cuda.is_available() else "gloo"
        dist.init_process_group(backend)
        rank = dist.get_rank()
        if torch.cuda.is_available():
            local = int(os.environ.get("LOCAL_RANK", "0"))
            torch.cuda.set_device(local)
            device = device or f"cuda:{local}"
    try:
        return _train(data, out, val, model_kind, mc, dc, tc, resume, overwrite, device, workers, init_scene_encoder,
                      freeze_scene_encoder, cache_dir, cache, mirror, warp, log, distributed, rank)
    finally:
        if distributed and dist.is_initialized():
            dist.destroy_process_group()


def _train(data, out: Path, val, model_kind: str, mc: ModelConfig, dc: DataConfig, tc: TrainConfig, resume: bool,
           overwrite: bool, device, workers: int, init_scene_encoder, freeze_scene_encoder: bool, cache_dir, cache: bool,
           mirror: float, warp: float, log, distributed: bool, rank: int) -> dict:
    is_main = rank == 0
    dev = pick_device(device)
    gen = seed_everything(tc.seed + rank)

    # The cache build parses every scene once, up front, on every core (shared by the ranks).
    build_workers = max(1, (os.cpu_count() or 1) // (dist.get_world_size() if distributed else 1))

    def dataset(files):
        # Without the cache the DataLoader's workers parse the SVG files themselves, every epoch (SceneFiles).
        return (CachedSamples(files, SCENES, dc, cache_dir=cache_dir, workers=build_workers) if cache
                else SceneFiles(files, dc, warn=log))

    train_set = dataset(data)
    if is_main:
        _first_failures(train_set.failures, "training data", log)
    if len(train_set) == 0:
        raise InputError(f"{data}: no usable scenes")
    val_set = dataset(val) if val is not None else None
    if val_set is not None and is_main:
        _first_failures(val_set.failures, "validation data", log)
    if is_main:
        for line in train_set.repairs + (val_set.repairs if val_set is not None else []):
            log(f"warning: {line}")
    sampler = DistributedSampler(train_set, seed=tc.seed) if distributed else None
    # Persistent workers: a worker's start (fork, imports) costs about a second, every epoch otherwise.
    train_loader = DataLoader(train_set, batch_size=tc.batch_size, shuffle=sampler is None, sampler=sampler,
                              collate_fn=collate, num_workers=workers, generator=gen, persistent_workers=workers > 0,
                              drop_last=len(train_set) > tc.batch_size)
    val_loader = None
    if val_set is not None and len(val_set):
        vs = DistributedSampler(val_set, shuffle=False) if distributed else None
        val_loader = DataLoader(val_set, batch_size=max(tc.batch_size, 64), sampler=vs, collate_fn=collate,
                                num_workers=workers, persistent_workers=workers > 0)

    model = build_model(model_kind, mc).to(dev)
    if init_scene_encoder:
        checkpoint.load_scene_encoder(model, init_scene_encoder, freeze_scene_encoder)
    n_params = sum(p.numel() for p in model.parameters())
    if is_main:
        log(f"{model_kind}: {n_params:,} parameters on {dev}; {len(train_set):,} training scenes"
            + (f", {len(val_set):,} validation scenes" if val_set is not None else ""))

    def fits(state: dict) -> str | None:
        same = state["model_config"] == mc and state["data_config"] == dc and state["model_kind"] == model_kind
        if not same:
            return "a checkpoint of another config"
        before = state["extra"].get("mirror", 0.0)
        if before != mirror:
            return f"a run that mirrored its scenes with probability {before}, not {mirror}"
        before = state["extra"].get("warp", 0.0)
        return None if before == warp else f"a run that warped its scenes with strength {before}, not {warp}"

    task = Task(model=model, batches=train_loader, step=_steps(mirror, warp),
                # A mirrored run is validated as eval and predict use it: mirror-averaged.
                validate=((lambda m: validate(MirrorAveraged(m) if mirror > 0 else m, val_loader, dev, mc.modes))
                          if val_loader is not None else None),
                score="FDE" if mc.modes == 1 else "minFDE", fits=fits, default_epochs=20,
                slow_hint=("on a CPU pass --preset cpu --lr 1e-3 --max-paths 32 (this model is sized for a GPU)"
                           if dev.type == "cpu" and model_kind == "svgnet"
                           and any(getattr(mc, k) > v for k, v in PRESETS["cpu"].items()) else None),
                saved=dict(model_config=mc, data_config=dc, model_kind=model_kind, extra={"mirror": mirror, "warp": warp}))
    result = fit(task, out, tc, resume=resume, overwrite=overwrite, log=log)
    return {"best": result.best, "score": result.score, "parameters": n_params}


def load_model(path: str | os.PathLike, device: str | torch.device = "cpu"):
    """A trajectory checkpoint's model (:data:`svgnet.model.MODELS`) with its weights, in eval
    mode: ``(model, state)``.

    Raises InputError naming the file when it holds another kind of model (a pretraining or
    classification checkpoint), its configs disagree, or the weights do not fit.
    """
    def build(state: dict) -> torch.nn.Module:
        if state["model_kind"] not in MODELS:
            raise InputError(f"{path}: a {state['model_kind']!r} checkpoint, not a trajectory model "
                             f"({', '.join(MODELS)})")
        mc, dc = state["model_config"], state["data_config"]
        if not isinstance(dc, DataConfig):
            raise InputError(f"{path}: a checkpoint of SVG data, not of scenes")
        differ = [f"{k} {getattr(mc, k)} vs {getattr(dc, k)}" for k in ("t_obs", "t_pred", "max_commands")
                  if getattr(mc, k) != getattr(dc, k)]
        if differ:
            raise InputError(f"{path}: damaged checkpoint: its model and data configs disagree ({', '.join(differ)})")
        return build_model(state["model_kind"], mc)

    return checkpoint.load_model(path, device, build)


