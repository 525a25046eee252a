"""Options every training command shares (``svgnet train``, ``pretrain``, ``classify train``)."""

from __future__ import annotations

import click

overwrite = click.option(
    "--overwrite", is_flag=True,
    help="Start afresh in a RUN folder that holds an earlier run (its checkpoints and log are removed); "
         "without it such a folder is refused.")


def averaging(f):
    """--schedule, --warmup and --ema (svgnet.config.TrainConfig.schedule, .warmup, .ema)."""
    f = click.option("--warmup", type=click.IntRange(min=0), default=0, show_default=True, metavar="STEPS",
                     help="Raise the lr linearly over this many first steps (the paper preset from scratch "
                          "needs it; 0: none).")(f)
    f = click.option("--ema", type=click.FloatRange(0, 1, max_open=True), default=0.999, show_default=True,
                     help="Validate and save an exponential moving average of the weights with this decay per "
                          "step (0: the weights as trained).")(f)
    return click.option("--schedule", type=click.Choice(["auto", "step", "cosine"]), default="auto",
                        show_default=True,
                        help="lr schedule. step: x0.9 every few epochs (train: 2.5; classify train: "
                             "--lr-decay-every; pretrain: constant); cosine: down to 1 % over the run (its "
                             "--epochs, else the --max-minutes budget's time); auto: cosine when the budget ends "
                             "the run, step otherwise.")(f)
