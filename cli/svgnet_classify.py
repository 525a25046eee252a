"""``svgnet classify``: glyph classification, SVG-Net (no agents) vs ResNet-18 on rasters."""

from __future__ import annotations

import json

import click

from ._report import RegistryChoice, library_errors
from ._training import averaging, overwrite

_PATH = click.Path(exists=True, path_type=str)


def _warn(message: str) -> None:
    click.echo(message, err=True)


@click.group()
def classify() -> None:
    """Glyph classification by font family split (the paper's section V experiment)."""


@classify.command()
@click.argument("glyphs", nargs=-1, required=True, type=_PATH, metavar="GLYPHS...")
@click.option("--out", required=True, type=click.Path(path_type=str), metavar="RUN", help="Run folder.")
@click.option("--model", type=RegistryChoice("svgnet.model.classifier", "CLASSIFIERS"), default="svgnet",
              show_default=True,
              help="svgnet: SVG-Net without agents, class head; resnet18: ResNet-18 on cairosvg rasters.")
@click.option("--classes", type=RegistryChoice("svgnet.glyphs.data", "CLASS_SETS"), default="all", show_default=True,
              help="all: 0-9 a-z A-Z (62); upper: A-Z (26).")
@click.option("--preset", type=RegistryChoice("svgnet.config", "PRESETS"), default="cpu", show_default=True,
              help="SVG-Net sizes (cpu: narrower and shallower).")
@click.option("--epochs", type=int, default=None,
              help="[default: 30; with --max-minutes, until the budget runs out or the validation accuracy "
                   "(at equal accuracy: the loss) stops improving for --patience epochs]")
@click.option("--batch-size", type=int, default=64, show_default=True)
@click.option("--lr", type=float, default=1e-3, show_default=True)
@click.option("--max-minutes", type=float, default=None, help="Training time budget (the epoch in progress ends there).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seeds the family split and training.")
@click.option("--raster", type=int, default=64, show_default=True, help="Raster side in pixels (resnet18).")
@click.option("--canonical/--no-canonical", default=True, show_default=True,
              help="svgnet: outlines in DeepSVG's canonical order (start point, direction, order).")
@click.option("--augment/--no-augment", default=True, show_default=True,
              help="Draw each training glyph through a random slant, aspect, scale and small rotation "
                   "(outline and raster alike).")
@click.option("--patience", type=int, default=100, show_default=True,
              help="With --max-minutes and no --epochs: stop after this many epochs without a better "
                   "validation accuracy or, at equal accuracy, a lower validation loss.")
@click.option("--lr-decay-every", type=float, default=10.0, show_default=True, metavar="EPOCHS",
              help="lr x 0.9 every this many epochs.")
@click.option("--max-paths", type=int, default=32, show_default=True, metavar="ROWS",
              help="Rows of each glyph's outline kept (a contour of more than 16 commands takes several); a glyph "
                   "with more has its last contours left out of the outline, and a warning counts them.")
@click.option("--resample", type=int, default=32, show_default=True, metavar="N",
              help="svgnet: read each outline redrawn in about N evenly spaced cubics in all, one row per contour "
                   "(the font's own segments removed; eval does the same); 0: the outline's own commands.")
@click.option("--resample-start", type=RegistryChoice("svgnet.glyphs.resample", "STARTS"), default=None,
              help="svgnet: where each resampled contour starts: top-left (the outline's top-left point) or "
                   "first (the canonical order's first vertex, wherever the font put it).  "
                   "[default: top-left; a resumed run its own]")
@click.option("--resample-smooth", type=float, default=None, metavar="SIGMA",
              help="svgnet: low-pass each resampled contour by a Gaussian of SIGMA box units (an em is 80 in the em frame) "
                   "before it is redrawn, so serifs and terminals matter less; 0: as drawn.  "
                   "[default: 5; a resumed run its own]")
