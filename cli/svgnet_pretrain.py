"""``svgnet pretrain``: the scene encoder pretrained by reconstructing SVG icons (torch imported inside)."""

from __future__ import annotations

import json

import click

from ._report import RegistryChoice, library_errors
from ._training import averaging, overwrite

_PATH = click.Path(exists=True, path_type=str)


@click.command()
@click.argument("icons", nargs=-1, required=True, type=_PATH, metavar="ICONS...")
@click.option("--out", required=True, type=click.Path(path_type=str), metavar="RUN", help="Run folder.")
@click.option("--preset", type=RegistryChoice("svgnet.config", "PRESETS"), default="cpu", show_default=True,
              help="Model sizes; train SVG-Net with the same preset to transfer the encoder.")
@click.option("--epochs", type=click.IntRange(min=1), default=None,
              help="[default: 50; with --max-minutes, until the budget runs out or the validation loss "
                   "stops improving for 5 epochs]")
@click.option("--batch-size", type=int, default=32, show_default=True, help="Icons per step.")
@click.option("--lr", type=float, default=1e-3, show_default=True, help="AdamW learning rate (constant; over a --max-minutes budget without --epochs it anneals, "
                   "see --schedule).")
@click.option("--max-minutes", type=float, default=None, help="Training time budget (the epoch in progress ends there).")
@click.option("--val-fraction", type=float, default=0.1, show_default=True, help="Share of the files held out.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seeds the split and the training.")
@click.option("--max-paths", type=int, default=32, show_default=True, help="Path rows kept per icon.")
@click.option("--reconstructions", type=int, default=16, show_default=True, metavar="N",
              help="Held-out icons drawn beside their reconstruction in RUN/reconstructions/.")
@click.option("--workers", type=int, default=1, show_default=True, help="Processes for building the cache.")
@click.option("--device", default=None, help="cpu, cuda, cuda:1, mps (default: automatic).")
@overwrite
@averaging
def pretrain(icons: tuple[str, ...], out: str, preset: str, epochs: int | None, batch_size: int, lr: float,
             max_minutes: float | None, val_fraction: float, seed: int, max_paths: int, reconstructions: int,
             workers: int, device: str | None, overwrite: bool, schedule: str, warmup: int, ema: float) -> None:
    """Pretrain SVG-Net's scene encoder by reconstructing SVG icons (folders of *.svg).

    A DeepSVG-style decoder reconstructs every path from the encoder's latent. Writes
    RUN/best.pt, log.csv, split.json (the held-out files), metrics.json (command accuracy,
    argument error and Chamfer distance on the held-out icons) and reconstructions/.
    Then: svgnet train DATA --preset SAME --init-scene-encoder RUN/best.pt --freeze-scene-encoder
    """
    from svgnet.config import SvgConfig
    from svgnet.icons.pretrain import pretrain as run

    with library_errors():
        result = run(list(icons), out, preset=preset, svg_config=SvgConfig(max_paths=max_paths), epochs=epochs,
                     batch_size=batch_size, lr=lr, max_minutes=max_minutes, val_fraction=val_fraction, seed=seed,
                     reconstructions=reconstructions, device=device, workers=workers, overwrite=overwrite,
                     schedule=schedule, ema=ema, warmup=warmup,
                     log=lambda m: click.echo(m, err=True))
    click.echo(json.dumps(result))
