"""The training engine (svgnet.engine.loop.fit) on a toy task: the budget, the patience, the default count."""

from __future__ import annotations

import csv
import itertools
import types

import pytest
import torch

from svgnet.config import ModelConfig, SvgConfig, TrainConfig
from svgnet.engine import checkpoint, loop


def toy_task(scores, default_epochs: int = 20) -> loop.Task:
    """A linear model on one fixed batch whose validation score is the next of ``scores``."""
    torch.manual_seed(0)
    model = torch.nn.Linear(2, 1)
    batches = [{"x": torch.randn(8, 2), "y": torch.randn(8, 1)}]
    it = iter(scores)

    def step(m, batch):
        return torch.nn.functional.mse_loss(m(batch["x"]), batch["y"]), {}

    return loop.Task(model=model, batches=batches, step=step, validate=lambda m: {"loss": next(it)},
                     score="loss", default_epochs=default_epochs,
                     saved=dict(model_config=ModelConfig(), data_config=SvgConfig(), model_kind="toy"))


def test_a_budget_without_epochs_stops_when_the_score_stops_improving(tmp_path):
    lines = []
    scores = [3.0, 2.0, 2.5, 2.6, 2.7] + [9.0] * 100
    run = loop.fit(toy_task(scores), tmp_path, TrainConfig(epochs=None, max_minutes=60, patience=3),
                   log=lines.append)
    assert run.stopped == "patience" and run.epochs == 5 and run.best == 2.0 and run.best_epoch == 2
    assert any("has not improved for 3 epochs" in line for line in lines)
    assert len(list(csv.DictReader((tmp_path / "log.csv").open()))) == 5
    assert checkpoint.load(tmp_path / "best.pt")["epoch"] == 2 and checkpoint.load(tmp_path / "last.pt")["epoch"] == 5


def test_a_tiebreak_decides_between_equal_scores_and_keeps_the_patience_waiting(tmp_path):
    """A saturated accuracy (1.0 from epoch 2) whose loss still falls: best.pt moves on with
    the loss and the patience waits; a resumed run keeps the best pair."""
    accuracy = [0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0] + [0.9] * 100
    loss = [2.0, 1.0, 0.8, 0.9, 0.7, 0.7, 0.75, 0.8] + [3.0] * 100
    metrics = iter([{"accuracy": a, "loss": v} for a, v in zip(accuracy, loss)])

    def task():
        t = toy_task([])
        return loop.Task(model=t.model, batches=t.batches, step=t.step, validate=lambda m: next(metrics),
                         score="accuracy", higher_is_better=True, tiebreak="loss", saved=t.saved)

    lines = []
    run = loop.fit(task(), tmp_path, TrainConfig(epochs=None, max_minutes=60, patience=3), log=lines.append)
    # Epochs 3 and 5 lower the loss at accuracy 1.0; 4 and 6-8 do not: stopped after 8.
    assert run.stopped == "patience" and run.epochs == 8 and run.best == 1.0 and run.best_epoch == 5
    assert checkpoint.load(tmp_path / "best.pt")["epoch"] == 5
    assert any("neither the accuracy nor, at equal accuracy, the loss has improved for 3 epochs" in line
               for line in lines)
    # Resumed: an epoch of accuracy 1.0 and loss 0.71 is not better than the stored 1.0 / 0.7.
    metrics = iter([{"accuracy": 1.0, "loss": 0.71}, {"accuracy": 1.0, "loss": 0.6}])
    run = loop.fit(task(), tmp_path, TrainConfig(epochs=10), resume=True, log=lambda m: None)
    assert run.best_epoch == 10 and checkpoint.load(tmp_path / "best.pt")["epoch"] == 10


def test_a_budget_without_epochs_trains_past_the_default_count(tmp_path, monkeypatch):
    """Always improving: the budget alone ends the run, long after the task's default of 20."""
    clock = itertools.count(0.0, 0.5)  # every reading of the clock half a second later
    monkeypatch.setattr(loop, "time", types.SimpleNamespace(monotonic=lambda: next(clock)))
    scores = (100.0 - i for i in itertools.count())
    run = loop.fit(toy_task(scores), tmp_path, TrainConfig(epochs=None, max_minutes=3, patience=2),
                   log=lambda m: None)
    assert run.stopped == "budget" and run.epochs > 30 and run.best_epoch == run.epochs


def test_no_epochs_and_no_budget_is_the_tasks_default_count(tmp_path):
    run = loop.fit(toy_task(itertools.repeat(1.0), default_epochs=3), tmp_path, TrainConfig(), log=lambda m: None)
    assert run.epochs == 3 and run.stopped is None  # the patience counts only for a budget


def test_a_given_epoch_count_ignores_the_patience(tmp_path):
    run = loop.fit(toy_task(itertools.repeat(1.0)), tmp_path, TrainConfig(epochs=4, max_minutes=60, patience=1),
                   log=lambda m: None)
    assert run.epochs == 4 and run.stopped is None


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_a_non_finite_score_stops_before_saving(tmp_path, value):
    with pytest.raises(loop.TrainingError, match="epoch 2, step 1: the loss is"):
        loop.fit(toy_task([1.0, value]), tmp_path, TrainConfig(epochs=3), log=lambda m: None)
    assert checkpoint.load(tmp_path / "last.pt")["epoch"] == 1