@click.option("--resample-smooth-jitter", type=float, default=None, metavar="FRACTION",
              help="svgnet, with --augment: each training read of a glyph smoothed at one of five levels spread by "
                   "this fraction around SIGMA (0.4: 3 to 7 for 5); eval uses SIGMA; 0: always SIGMA.  "
                   "[default: 0.4 below 100 training families, else 0; a resumed run its own]")
@click.option("--resample-weight-jitter", type=float, default=None, metavar="UNITS",
              help="svgnet, with --augment: each training read of a glyph with its contours moved along their "
                   "normals by one of five offsets from -UNITS to UNITS box units (the strokes up to 2 UNITS "
                   "bolder or lighter); eval never; 0: off.  [default: 0; a resumed run its own]")
@click.option("--frame", type=RegistryChoice("svgnet.glyphs.data", "FRAMES"), default=None,
              help="The frame both models read each glyph in (outline and raster alike): em (one em the same size "
                   "for every font, the baseline at the same height) or viewbox (the file's advance box, whose "
                   "height is the font's ascender - descender).  [default: em; a resumed run its own]")
@click.option("--split-by", type=RegistryChoice("svgnet.glyphs.data", "SPLIT_BY"), default="root", show_default=True,
              help="root: families whose names share the first word (Noto Sans, Noto Serif Display; and the "
                   "clones in svgnet.glyphs.data.RELATED) go to one split; family: each family on its own.")
@click.option("--split-file", type=_PATH, default=None, metavar="FILE",
              help="Train by this family split instead of drawing one: another run's RUN/split.json, or a JSON "
                   "object of train, val and test family lists. Families it does not list train, except near "
                   "relatives of its val and test families (left out, with a note).")
@click.option("--init-encoder", type=_PATH, default=None, metavar="CKPT",
              help="svgnet: start from this checkpoint's scene encoder (svgnet pretrain's RUN/best.pt; same "
                   "--preset).")
@click.option("--arg-embedding", type=RegistryChoice("svgnet.config", "ARG_EMBEDDINGS"), default=None,
              help="svgnet: how the command arguments are embedded: linear (a linear map of the coordinates), "
                   "fourier (plus their sines and cosines at 6 octaves) or quantized (plus DeepSVG's lookup "
                   "table of 256 bins).  [default: linear; a resumed run its own]")
@click.option("--dropout", type=click.FloatRange(0, 1, max_open=True), default=None, metavar="P",
              help="svgnet: dropout in every transformer and residual layer (0: none).  "
                   "[default: 0; a resumed run its own]")
@click.option("--resume", is_flag=True, help="Continue from RUN/last.pt (with its stored split).")
@overwrite
@averaging
@click.option("--device", default=None, help="cpu, cuda, cuda:1, mps (default: automatic).")
@click.option("--cache-dir", type=click.Path(path_type=str), default=None, metavar="DIR",
              help="Where the tensor cache goes (default: GLYPHS/.svgnet-cache).")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Processes that build the tensor cache and resample the outlines not kept yet "
                   "(GLYPHS/.svgnet-cache/.../resampled) [default: every core].")
