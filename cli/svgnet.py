"""The ``svgnet`` command: SVG-Net on scene SVGs (torch is imported only inside commands)."""

from __future__ import annotations

import json
import os
import sys

import click

from ._report import LazyBar, RegistryChoice, error, finish, library_errors
from ._training import averaging, overwrite

_PATH = click.Path(exists=True, path_type=str)
_CACHE_DIR = click.option("--cache-dir", type=click.Path(file_okay=False, path_type=str), default=None,
                          metavar="DIR", help="Keep the tensor cache here (default: DATA/.svgnet-cache; "
                                              "for read-only data folders).")


def _strict(row: dict) -> dict:
    """A result row as strict JSON: NaN and infinities (a metric over no scene) become null."""
    import math

    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
def main() -> None:
    """SVG-Net: trajectory prediction from scene SVGs."""
    import importlib.util

    if importlib.util.find_spec("torch") is None:
        error("svgnet needs torch: install the svgnet extra: pip install 'svgnet[svgnet]'")
        sys.exit(1)


@main.command()
def info() -> None:
    """Print the versions and the device SVG-Net would run on."""
    import torch

    import svgkit
    import svgnet
    from svgnet.engine.device import pick_device

    click.echo(f"svgnet {svgnet.__version__}, svgkit {svgkit.__version__}, torch {torch.__version__}")
    click.echo(f"device: {pick_device()}")


def _data_config(t_obs: int, t_pred: int, max_paths: int, max_agents: int):
    from svgnet.config import DataConfig

    return DataConfig(t_obs=t_obs, t_pred=t_pred, max_paths=max_paths, max_agents=max_agents)


_DATA_OPTIONS = [
    click.option("--t-obs", type=int, default=20, show_default=True, help="Observed steps (Argoverse 2: 50)."),
    click.option("--t-pred", type=int, default=30, show_default=True, help="Predicted steps (Argoverse 2: 60)."),
    click.option("--max-paths", type=int, default=64, show_default=True, help="Map paths per scene, nearest first."),
    click.option("--max-agents", type=int, default=16, show_default=True, help="Other agents per scene, nearest first."),
]


def data_options(f):
    for opt in reversed(_DATA_OPTIONS):
        f = opt(f)
    return f


def future_options(f):
    """--future and --future-segments (ModelConfig.future, .future_segments) of train and ablate."""
    f = click.option("--future-segments", type=click.IntRange(min=1), default=2, show_default=True,
                     help="Bézier segments of a bezier future.")(f)
    return click.option("--future", type=RegistryChoice("svgnet.config", "FUTURES"), default=None,
                        help="points: H x 2 free coordinates per mode; bezier: a C2 cubic spline of "
                             "--future-segments Bézier segments from the current position, sampled at 10 Hz "
                             "[default: bezier for svgnet, points for the lstm and mlp baselines; with "
                             "--resume, the run's own].")(f)


def mirror_option(f):
    """--mirror (the share of training scenes mirrored) of train and ablate."""
    return click.option("--mirror", type=click.FloatRange(0, 1), default=None,
                        help="Probability that a training scene is seen mirrored left-right (roads, agents and "
                             "future); such a model's predictions are then mirror-averaged (eval, predict --tta) "
                             "[default: 0.5 for svgnet, 0 for the lstm and mlp baselines; with --resume, the "
                             "run's own].")(f)


def _future(future: str | None, future_segments: int) -> dict:
    """ModelConfig overrides; no ``future`` when none was given: training picks it (default_future)."""
    return {"future_segments": future_segments, **({"future": future} if future else {})}


@main.command()
@click.argument("data", type=_PATH, metavar="DATA")
@data_options
@click.option("--workers", type=click.IntRange(min=1), default=os.cpu_count() or 1, show_default=True,
              help="Parsing processes.")
@_CACHE_DIR
@click.option("--verify", is_flag=True, help="Also read every cached shard through and rebuild damaged ones.")
@click.pass_context
def cache(ctx: click.Context, data: str, t_obs: int, t_pred: int, max_paths: int, max_agents: int, workers: int,
          cache_dir: str | None, verify: bool) -> None:
    """Build (or bring up to date) the tensor cache of a folder of scene SVGs.

    Damaged shards (truncated, missing files; with --verify also NaN values) are rebuilt
    from their scene files, and a warning line says so.
    """
    from svgnet.cache import cache_command
    from svgnet.trajectories.scenes import SCENES

    bar = LazyBar("caching")
    try:
        with library_errors():
            report = cache_command(data, SCENES, _data_config(t_obs, t_pred, max_paths, max_agents), workers=workers,
                                   progress=bar.update, on_total=bar.total, cache_dir=cache_dir, verify=verify)
    finally:
        bar.close()
    for line in report.repairs:
        click.echo(f"warning: {line}", err=True)
    finish(ctx, report)


