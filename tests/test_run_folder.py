"""A fresh training run never replaces an earlier run's checkpoints unless told to (--overwrite)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from cli.svgnet import main
from svgnet.config import TrainConfig
from svgnet.engine import checkpoint, loop
from test_classify import make_glyphs
from test_engine import toy_task
from test_pretrain import write_icons

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _earlier_run(folder: Path) -> dict[str, bytes]:
    """A run folder with an earlier run's files; returns their bytes."""
    loop.fit(toy_task([1.0, 0.5]), folder, TrainConfig(epochs=2), log=lambda m: None)
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def test_fit_refuses_a_folder_holding_a_run(tmp_path):
    before = _earlier_run(tmp_path)
    with pytest.raises(checkpoint.InputError, match=r"already holds a training run \(last.pt and best.pt\); "
                                                    r"pass --resume .* --overwrite"):
        loop.fit(toy_task([3.0]), tmp_path, TrainConfig(epochs=1), log=lambda m: None)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before


def test_a_best_pt_alone_is_a_run_too(tmp_path):
    _earlier_run(tmp_path)
    (tmp_path / "last.pt").unlink()
    with pytest.raises(checkpoint.InputError, match=r"already holds a training run \(best.pt\)"):
        checkpoint.claim_run_folder(tmp_path)
    checkpoint.claim_run_folder(tmp_path, resume=True)
    checkpoint.claim_run_folder(tmp_path, overwrite=True)
    checkpoint.claim_run_folder(tmp_path / "new")  # a folder that does not exist yet


def test_overwrite_starts_afresh_and_removes_the_old_checkpoints(tmp_path):
    _earlier_run(tmp_path)
    lines = []

    class Stop(Exception):
        pass

    task = toy_task([9.0])
    inner = task.step

    def step(m, batch):  # killed in its first epoch: nothing of the old run is left to resume
        raise Stop

    task.step = step
    with pytest.raises(Stop):
        loop.fit(task, tmp_path, TrainConfig(epochs=1), overwrite=True, log=lines.append)
    assert not any((tmp_path / n).exists() for n in ("best.pt", "last.pt", "log.csv"))
    task.step = inner
    run = loop.fit(task, tmp_path, TrainConfig(epochs=1), overwrite=True, log=lines.append)
    assert run.best == 9.0 and checkpoint.load(tmp_path / "best.pt")["epoch"] == 1


def test_resume_keeps_the_run(tmp_path):
    _earlier_run(tmp_path)
    run = loop.fit(toy_task([0.1]), tmp_path, TrainConfig(epochs=3), resume=True, log=lambda m: None)
    assert run.epochs == 3 and run.best == 0.1


def _args(command: str, tmp_path: Path) -> list[str]:
    if command == "train":
        data = tmp_path / "scenes"
        shutil.copytree(EXAMPLES / "scenes", data, ignore=shutil.ignore_patterns(".svgnet-cache"))
        return ["train", str(data), "--preset", "cpu", "--epochs", "1", "--device", "cpu"]
    if command == "pretrain":
        return ["pretrain", str(write_icons(tmp_path / "icons", n=4)), "--epochs", "1", "--device", "cpu"]
    if command == "classify":
        return ["classify", "train", str(make_glyphs(tmp_path / "glyphs", families=3)), "--epochs", "1",
                "--device", "cpu"]
    data = tmp_path / "scenes"
    shutil.copytree(EXAMPLES / "scenes", data, ignore=shutil.ignore_patterns(".svgnet-cache"))
    return ["ablate", str(data), "--val", str(data), "--rows", "history", "--preset", "cpu", "--epochs", "1"]


@pytest.mark.parametrize("command", ["train", "pretrain", "classify", "ablate"])
def test_every_training_command_refuses_then_overwrites(command, tmp_path):
    args = _args(command, tmp_path)
    run = tmp_path / "run"
    folder = run / "history" if command == "ablate" else run
    before = _earlier_run(folder)
    r = CliRunner().invoke(main, [*args, "--out", str(run)])
    assert r.exit_code == 1, r.output
    assert "Traceback" not in r.output and f"{folder}: already holds a training run" in r.output
    assert {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()} == before
    r = CliRunner().invoke(main, [*args, "--out", str(run), "--overwrite"])
    assert r.exit_code == 0, r.output
    assert checkpoint.load(folder / "best.pt")["model_kind"] != "toy"
