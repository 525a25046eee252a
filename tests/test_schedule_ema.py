"""The lr schedules (svgnet.engine.schedule) and the averaged weights (svgnet.engine.ema) in fit."""

from __future__ import annotations

import itertools
import math
import types

import pytest
import torch
from click.testing import CliRunner

from svgnet.config import ModelConfig, SvgConfig, TrainConfig, config_problems
from svgnet.engine import checkpoint, loop, schedule
from svgnet.engine.ema import Ema


def _optimizer(lr=1.0):
    return torch.optim.SGD([torch.nn.Parameter(torch.zeros(1))], lr=lr)


def _lrs(s: schedule.Schedule, n: int) -> list[float]:
    out = []
    for _ in range(n):
        s.step()
        out.append(s.get_last_lr()[0])
    return out


def test_auto_is_cosine_only_when_the_budget_ends_the_run():
    assert schedule.schedule_kind(TrainConfig(epochs=None, max_minutes=5), None) == "cosine"
    assert schedule.schedule_kind(TrainConfig(epochs=3, max_minutes=5), 3) == "step"
    assert schedule.schedule_kind(TrainConfig(), 20) == "step"
    assert schedule.schedule_kind(TrainConfig(schedule="step", max_minutes=5), None) == "step"
    assert schedule.schedule_kind(TrainConfig(schedule="cosine"), 20) == "cosine"


def test_the_step_schedule_is_the_papers_decay_per_batch():
    tc = TrainConfig(lr=1.0, lr_decay=0.5, lr_decay_every=2.5, schedule="step")
    lrs = _lrs(schedule.Schedule(_optimizer(), tc, steps_per_epoch=4, epochs=20), 25)
    # step n (after n updates) is at epoch n / 4: the decay comes at 10 and 20 steps
    assert lrs == [0.5 ** math.floor(n / 4 / 2.5) for n in range(1, 26)]


def test_the_cosine_over_epochs_goes_from_lr_to_the_floor():
    tc = TrainConfig(lr=2.0, schedule="cosine")
    lrs = _lrs(schedule.Schedule(_optimizer(2.0), tc, steps_per_epoch=5, epochs=4), 20)
    f = schedule.COSINE_FLOOR
    assert lrs == pytest.approx([2.0 * (f + (1 - f) * 0.5 * (1 + math.cos(math.pi * n / 20))) for n in range(1, 21)])
    assert lrs[-1] == pytest.approx(2.0 * f) and lrs[9] == pytest.approx(2.0 * (0.5 + f / 2))
    assert all(a > b for a, b in zip(lrs, lrs[1:]))


def test_the_cosine_over_a_budget_follows_the_clock_and_resumes_from_its_progress(monkeypatch):
    now = [100.0]
    monkeypatch.setattr(schedule, "time", types.SimpleNamespace(monotonic=lambda: now[0]))
    tc = TrainConfig(lr=1.0, epochs=None, max_minutes=10)
    s = schedule.Schedule(_optimizer(), tc, steps_per_epoch=7, epochs=None)
    s.start()
    now[0] += 300  # half the budget: whatever the number of steps
    s.step()
    assert s.progress == pytest.approx(0.5) and s.get_last_lr()[0] == pytest.approx(0.505)
    state = s.state_dict()
    now[0] += 10_000  # past the budget: the floor, not beyond
    s.step()
    assert s.progress == 1.0 and s.get_last_lr()[0] == pytest.approx(schedule.COSINE_FLOOR)

    # A resumed run (a new 10-minute budget) anneals the half left over its own budget.
    r = schedule.Schedule(_optimizer(), tc, steps_per_epoch=7, epochs=None)
    r.load_state_dict(state)
    assert r.get_last_lr()[0] == pytest.approx(0.505) and r.steps == 1
    r.start()
    now[0] += 300
    r.step()
    assert r.progress == pytest.approx(0.75)


def test_a_lambdalr_state_of_an_older_checkpoint_resumes_its_step_count():
    tc = TrainConfig(lr=1.0, lr_decay=0.5, lr_decay_every=1, schedule="step")
    s = schedule.Schedule(_optimizer(), tc, steps_per_epoch=2, epochs=10)
    s.load_state_dict({"last_epoch": 5, "base_lrs": [1.0], "_step_count": 6})
    assert s.steps == 5 and s.get_last_lr()[0] == 0.25


@pytest.mark.parametrize("kind", ["step", "cosine"])
def test_the_warmup_raises_the_lr_linearly_then_hands_over_to_the_schedule(kind):
    def run(warmup):
        tc = TrainConfig(lr=2.0, lr_decay=0.5, lr_decay_every=1, schedule=kind, warmup=warmup)
        s = schedule.Schedule(_optimizer(2.0), tc, steps_per_epoch=4, epochs=5)
        return [s.get_last_lr()[0]] + _lrs(s, 12)    # the first step's lr, then after each step

    plain, warm = run(0), run(4)
    assert warm[:4] == pytest.approx([plain[n] * (n + 1) / 4 for n in range(4)])
    assert warm[0] == pytest.approx(0.5) and warm[4:] == pytest.approx(plain[4:])


@pytest.mark.parametrize("field,value,message", [("schedule", "linear", "schedule is 'linear'"),
                                                 ("ema", 1.0, "ema is 1.0"), ("ema", -0.1, "ema is -0.1"),
                                                 ("warmup", -1, "warmup")])
def test_bad_schedule_and_ema_values_are_named(field, value, message):
    assert any(message in line for line in config_problems(TrainConfig(**{field: value})))