class _Stop(Exception):
    pass


@pytest.mark.parametrize("command", ["train", "pretrain", "classify"])
def test_every_command_passes_a_budget_without_epochs_to_the_engine(command, tmp_path, monkeypatch):
    """``--max-minutes`` without ``--epochs`` reaches the engine as epochs=None (budget or patience);
    ``--schedule``, ``--warmup`` and ``--ema`` reach it too."""
    import shutil
    from pathlib import Path

    from click.testing import CliRunner

    from cli.svgnet import main
    from test_classify import make_glyphs
    from test_pretrain import write_icons

    seen = []

    def fake_fit(task, out, tc, **kw):
        seen.append(tc)
        raise _Stop

    if command == "train":
        import svgnet.trajectories.train as mod

        data = tmp_path / "scenes"
        shutil.copytree(Path(__file__).resolve().parents[1] / "examples" / "scenes", data,
                        ignore=shutil.ignore_patterns(".svgnet-cache"))
        args = ["train", str(data), "--preset", "cpu"]
    elif command == "pretrain":
        import svgnet.icons.pretrain as mod

        args = ["pretrain", str(write_icons(tmp_path / "icons", n=4))]
    else:
        import svgnet.glyphs.classify as mod

        args = ["classify", "train", str(make_glyphs(tmp_path / "glyphs", families=3))]
    monkeypatch.setattr(mod, "fit", fake_fit)
    r = CliRunner().invoke(main, [*args, "--out", str(tmp_path / "run"), "--max-minutes", "7", "--device", "cpu",
                                  "--schedule", "step", "--ema", "0.5", "--warmup", "40"])
    assert isinstance(r.exception, _Stop), r.output
    assert seen[0].epochs is None and seen[0].max_minutes == 7.0
    assert seen[0].schedule == "step" and seen[0].ema == 0.5 and seen[0].warmup == 40


@pytest.mark.parametrize("preset, hint", [("paper", True), ("cpu", False)])
def test_svgnet_train_on_a_cpu_advises_the_cpu_settings_for_a_gpu_sized_model(preset, hint, tmp_path, monkeypatch):
    """Issue 13, goal 3: the advice is the settings measured to reach goal 2 in 40 CPU minutes."""
    import shutil
    from pathlib import Path

    from click.testing import CliRunner

    import svgnet.trajectories.train as mod
    from cli.svgnet import main

    seen = []

    def fake_fit(task, out, tc, **kw):
        seen.append(task.slow_hint)
        raise _Stop

    data = tmp_path / "scenes"
    shutil.copytree(Path(__file__).resolve().parents[1] / "examples" / "scenes", data,
                    ignore=shutil.ignore_patterns(".svgnet-cache"))
    monkeypatch.setattr(mod, "fit", fake_fit)
    r = CliRunner().invoke(main, ["train", str(data), "--out", str(tmp_path / "run"), "--preset", preset,
                                  "--device", "cpu"])
    assert isinstance(r.exception, _Stop), r.output
    if hint:
        assert "--preset cpu --lr 1e-3 --max-paths 32" in seen[0]
    else:
        assert seen[0] is None


def test_an_epoch_longer_than_the_budget_is_announced_early_with_the_hint(tmp_path, monkeypatch):
    """Issue 13: a CPU user whose first epoch will not fit --max-minutes hears it at the start."""
    clock = itertools.count(0.0, 1.0)  # every clock reading one second later
    monkeypatch.setattr(loop, "time", types.SimpleNamespace(monotonic=lambda: next(clock)))
    task = toy_task(itertools.repeat(1.0))
    task.batches = task.batches * 200
    task.slow_hint = "pass --preset cpu"
    lines = []
    loop.fit(task, tmp_path, TrainConfig(epochs=None, max_minutes=1), log=lines.append)
    (note,) = [line for line in lines if line.startswith("note: ")]
    assert "one epoch (200 steps) takes about" in note and "more than the 1-minute budget" in note
    assert note.endswith("; pass --preset cpu")
    assert lines.index(note) < next(i for i, line in enumerate(lines) if line.startswith("epoch "))


def test_eta_note():
    assert loop.eta_note(100.0, 10, 1.0, None, None, "hint") is None  # a 10 s epoch, no budget
    assert loop.eta_note(100.0, 200, 1.0, None, None, "hint").endswith("takes about 3.3 min; hint")  # long
    assert loop.eta_note(100.0, 200, 1.0, None, None, None).endswith("takes about 3.3 min")  # no advice to give
    # A budget that holds a few long epochs says how many, and the advice.
    assert loop.eta_note(100.0, 200, 1.0, 700.0, 12, "hint").endswith("3.3 min: about 3 in the 12-minute budget; hint")
    assert loop.eta_note(100.0, 10, 1.0, 5.0, 0.1, "hint").endswith("; hint")  # over the budget: the hint