@main.command()
@click.argument("data", type=_PATH, metavar="DATA")
@click.option("--val", type=_PATH, default=None, metavar="VAL", help="Validation scenes (metrics every epoch).")
@click.option("--out", required=True, type=click.Path(path_type=str), metavar="RUN", help="Run folder.")
@click.option("--model", "model_kind", type=RegistryChoice("svgnet.model", "MODELS"), default="svgnet",
              show_default=True,
              help="svgnet; lstm: history-only LSTM baseline; mlp: plain MLP over history, 8 centerlines, 8 agents.")
@click.option("--preset", type=RegistryChoice("svgnet.config", "PRESETS"), default="paper", show_default=True,
              help="paper: the paper's sizes; cpu: narrower and shallower, for CPUs.")
@click.option("--modes", type=click.IntRange(1, 64), default=1, show_default=True, help="K predicted trajectories.")
@click.option("--inputs", type=RegistryChoice("svgnet.model", "INPUTS"),
              default="history+scene+agents", show_default=True, help="Input ablation.")
@future_options
@mirror_option
@click.option("--warp", type=click.FloatRange(0, 0.5), default=None, metavar="STRENGTH",
              help="Warp each training scene by a random affine map of its focal frame that keeps the heading: "
                   "x and y scaled by 1 ± STRENGTH, sheared by up to ± STRENGTH [default: 0; with --resume, "
                   "the run's own].")
@click.option("--epochs", type=click.IntRange(min=1), default=None,
              help="[default: 20; with --max-minutes, until the budget runs out or the validation score "
                   "stops improving for 5 epochs]")
@click.option("--batch-size", type=click.IntRange(min=1), default=32, show_default=True,
              help="Per process (DDP: times the world size).")
@click.option("--lr", type=click.FloatRange(min=0, min_open=True), default=1e-4, show_default=True)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--max-minutes", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Training time budget (the epoch in progress ends there; without --epochs the lr anneals "
                   "over it).")
@averaging
@click.option("--resume", is_flag=True,
              help="Continue from RUN/last.pt (when there is none yet, say so and start at epoch 1).")
@overwrite
@_CACHE_DIR
@click.option("--cache/--no-cache", default=True, show_default=True,
              help="Read the scenes once into the tensor cache (see `svgnet cache`), or parse the SVG files "
                   "themselves in the DataLoader's workers every epoch.")
@click.option("--workers", type=click.IntRange(min=0), default=None,
              help="DataLoader worker processes [default: 0 with the cache, every core without it].")
@click.option("--device", default=None, help="cpu, cuda, cuda:1, mps (default: automatic).")
@click.option("--init-scene-encoder", type=_PATH, default=None, metavar="CKPT", help="Scene encoder weights to start from.")
@click.option("--freeze-scene-encoder", is_flag=True, help="Keep the initialized scene encoder fixed.")
@data_options
def train(data: str, val: str | None, out: str, model_kind: str, preset: str, modes: int, inputs: str,
          future: str | None, future_segments: int, mirror: float | None, warp: float | None, epochs: int | None,
          batch_size: int, lr: float, seed: int, max_minutes: float | None, schedule: str, warmup: int, ema: float,
          resume: bool, overwrite: bool, device: str | None,
          init_scene_encoder: str | None, freeze_scene_encoder: bool, cache_dir: str | None, cache: bool,
          workers: int | None, t_obs: int, t_pred: int, max_paths: int, max_agents: int) -> None:
    """Train SVG-Net (or the LSTM or MLP baseline) on a folder of scene SVGs.

    Multi-GPU / multi-node: torchrun --nproc_per_node=N -m cli.svgnet train ...
    """
    from svgnet.config import TrainConfig
    from svgnet.trajectories.train import train as run

    with library_errors():
        result = run(data, out, val=val, model_kind=model_kind, preset=preset,
                     model_overrides={"modes": modes, "inputs": inputs, **_future(future, future_segments)},
                     data_config=_data_config(t_obs, t_pred, max_paths, max_agents),
                     train_config=TrainConfig(epochs=epochs, batch_size=batch_size, lr=lr, seed=seed,
                                              max_minutes=max_minutes, schedule=schedule, ema=ema,
                                              warmup=warmup),
                     resume=resume, overwrite=overwrite, device=device, init_scene_encoder=init_scene_encoder,
                     freeze_scene_encoder=freeze_scene_encoder, cache_dir=cache_dir, cache=cache, mirror=mirror, warp=warp,
                     workers=workers if workers is not None else (0 if cache else os.cpu_count() or 1),
                     log=lambda m: click.echo(m, err=True))
    click.echo(json.dumps(result))