def train(glyphs: tuple[str, ...], out: str, model: str, classes: str, preset: str, epochs: int | None,
          batch_size: int,
          lr: float, max_minutes: float | None, seed: int, raster: int, canonical: bool, augment: bool, patience: int, lr_decay_every: float,
          max_paths: int, resample: int, resample_start: str | None, resample_smooth: float | None,
          resample_smooth_jitter: float | None, resample_weight_jitter: float | None, frame: str | None, split_by: str, split_file: str | None, init_encoder: str | None,
          arg_embedding: str | None, dropout: float | None,
          resume: bool, overwrite: bool,
          schedule: str, warmup: int, ema: float, device: str | None,
          cache_dir: str | None, workers: int | None) -> None:
    """Train a glyph classifier on the train font families of GLYPHS (svgkit fonts output).

    Unreadable files are reported as warnings and skipped; the rest trains.
    Prints a JSON summary (best validation accuracy, seconds per epoch, split sizes).
    """
    from svgnet.glyphs.classify import train_classifier

    with library_errors():
        result = train_classifier(glyphs, out, model=model, classes=classes, preset=preset, epochs=epochs,
                                  batch_size=batch_size, lr=lr, max_minutes=max_minutes, seed=seed, raster=raster,
                                  canonical=canonical, augment=augment, patience=patience, lr_decay_every=lr_decay_every,
                                  max_paths=max_paths, resample=resample, resample_start=resample_start,
                                  resample_smooth=resample_smooth, resample_smooth_jitter=resample_smooth_jitter,
                                  resample_weight_jitter=resample_weight_jitter,
                                  frame=frame, split_by=split_by, split_file=split_file,
                                  init_encoder=init_encoder, arg_embedding=arg_embedding,
                                  dropout=dropout, resume=resume, overwrite=overwrite, schedule=schedule, ema=ema, warmup=warmup,
                                  device=device, cache_dir=cache_dir, workers=workers, log=_warn)
    click.echo(json.dumps(result))


@classify.command("eval")
@click.argument("glyphs", nargs=-1, required=True, type=_PATH, metavar="GLYPHS...")
@click.option("--checkpoint", required=True, type=_PATH, metavar="CKPT", help="RUN/best.pt of classify train.")
@click.option("--split", type=RegistryChoice("svgnet.glyphs.data", "SPLITS"), default=None,
              help="Evaluate on the glyphs of this stored family split of the checkpoint instead "
                   "[default: every family in GLYPHS that the checkpoint did not train on].")
@click.option("--json", "as_json", is_flag=True, help="One JSON object (accuracy 0..1, per-class figures).")
@click.option("--views", "n_views", type=click.IntRange(min=1), default=1, show_default=True,
              help="Average each glyph's class probabilities over this many test-time views (as it is, "
                   "slanted both ways, widened, narrowed, slanted twice as far; at most 7).")
@click.option("--groups", type=_PATH, default=None, metavar="FILE",
              help="Also the accuracy by group of families: FILE maps family names to groups, as one JSON "
                   "object {family: group} or JSON lines with family and category (scripts/fontsource.lock); "
                   "families it does not list are 'other'.")
@click.option("--device", default=None)
@click.option("--cache-dir", type=click.Path(path_type=str), default=None, metavar="DIR",
              help="Where the tensor cache goes (default: GLYPHS/.svgnet-cache).")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Processes that build the tensor cache and resample the outlines not kept yet "
                   "(GLYPHS/.svgnet-cache/.../resampled) [default: every core].")
def evaluate(glyphs: tuple[str, ...], checkpoint: str, split: str | None, as_json: bool, n_views: int,
             groups: str | None, device: str | None, cache_dir: str | None, workers: int | None) -> None:
    """Accuracy of a classifier on the font families of GLYPHS it did not train on.

    GLYPHS may be any svgkit fonts output: families the checkpoint trained on are left out
    with a warning naming them (only those: an error). --split test|val|train scores the
    families of the checkpoint's stored split instead. --groups FILE adds the accuracy by group
    of families (for example scripts/fontsource.lock: sans-serif, serif, monospace, display).
    Without --json: a Markdown table of the accuracy, the groups, the o/O/0 and l/I/1
    confusions, the case pairs and the 10 worst classes.
    """
    from svgnet.glyphs.classify import evaluate_classifier
    from svgnet.glyphs.report import markdown, read_groups

    with library_errors():
        result = evaluate_classifier(glyphs, checkpoint, split, n_views=n_views,
                                     groups=read_groups(groups) if groups else None, device=device,
                                     cache_dir=cache_dir, workers=workers, log=_warn)
    click.echo(json.dumps(result) if as_json else markdown(result))