def test_the_average_warms_up_then_decays_and_copies_buffers():
    model = torch.nn.BatchNorm1d(1)
    with torch.no_grad():
        model.weight.fill_(0.0)
    ema = Ema(model, decay=0.9)
    for n, target in enumerate([1.0, 1.0, 1.0], 1):
        with torch.no_grad():
            model.weight.fill_(target)
            model.running_mean.fill_(float(n))
        before = float(ema.model.weight)
        ema.update(model)
        d = min(0.9, (1 + n) / (10 + n))
        assert float(ema.model.weight) == pytest.approx(d * before + (1 - d) * target)
        assert float(ema.model.running_mean) == float(n)
    assert not ema.model.weight.requires_grad and model.weight.requires_grad
    assert ema.state_dict() == {"decay": 0.9, "updates": 3}


def _task(n_steps: int = 3):
    torch.manual_seed(0)
    model = torch.nn.Linear(2, 1)
    batches = [{"x": torch.randn(8, 2), "y": torch.randn(8, 1)} for _ in range(n_steps)]
    seen = []

    def step(m, batch):
        return torch.nn.functional.mse_loss(m(batch["x"]), batch["y"]), {}

    def validate(m):
        seen.append({k: v.clone() for k, v in m.state_dict().items()})
        return {"loss": 1.0 / len(seen)}  # always improving: every epoch is best.pt

    task = loop.Task(model=model, batches=batches, step=step, validate=validate, score="loss",
                     saved=dict(model_config=ModelConfig(), data_config=SvgConfig(), model_kind="toy"))
    return task, seen


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_fit_validates_and_saves_the_average_and_last_pt_keeps_the_trained_weights(tmp_path):
    task, seen = _task()
    loop.fit(task, tmp_path, TrainConfig(epochs=2, lr=0.1, ema=0.5), log=lambda m: None)
    best, last = checkpoint.load(tmp_path / "best.pt"), checkpoint.load(tmp_path / "last.pt")
    trained = {k: v.detach() for k, v in task.model.state_dict().items()}
    assert _same(best["model"], seen[-1]) and _same(last["model"], seen[-1])  # the validated weights
    assert not _same(last["model"], trained)  # the average lags the trained weights
    assert _same(last["ema"]["raw"], trained) and last["ema"]["updates"] == 6
    assert "raw" not in best["ema"]


def test_ema_zero_validates_the_trained_weights(tmp_path):
    task, seen = _task()
    loop.fit(task, tmp_path, TrainConfig(epochs=2, lr=0.1, ema=0.0), log=lambda m: None)
    last = checkpoint.load(tmp_path / "last.pt")
    assert _same(seen[-1], task.model.state_dict()) and last["ema"] is None


def test_a_resumed_run_goes_on_from_the_trained_weights_and_the_average(tmp_path):
    """A 4-epoch run killed after epoch 2 and resumed ends where the same run in one go ends."""

    class Stop(Exception):
        pass

    tc = TrainConfig(epochs=4, lr=0.1, ema=0.5, schedule="cosine")
    whole, _ = _task()
    loop.fit(whole, tmp_path / "whole", tc, log=lambda m: None)
    killed, _ = _task()
    calls, inner = itertools.count(), killed.step

    def step(m, batch):
        if next(calls) == 6:  # the first step of epoch 3 (3 steps an epoch)
            raise Stop
        return inner(m, batch)

    killed.step = step
    with pytest.raises(Stop):
        loop.fit(killed, tmp_path / "part", tc, log=lambda m: None)
    assert checkpoint.load(tmp_path / "part" / "last.pt")["epoch"] == 2
    resumed, _ = _task()
    loop.fit(resumed, tmp_path / "part", tc, resume=True, log=lambda m: None)
    a, b = checkpoint.load(tmp_path / "whole" / "last.pt"), checkpoint.load(tmp_path / "part" / "last.pt")
    assert b["epoch"] == 4 and b["ema"]["updates"] == 12 and b["scheduler"]["steps"] == 12
    for k in a["model"]:
        assert torch.allclose(a["model"][k], b["model"][k], atol=1e-6)
        assert torch.allclose(a["ema"]["raw"][k], b["ema"]["raw"][k], atol=1e-6)
    assert not torch.allclose(a["model"]["weight"], a["ema"]["raw"]["weight"])


def test_a_damaged_raw_entry_is_one_error_line(tmp_path):
    task, _ = _task()
    loop.fit(task, tmp_path, TrainConfig(epochs=1, ema=0.5), log=lambda m: None)
    state = torch.load(tmp_path / "last.pt", weights_only=True)
    state["ema"]["raw"]["weight"][0, 0] = float("nan")
    torch.save(state, tmp_path / "bad.pt")
    with pytest.raises(checkpoint.InputError, match=r"bad.pt: damaged checkpoint: weight weight holds NaN"):
        checkpoint.load(tmp_path / "bad.pt")
    state["ema"]["raw"] = {"weight": "x"}
    torch.save(state, tmp_path / "bad2.pt")
    with pytest.raises(checkpoint.InputError, match=r"ema.raw entry 'weight' is not a tensor"):
        checkpoint.load(tmp_path / "bad2.pt")


def test_svgnet_train_passes_schedule_and_ema(tmp_path, monkeypatch):
    from cli.svgnet import main

    got = {}

    def fake_train(*args, train_config, **kw):
        got["tc"] = train_config
        return {"best": 0.0}

    monkeypatch.setattr("svgnet.trajectories.train.train", fake_train)
    result = CliRunner().invoke(main, ["train", str(tmp_path), "--out", str(tmp_path / "run"),
                                       "--schedule", "cosine", "--ema", "0.99"])
    assert result.exit_code == 0, result.output
    assert got["tc"].schedule == "cosine" and got["tc"].ema == 0.99
    result = CliRunner().invoke(main, ["train", str(tmp_path), "--out", str(tmp_path / "run"), "--ema", "1"])
    assert result.exit_code == 2 and "--ema" in result.output