@main.command("eval")
@click.argument("data", type=_PATH, metavar="DATA")
@click.option("--checkpoint", "checkpoints", multiple=True, type=_PATH, metavar="CKPT", help="Checkpoint(s) to evaluate.")
@click.option("--baseline", "baselines", multiple=True, type=click.Choice(["cv", "nn"]), help="Baseline(s) to evaluate.")
@click.option("--train", "train_data", type=_PATH, default=None, metavar="DATA", help="Training scenes (for nn).")
@click.option("--modes", type=click.IntRange(1, 64), default=1, show_default=True, help="K for the nn baseline.")
@click.option("--json", "as_json", is_flag=True, help="One JSON object per predictor instead of a table.")
@click.option("--tta", type=RegistryChoice("svgnet.trajectories.tta", "TTA"), default="auto", show_default=True,
              help="Test-time mirror averaging: the prediction averaged with that of the scene's mirror image "
                   "(auto: for a model trained with --mirror; mirror: always; off: never).")
@click.option("--device", default=None)
@_CACHE_DIR
@data_options
@click.pass_context
def evaluate(ctx: click.Context, data: str, checkpoints: tuple[str, ...], baselines: tuple[str, ...],
             train_data: str | None, modes: int, as_json: bool, tta: str, device: str | None, cache_dir: str | None,
             t_obs: int, t_pred: int, max_paths: int, max_agents: int) -> None:
    """ADE, FDE, MR (and minADE/minFDE/MR/brier-minFDE for K > 1) on a folder of scenes.

    Scenes that cannot be read are left out of the metrics: each is reported on stderr, the
    rows say how many ("failed"), and the exit code is 1.
    """
    from svgnet.trajectories.evaluate import evaluate as run, markdown

    if not checkpoints and not baselines:
        raise click.UsageError("give --checkpoint and/or --baseline")
    rows = []
    with library_errors():
        for c in checkpoints:
            rows.append(run(data, checkpoint_path=c, device=device, cache_dir=cache_dir, tta=tta))
        for b in baselines:
            rows.append(run(data, baseline=b, train_data=train_data, modes=modes, device=device,
                            data_config=_data_config(t_obs, t_pred, max_paths, max_agents), cache_dir=cache_dir))
    failures = {}
    for r in rows:
        failures.update({f: reason for f, reason in r.pop("failures")})
    if as_json:
        for r in rows:
            click.echo(json.dumps(_strict(r)))
    else:
        click.echo(markdown(rows))
    for reason in failures.values():
        error(reason)
    if failures:
        error(f"{len(failures)} scene(s) could not be read and are not in the metrics "
              f"({max(r['scenes'] for r in rows)} evaluated)")
        ctx.exit(1)


@main.command()
@click.argument("data", type=_PATH, metavar="DATA")
@click.option("--val", type=_PATH, required=True, metavar="VAL", help="Validation scenes the rows are compared on.")
@click.option("--out", required=True, type=click.Path(path_type=str), metavar="DIR", help="Runs and the table.")
@click.option("--rows", default="history,history+scene,history+scene+agents", show_default=True,
              help="Comma-separated rows: history, history+scene, history+scene+agents, raster-resnet18, "
                   "mlp-path-encoder, transformer-history, shared-layers.")
@click.option("--preset", type=RegistryChoice("svgnet.config", "PRESETS"), default="cpu", show_default=True)
@click.option("--epochs", type=click.IntRange(min=1), default=None,
              help="Per row [default: 20; with --max-minutes, until the budget runs out or the validation "
                   "score stops improving for 5 epochs].")
@click.option("--batch-size", type=int, default=32, show_default=True)
@click.option("--lr", type=float, default=1e-4, show_default=True)
@click.option("--max-minutes", type=float, default=None, help="Training time budget per row.")
@future_options
@mirror_option
@overwrite
@data_options
def ablate(data: str, val: str, out: str, rows: str, preset: str, epochs: int | None, batch_size: int, lr: float,
           max_minutes: float | None, future: str | None, future_segments: int, mirror: float | None,
           overwrite: bool, t_obs: int, t_pred: int, max_paths: int, max_agents: int) -> None:
    """Train and evaluate the paper's ablation rows on the same data and budget; writes DIR/ablation.md."""
    from svgnet.config import TrainConfig
    from svgnet.trajectories.ablate import ablate as run
    from svgnet.trajectories.evaluate import markdown

    with library_errors():
        results = run(data, val, out, rows=tuple(r.strip() for r in rows.split(",") if r.strip()), preset=preset,
                      model_overrides=_future(future, future_segments),
                      data_config=_data_config(t_obs, t_pred, max_paths, max_agents),
                      train_config=TrainConfig(epochs=epochs, batch_size=batch_size, lr=lr, max_minutes=max_minutes),
                      mirror=mirror, overwrite=overwrite, log=lambda m: click.echo(m, err=True))
    click.echo(markdown(results))


@main.command()
@click.argument("files", nargs=-1, required=True, type=_PATH, metavar="SCENE.svg...")
@click.option("--checkpoint", type=_PATH, default=None, metavar="CKPT",
              help="Default: the bundled example model (examples/model/svgnet-sim.pt).")
@click.option("--out", type=click.Path(file_okay=False, path_type=str), default=None, metavar="DIR",
              help="Write the predicted scenes here instead of rewriting the inputs.")
@click.option("--png", is_flag=True, help="Also render each scene with its prediction to a PNG beside it.")
@click.option("--device", default=None)
@click.option("--onnx", type=click.Path(dir_okay=False, path_type=str), default=None, metavar="MODEL.onnx",
              help="Run this `svgnet export` file with onnxruntime instead of a checkpoint (needs the onnx extra).")
@click.option("--tta", type=RegistryChoice("svgnet.trajectories.tta", "TTA"), default="auto", show_default=True,
              help="Test-time mirror averaging: the prediction averaged with that of the scene's mirror image "
                   "(auto: for a model trained with --mirror; mirror: always; off: never).")
@click.pass_context
def predict(ctx: click.Context, files: tuple[str, ...], checkpoint: str | None, out: str | None, png: bool,
            device: str | None, onnx: str | None, tta: str) -> None:
    """Predict the focal agent's future in scene SVGs; write it (and attention) into the files."""
    from pathlib import Path

    from svgnet.trajectories.predict import predict as run

    if onnx is not None and checkpoint is not None:
        raise click.UsageError("give --checkpoint or --onnx, not both")
    if checkpoint is None and onnx is None:
        bundled = Path(__file__).resolve().parent.parent / "examples" / "model" / "svgnet-sim.pt"
        if not bundled.exists():
            error(f"no --checkpoint given and no bundled model at {bundled}")
            sys.exit(2)
        checkpoint = str(bundled)
    with library_errors():
        report = run(files, checkpoint, out=out, png=png, device=device, onnx=onnx, tta=tta,
                     on_result=lambda r: click.echo(json.dumps(r, separators=(",", ":"))))
    finish(ctx, report)


@main.command("export")
@click.argument("checkpoint", type=_PATH, metavar="CKPT")
@click.option("-o", "--out", required=True, type=click.Path(dir_okay=False, path_type=str), metavar="MODEL.onnx",
              help="The ONNX file to write.")
@click.option("--opset", type=click.IntRange(min=18), default=None, help="ONNX opset [default: the exporter's].")
def export(checkpoint: str, out: str, opset: int | None) -> None:
    """Export a trajectory checkpoint to ONNX for `svgnet predict --onnx` (needs the onnx extra).

    The file carries the data config and the model kind (metadata), and the batch size is
    dynamic. It is checked once with onnxruntime against the checkpoint's model.
    """
    from svgnet.trajectories.export import export as run

    with library_errors():
        result = run(checkpoint, out, opset=opset)
    click.echo(json.dumps(result))


# The SVG tasks beyond trajectories live in their own modules.
from .svgnet_classify import classify  # noqa: E402
from .svgnet_pretrain import pretrain  # noqa: E402

main.add_command(classify)
main.add_command(pretrain)

if __name__ == "__main__":  # pragma: no cover
    main()
