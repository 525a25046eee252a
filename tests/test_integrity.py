"""Issue 10, "nothing lost, nothing poisoned": bad input never crashes with a traceback and
never poisons data. Each case checks the exit code, one error line naming the right file,
no traceback, and that the good outputs are untouched.

Covered: non-finite numbers at every boundary (AV1 CSV, scene reader, sample reader, loss,
weights, metrics, predictions, inspect --json), damaged checkpoints, damaged cache shards,
--cache-dir on a read-only data folder and a foreign cache lock, eval's unreadable scenes,
--resume without last.pt, --modes 0, best.pt without --val, a collective --max-minutes stop
under DDP, and a training run killed at random points and resumed.
"""

from __future__ import annotations

import json
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner

from cli.svgnet import main as svgnet_main

REPO = Path(__file__).resolve().parents[1]
_CANDIDATES = (Path(__file__).parent / "fixtures" / "argoverse1",
               Path(__file__).resolve().parents[2] / "shared" / "data" / "argoverse1")


def _av1_source() -> tuple[list[Path], Path] | None:
    """A handful of AV1 sequence CSVs and the centerline maps: the repository's fixtures, else
    the shared data set."""
    for root in _CANDIDATES:
        maps = root / "derived_city_centerlines"
        csvs = sorted(root.glob("forecasting_sample/**/*.csv")) + sorted(root.glob("extra_sequences/*.csv"))
        if maps.is_dir() and len(csvs) >= 4:
            return csvs[:5], maps
    return None


SOURCE = _av1_source()
needs_av1 = pytest.mark.skipif(SOURCE is None, reason="Argoverse 1 sample data not present")
CPU = ("--preset", "cpu", "--batch-size", "5", "--device", "cpu")


def invoke(main, *args):
    r = CliRunner().invoke(main, [str(a) for a in args])
    assert "Traceback" not in r.output, r.output
    assert not isinstance(r.exception, Exception) or isinstance(r.exception, SystemExit), repr(r.exception)
    return r


def errors(output: str) -> list[str]:
    return [line for line in output.splitlines() if line.startswith("error:")]


def tree_bytes(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and ".svgnet-cache" not in p.parts}


@pytest.fixture(scope="module")
def scenes(tmp_path_factory) -> Path:
    """Good scene SVGs converted from real AV1 sequences (no cache, no report)."""
    if SOURCE is None:
        pytest.skip("Argoverse 1 sample data not present")
    from svgkit.datasets.convert import run

    csvs, maps = SOURCE
    src = tmp_path_factory.mktemp("csv")
    for c in csvs:
        shutil.copy(c, src / c.name)
    out = tmp_path_factory.mktemp("scenes")
    run(src, out, maps=maps)
    for p in out.iterdir():
        if p.suffix != ".svg":
            p.unlink()
    assert len(list(out.glob("*.svg"))) >= 4
    return out


@pytest.fixture(scope="module")
def good_run(scenes, tmp_path_factory) -> Path:
    """A tiny trained run (best.pt, last.pt), one epoch."""
    from svgnet.config import TrainConfig
    from svgnet.trajectories.train import train

    out = tmp_path_factory.mktemp("run")
    data = tmp_path_factory.mktemp("data")
    for p in scenes.glob("*.svg"):
        shutil.copy(p, data / p.name)
    train(data, out, preset="cpu", train_config=TrainConfig(epochs=1, batch_size=5), device="cpu",
          log=lambda m: None)
    return out


def copy_scenes(scenes: Path, dest: Path) -> Path:
    dest.mkdir(parents=True, exist_ok=True)
    for p in scenes.glob("*.svg"):
        shutil.copy(p, dest / p.name)
    return dest


def first_scene(folder: Path) -> Path:
    return sorted(folder.glob("*.svg"))[0]


def poison(text: str, attr: str, after: str = "", value: str = "nan") -> str:
    """Replace the first number of attribute ``attr`` (after the marker ``after``) by ``value``."""
    i = text.index(after) if after else 0
    j = text.index(f'{attr}="', i) + len(attr) + 2
    k = j
    while text[k] not in ' "':
        k += 1
    return text[:j] + value + text[k:]


# -- 1. non-finite numbers are refused where they enter ------------------------------------

@pytest.mark.parametrize("column", ["X", "Y", "TIMESTAMP"])
@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e999"])
@needs_av1
def test_av1_csv_refuses_non_finite(tmp_path, column, value):
    from svgkit.datasets.argoverse1 import COLUMNS, read_sequence
    from svgkit.errors import InputError

    lines = SOURCE[0][0].read_text().splitlines()
    parts = lines[3].split(",")
    parts[COLUMNS.index(column)] = value
    lines[3] = ",".join(parts)
    p = tmp_path / "bad.csv"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as e:
        read_sequence(p)
    msg = str(e.value)
    assert str(p) in msg and column in msg and "data row 3" in msg and "\n" not in msg


# attribute, marker it follows, value, what the message names
SCENE_POISONS = [
    ("data-city-xy", 'class="agent observed focal"', "nan", "data-city-xy"),
    ("data-city-xy", 'class="agent observed other"', "inf", "data-city-xy"),
    ("data-timestamps", 'class="agent observed focal"', "nan", "data-timestamps"),
    ("data-origin", "", "nan", "data-origin"),
    ("data-heading", "", "inf", "data-heading"),
    ("data-radius", "", "nan", "data-radius"),
    ("data-city-to-svg", "", "nan", "data-city-to-svg"),
    ("data-frame-timestamps", "", "-inf", "data-frame-timestamps"),
    ("d", 'class="map centerline"', "M1e999", "the path data"),
    # Finite, but the map's frame and the tracks' no longer agree (a hand-edited heading or origin).
    ("data-heading", "", "0.5", "data-city-to-svg ("),
    ("data-origin", "", "0.25", "is not the map of data-origin and data-heading"),
]


@needs_av1
@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # inf * 0 while mapping 1e999
@pytest.mark.parametrize("attr,after,value,named", SCENE_POISONS, ids=[f"{a}-{v}" for a, _, v, _ in SCENE_POISONS])
def test_scene_reader_refuses_non_finite_or_inconsistent(scenes, tmp_path, attr, after, value, named):
    from svgkit.scenes import scene
    from svgkit.errors import InputError

    good = first_scene(scenes)
    text = good.read_text()
    if attr == "d":
        i = text.index(after)
        j = text.index(' d="M', i) + 4
        k = text.index(" ", j)
        bad_text = text[:j] + value + text[k:]
    else:
        bad_text = poison(text, attr, after, value)
    bad = tmp_path / "poisoned.svg"
    bad.write_text(bad_text)
    with pytest.raises(InputError) as e:
        scene.read(bad, future=True)
    msg = str(e.value)
    assert msg.startswith(str(bad)) and named in msg and "\n" not in msg
    # The CLI: one line for the bad file, strict JSON for the good one, exit 1.
    from cli.svgkit import main as svgkit_main

    shutil.copy(good, tmp_path / good.name)
    r = invoke(svgkit_main, "inspect", tmp_path, "--json")
    assert r.exit_code == 1
    assert errors(r.output) == [f"error: {msg}"]
    rows = [json.loads(line, parse_constant=lambda c: pytest.fail(f"bare {c} in JSON"))
            for line in r.output.splitlines() if line.startswith("{")]
    assert [row["scene_id"] for row in rows] == [good.stem]


@needs_av1
def test_sample_reader_refuses_absurd_coordinates(scenes, tmp_path):
    from svgnet.config import DataConfig
    from svgnet.trajectories.scenes import read_sample
    from svgkit.errors import InputError

    good = first_scene(scenes)
    bad = tmp_path / "far.svg"
    # A finite but absurd position of another agent (1e30 m): its square overflows float32.
    bad.write_text(poison(good.read_text(), "data-city-xy", 'class="agent observed other"', "1e30"))
    with pytest.raises(InputError) as e:
        read_sample(bad, DataConfig())
    assert str(bad) in str(e.value) and "agents" in str(e.value)


def test_a_nan_prediction_is_a_miss():
    from svgnet.trajectories.metrics import MetricSum, miss_rate

    assert miss_rate(torch.tensor([float("nan"), 1.0, 3.0])).tolist() == [1.0, 0.0, 1.0]
    acc = MetricSum()
    acc.update(torch.full((1, 1, 30, 2), float("nan")), {"future": torch.zeros(1, 30, 2)})
    assert acc.compute()["MR"] == 1.0


@needs_av1
def test_one_nan_scene_among_good_ones(scenes, good_run, tmp_path):
    """cache, train, eval and predict each name the NaN scene, go on with the others, and
    nothing downstream holds a NaN."""
    data = copy_scenes(scenes, tmp_path / "data")
    bad = data / "nan-scene.svg"
    bad.write_text(poison(first_scene(scenes).read_text(), "data-city-xy", 'class="agent observed focal"'))
    n_good = len(list(scenes.glob("*.svg")))

    r = invoke(svgnet_main, "cache", data, "--workers", 1)
    assert r.exit_code == 1 and len(errors(r.output)) == 1 and "nan-scene.svg" in errors(r.output)[0]
    assert f"{n_good} cached" in r.output

    run = tmp_path / "run"
    r = invoke(svgnet_main, "train", data, "--out", run, *CPU, "--epochs", 2)
    assert r.exit_code == 0, r.output
    assert any("nan-scene.svg" in line and line.startswith("warning:") for line in r.output.splitlines())
    from svgnet.engine import checkpoint

    for name in ("best.pt", "last.pt"):
        state = checkpoint.load(run / name)  # refuses non-finite weights
        assert math.isfinite(state["extra"]["best"])
    assert json.loads(r.output.splitlines()[-1])["score"] == "train_loss"

    r = invoke(svgnet_main, "eval", data, "--checkpoint", run / "best.pt", "--baseline", "cv", "--json")
    assert r.exit_code == 1, r.output
    rows = [json.loads(line) for line in r.output.splitlines() if line.startswith("{")]
    assert all(row["failed"] == 1 and row["scenes"] == n_good and math.isfinite(row["FDE"]) for row in rows)
    assert errors(r.output)[0].startswith(f"error: {bad}:") and "1 scene(s) could not be read" in errors(r.output)[1]

    pred = tmp_path / "pred"
    before = bad.read_bytes()
    r = invoke(svgnet_main, "predict", data, "--checkpoint", good_run / "best.pt", "--out", pred)
    assert r.exit_code == 1 and f"{n_good} predicted, 1 failed" in r.output
    assert "nan" not in "".join(p.read_text() for p in pred.glob("*.svg")).replace("nan-scene", "")
    assert bad.read_bytes() == before


@needs_av1
def test_non_finite_loss_stops_training_and_keeps_good_checkpoints(scenes, tmp_path, monkeypatch):
    from svgnet.engine import checkpoint
    from svgnet.trajectories import train as train_mod
    from svgnet.config import TrainConfig

    data = copy_scenes(scenes, tmp_path / "data")
    run = tmp_path / "run"
    train_mod.train(data, run, preset="cpu", train_config=TrainConfig(epochs=1, batch_size=5), device="cpu",
                    log=lambda m: None)
    saved = {n: (run / n).read_bytes() for n in ("best.pt", "last.pt")}
    real = train_mod.loss_fn

    def nan_loss(pred, batch):
        loss, parts = real(pred, batch)
        return loss * float("nan"), parts

    monkeypatch.setattr(train_mod, "loss_fn", nan_loss)
    r = invoke(svgnet_main, "train", data, "--out", run, *CPU, "--epochs", 3, "--resume")
    assert r.exit_code == 1
    (line,) = errors(r.output)
    assert str(run) in line and "epoch 2, step 1" in line and "loss is nan" in line
    assert {n: (run / n).read_bytes() for n in saved} == saved
    assert checkpoint.load(run / "last.pt")["epoch"] == 1


@needs_av1
def test_predict_never_writes_a_nan_prediction(scenes, good_run, tmp_path):
    from svgnet.trajectories.predict import predict_file
    from svgnet.trajectories.train import load_model
    from svgkit.errors import InputError

    model, state = load_model(good_run / "best.pt")
    real_forward = model.forward

    def nan_forward(batch):
        pred = real_forward(batch)
        pred.traj.fill_(float("nan"))
        return pred

    model.forward = nan_forward
    src = copy_scenes(scenes, tmp_path / "in")
    before = tree_bytes(src)
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(InputError, match="NaN or infinite positions"):
        predict_file(first_scene(src), model, state, torch.device("cpu"), out)
    assert not list(out.iterdir()) and tree_bytes(src) == before


# -- 2. damaged checkpoints -----------------------------------------------------------------

def _mutate(state: dict, what: str) -> dict:
    s = dict(state)
    if what == "no-model-kind":
        del s["model_kind"]
    elif what == "model-kind-int":
        s["model_kind"] = 3
    elif what == "no-model":
        del s["model"]
    elif what == "model-is-list":
        s["model"] = [1, 2]
    elif what == "config-none":
        s["model_config"] = None
    elif what == "width-string":
        s["model_config"] = {**s["model_config"], "d_m": "64"}
    elif what == "width-negative":
        s["model_config"] = {**s["model_config"], "d_m": -4}
    elif what == "width-absurd":
        s["model_config"] = {**s["model_config"], "d_m": 2**20}
    elif what == "width-misfit":  # allowed, but not the weights' width: refused before allocating
        s["model_config"] = {**s["model_config"], "d_m": 8192, "d_f": 16384}
    elif what == "paths-absurd":
        s["data_config"] = {**s["data_config"], "max_paths": 4096, "max_commands": 1024}
    elif what == "unknown-field":
        s["model_config"] = {**s["model_config"], "bogus": 1}
    elif what == "nan-weight":
        m = dict(s["model"])
        k = next(k for k, v in m.items() if v.is_floating_point())
        m[k] = m[k].clone()
        m[k].view(-1)[0] = float("nan")
        s["model"] = m
    elif what == "inf-weight-bits":  # flipped exponent bits: 0x7f800000 is +inf
        m = dict(s["model"])
        k = [k for k, v in m.items() if v.is_floating_point()][-1]
        m[k] = m[k].clone()
        m[k].view(-1)[:1].view(torch.int32)[0] = 0x7F800000
        s["model"] = m
    elif what == "t-obs-disagree":
        s["model_config"] = {**s["model_config"], "t_obs": 50}
    else:
        raise AssertionError(what)
    return s


CKPT_CASES = [
    ("zero-bytes", "empty (0 bytes)"),
    ("garbage", "not a readable checkpoint"),
    ("truncated", "not a readable checkpoint"),
    ("no-model-kind", "no 'model_kind' entry"),
    ("model-kind-int", "'model_kind' is int"),
    ("no-model", "not an svgnet checkpoint"),
    ("model-is-list", "'model' is list"),
    ("config-none", "'model_config' is NoneType"),
    ("width-string", "ModelConfig.d_m is '64' (str), expected int"),
    ("width-negative", "ModelConfig.d_m is -4"),
    ("width-absurd", "ModelConfig.d_m is 1048576"),
    ("width-misfit", "weights do not fit its model config"),
    ("paths-absurd", "MiB"),
    ("unknown-field", "unknown ModelConfig fields ['bogus']"),
    ("nan-weight", "holds NaN or infinite values"),
    ("inf-weight-bits", "holds NaN or infinite values"),
    ("t-obs-disagree", "model and data configs disagree"),
]


@needs_av1
@pytest.mark.parametrize("what,expect", CKPT_CASES, ids=[c[0] for c in CKPT_CASES])
def test_damaged_checkpoint_is_one_line(scenes, good_run, tmp_path, what, expect):
    good = (good_run / "best.pt").read_bytes()
    bad = tmp_path / f"{what}.pt"
    if what == "zero-bytes":
        bad.write_bytes(b"")
    elif what == "garbage":
        bad.write_bytes(os.urandom(4096))
    elif what == "truncated":
        bad.write_bytes(good[: len(good) // 2])
    else:
        state = torch.load(good_run / "best.pt", weights_only=True)
        torch.save(_mutate(state, what), bad)
    t0 = time.monotonic()
    for cmd in (("eval", scenes, "--checkpoint", bad), ("predict", first_scene(scenes), "--checkpoint", bad,
                                                         "--out", tmp_path / "pred")):
        r = invoke(svgnet_main, *cmd)
        assert r.exit_code == 1, r.output
        (line,) = errors(r.output)
        assert line.startswith(f"error: {bad}:") and expect in line, line
    assert time.monotonic() - t0 < 20  # nothing large was allocated
    assert (good_run / "best.pt").read_bytes() == good


@needs_av1
def test_resume_from_a_damaged_last_checkpoint_is_one_line(scenes, good_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(good_run, run)
    (run / "last.pt").write_bytes((run / "last.pt").read_bytes()[:1000])
    best = (run / "best.pt").read_bytes()
    r = invoke(svgnet_main, "train", scenes, "--out", run, *CPU, "--epochs", 2, "--resume")
    assert r.exit_code == 1 and errors(r.output)[0].startswith(f"error: {run / 'last.pt'}:")
    assert (run / "best.pt").read_bytes() == best


# -- 3. damaged cache shards heal ------------------------------------------------------------

def _shard_dir(index) -> Path:
    return index.folder / index.shards[0]


def _damage(field_file: Path, how: str) -> None:
    raw = field_file.read_bytes()
    if how == "truncated":
        field_file.write_bytes(raw[: len(raw) // 2])
    elif how == "missing":
        field_file.unlink()
    elif how == "garbage-header":
        field_file.write_bytes(b"\x00" * 16 + raw[16:])
    elif how == "empty":
        field_file.write_bytes(b"")
    elif how == "nan-data":  # a flipped bit inside the data: only --verify reads that far
        a = np.load(field_file, mmap_mode="r+")
        a.reshape(-1)[:8] = np.nan
        a.flush()
        del a


@needs_av1
@pytest.mark.parametrize("how", ["truncated", "missing", "garbage-header", "empty", "nan-data"])
def test_damaged_cache_shard_is_rebuilt(scenes, tmp_path, how):
    from svgnet.cache import build_cache
    from svgnet.trajectories.scenes import SCENES
    from svgnet.config import DataConfig

    data = copy_scenes(scenes, tmp_path / "data")
    cfg = DataConfig()
    first = build_cache(data, SCENES, cfg)
    want = {k: np.array(v) for k, v in first.open()[0].items()}
    _damage(_shard_dir(first) / "path_args.npy", how)
    verify = how == "nan-data"
    r = invoke(svgnet_main, "cache", data, "--workers", 1, *(["--verify"] if verify else []))
    assert r.exit_code == 0, r.output
    warnings = [line for line in r.output.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1 and "damaged cache shard" in warnings[0] and "path_args.npy" in warnings[0]
    assert "rebuilt 1 damaged shard" in r.output
    again = build_cache(data, SCENES, cfg, verify=True)
    assert again.repairs == [] and again.parsed_files == [] and len(again) == len(first)
    got = again.open()[0]
    for i, f in enumerate(first.files):
        s0, r0 = first.locate(i)
        s1, r1 = again.locate(again.files.index(f))
        for k in want:
            np.testing.assert_array_equal(want[k][r0], got[k][r1])


# -- 4. --cache-dir and the cache lock -------------------------------------------------------

@needs_av1
def test_read_only_data_folder_with_cache_dir(scenes, good_run, tmp_path, monkeypatch):
    data = copy_scenes(scenes, tmp_path / "readonly")
    before = tree_bytes(data)
    real_mkdir = Path.mkdir

    def mkdir(self, *a, **kw):  # a read-only folder, also for root (who ignores the mode bits)
        if str(self).startswith(str(data)):
            raise PermissionError(13, "Permission denied", str(self))
        return real_mkdir(self, *a, **kw)

    monkeypatch.setattr(Path, "mkdir", mkdir)
    os.chmod(data, 0o555)
    try:
        for cmd in (("cache", data), ("train", data, "--out", tmp_path / "r0", *CPU, "--epochs", 1),
                    ("eval", data, "--baseline", "cv")):
            r = invoke(svgnet_main, *cmd)
            assert r.exit_code == 1 and "--cache-dir" in errors(r.output)[0] and str(data) in errors(r.output)[0]
        cache = tmp_path / "cache"
        r = invoke(svgnet_main, "cache", data, "--cache-dir", cache, "--workers", 1)
        assert r.exit_code == 0, r.output
        r = invoke(svgnet_main, "train", data, "--out", tmp_path / "r1", *CPU, "--epochs", 1, "--cache-dir", cache)
        assert r.exit_code == 0, r.output
        r = invoke(svgnet_main, "eval", data, "--checkpoint", good_run / "best.pt", "--cache-dir", cache, "--json")
        assert r.exit_code == 0 and json.loads(r.output.splitlines()[0])["failed"] == 0, r.output
    finally:
        os.chmod(data, 0o755)
    assert tree_bytes(data) == before and not (data / ".svgnet-cache").exists()
    assert list(cache.iterdir())


@needs_av1
@pytest.mark.parametrize("case", ["foreign-read-only", "unopenable", "lock-is-folder", "folder-unwritable"])
def test_cache_lock_and_folder_errors(scenes, tmp_path, monkeypatch, case):
    import svgnet.cache as svgcache
    from svgnet.config import DataConfig

    data = copy_scenes(scenes, tmp_path / "data")
    folder = svgcache.cache_folder(svgcache.sample_files(data), DataConfig())
    folder.mkdir(parents=True)
    (folder / ".lock").touch()  # another user's build made it
    real_open = open

    def fake_open(path, mode="r", *a, **kw):
        if str(path).endswith(".lock") and (mode == "a" or case == "unopenable"):
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, mode, *a, **kw)

    if case in ("foreign-read-only", "unopenable"):
        monkeypatch.setattr(svgcache, "open", fake_open, raising=False)
    elif case == "lock-is-folder":
        (folder / ".lock").unlink()
        (folder / ".lock").mkdir()
    else:
        def no_mkdtemp(*a, **kw):
            raise PermissionError(13, "Permission denied", str(folder))

        monkeypatch.setattr(svgcache.tempfile, "mkdtemp", no_mkdtemp)
    r = invoke(svgnet_main, "cache", data, "--workers", 1)
    if case == "foreign-read-only":  # flock works on a read-only descriptor: nothing to report
        assert r.exit_code == 0, r.output
        return
    assert r.exit_code == 1
    (line,) = errors(r.output)
    assert str(folder) in line and "--cache-dir" in line


# -- 5. eval's unreadable scenes, --resume without last.pt, bad numbers ---------------------

@needs_av1
@pytest.mark.parametrize("args", [("--modes", "0"), ("--modes", "-1"), ("--epochs", "0"), ("--batch-size", "0"),
                                  ("--lr", "0"), ("--lr", "nan"), ("--max-minutes", "0")])
def test_train_refuses_bad_numbers(scenes, tmp_path, args):
    r = invoke(svgnet_main, "train", scenes, "--out", tmp_path / "run", "--preset", "cpu", *args)
    if args[1] == "nan":  # click's ranges let NaN through; the config check does not
        assert r.exit_code == 1 and errors(r.output) == ["error: svgnet train: TrainConfig.lr is nan, "
                                                         "expected a finite number"]
    else:
        assert r.exit_code == 2 and args[0] in r.output
    assert not (tmp_path / "run").exists()


def test_train_library_refuses_zero_modes(tmp_path):
    from svgnet.trajectories.train import train
    from svgkit.errors import InputError

    with pytest.raises(InputError, match="ModelConfig.modes is 0"):
        train(tmp_path, tmp_path / "run", model_overrides={"modes": 0})


@needs_av1
def test_resume_without_last_checkpoint_says_so(scenes, tmp_path):
    run = tmp_path / "run"
    r = invoke(svgnet_main, "train", scenes, "--out", run, *CPU, "--epochs", 1, "--resume")
    assert r.exit_code == 0, r.output
    assert f"no {run / 'last.pt'} yet (nothing to resume): starting at epoch 1" in r.output
    assert "epoch 1 " in r.output and (run / "last.pt").exists()


@needs_av1
def test_eval_of_an_all_broken_folder(tmp_path):
    data = tmp_path / "broken"
    data.mkdir()
    (data / "a.svg").write_text("<svg")
    r = invoke(svgnet_main, "eval", data, "--baseline", "cv")
    assert r.exit_code == 1 and "no usable scenes" in r.output and "a.svg" in r.output


# -- 6. training: best.pt without --val, DDP stop ---------------------------------------------

@needs_av1
def test_best_without_val_is_the_lowest_training_loss(scenes, tmp_path):
    import csv

    from svgnet.engine import checkpoint
    from svgnet.config import TrainConfig
    from svgnet.trajectories.train import train

    run = tmp_path / "run"
    result = train(scenes, run, preset="cpu", device="cpu", log=lambda m: None,
                   train_config=TrainConfig(epochs=4, batch_size=2, lr=3e-3))
    losses = [float(row["train_loss"]) for row in csv.DictReader((run / "log.csv").open())]
    best = checkpoint.load(run / "best.pt")
    assert result["score"] == "train_loss" and result["best"] == pytest.approx(min(losses), rel=1e-6)
    assert best["epoch"] == 1 + losses.index(min(losses))
    assert len(set(losses)) > 1  # the loss moved, so the check means something


@needs_av1
def test_ddp_ranks_stop_together_on_a_skewed_clock(scenes, tmp_path):
    """Rank 1's clock runs far ahead: it alone is past --max-minutes after its first step. Each
    rank deciding alone would leave rank 0 waiting in an all-reduce for ever; the collective
    decision stops both at the same step."""
    run = tmp_path / "ddp"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(REPO)}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2",
           str(REPO / "tests" / "ddp_skewed_clock.py"), "train", str(scenes), "--out", str(run), "--preset", "cpu",
           "--epochs", "50", "--batch-size", "1", "--device", "cpu", "--max-minutes", "30"]
    res = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "stopped after 30.0 minutes" in res.stderr and "epoch 1 " in res.stderr
    from svgnet.engine import checkpoint

    assert checkpoint.load(run / "last.pt")["epoch"] == 1


# -- fault injection: kill at random points, resume --------------------------------------------

def _best_score(run: Path) -> float | None:
    from svgnet.engine import checkpoint

    if not (run / "best.pt").exists():
        return None
    x = checkpoint.load(run / "best.pt")["extra"]
    return x.get("score_value", x["best"])


@needs_av1
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_killed_training_resumes_and_never_loses_its_best(scenes, tmp_path, seed):
    from svgnet.engine import checkpoint

    rng = random.Random(seed)
    run = tmp_path / "run"
    epochs = 6
    cmd = [sys.executable, "-m", "cli.svgnet", "train", str(scenes), "--val", str(scenes), "--out", str(run),
           "--preset", "cpu", "--epochs", str(epochs), "--batch-size", "1", "--lr", "1e-3", "--device", "cpu",
           "--resume"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    best_before, kills = None, []
    for attempt in range(5):  # four runs killed at random points, then one left to finish
        log = tmp_path / f"attempt-{attempt}.log"
        with log.open("w") as fh:  # a file, not a pipe: a full pipe would stall the run
            proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=fh, stderr=subprocess.STDOUT)
        if attempt < 4:
            # The first kill lands anywhere up to the first checkpoint (often before it; at it
            # on a machine fast enough to finish the whole run inside the window, which then
            # killed nothing); the others a random moment after the run saved a new epoch
            # (mid-epoch, mid-save).
            stamp = (run / "last.pt").stat().st_mtime_ns if (run / "last.pt").exists() else None
            t_end = time.monotonic() + (rng.uniform(0.5, 3.0) if attempt == 0 else 120)
            while proc.poll() is None and time.monotonic() < t_end:
                now = (run / "last.pt").stat().st_mtime_ns if (run / "last.pt").exists() else None
                if now != stamp:
                    if attempt > 0:
                        time.sleep(rng.uniform(0.0, 0.6))
                    break
                time.sleep(0.02)
            if proc.poll() is None:
                os.kill(proc.pid, signal.SIGKILL)
                kills.append(None)
        proc.wait(timeout=300)
        err = log.read_text()
        if kills and kills[-1] is None:
            kills[-1] = checkpoint.load(run / "last.pt")["epoch"] if (run / "last.pt").exists() else 0
        assert "Traceback" not in err, err[-3000:]
        for p in run.glob("*.pt") if run.exists() else []:
            checkpoint.load(p)  # complete and loadable whenever the run dies
        best = _best_score(run)
        if best_before is not None:
            assert best is not None and best <= best_before, (best, best_before)
        best_before = best
        if proc.returncode == 0:
            break
    else:
        pytest.fail(f"the run never finished (killed after epochs {kills})")
    assert kills and max(kills) > 0, kills  # killed at least once after a checkpoint was written
    last = checkpoint.load(run / "last.pt")
    assert last["epoch"] == epochs and _best_score(run) <= last["extra"]["best"]


@needs_av1
def test_resume_reads_the_score_of_a_newer_best_checkpoint(scenes, good_run, tmp_path):
    """A run killed between saving best.pt and last.pt: best.pt holds a better score than
    last.pt knows. The resumed run must not replace it with a worse epoch."""
    run = tmp_path / "run"
    shutil.copytree(good_run, run)
    state = torch.load(run / "best.pt", weights_only=True)
    state["extra"] = {**state["extra"], "best": 1e-3, "score_value": 1e-3}
    torch.save(state, run / "best.pt")
    best = (run / "best.pt").read_bytes()
    r = invoke(svgnet_main, "train", scenes, "--out", run, *CPU, "--epochs", 3, "--resume")
    assert r.exit_code == 0 and "resumed" in r.output, r.output
    assert (run / "best.pt").read_bytes() == best


@pytest.mark.parametrize("loss", [float("nan"), float("inf"), 1.0])
def test_check_epoch_refuses_a_diverged_epoch(tmp_path, loss):
    """The guard pretraining and classification run before saving an epoch."""
    from svgnet.engine.loop import TrainingError, check_epoch

    net = torch.nn.Linear(2, 2)
    if loss == 1.0:
        check_epoch(net, loss, tmp_path, 0)
        with torch.no_grad():
            net.weight[0, 0] = float("nan")
        with pytest.raises(TrainingError, match="weight weight became NaN"):
            check_epoch(net, loss, tmp_path, 0)
    else:
        with pytest.raises(TrainingError, match=f"epoch 1: the training loss \\({loss}\\)"):
            check_epoch(net, loss, tmp_path, 0)


@needs_av1
def test_eval_reports_unreadable_training_scenes_of_the_nn_baseline(scenes, tmp_path):
    train_data = copy_scenes(scenes, tmp_path / "train")
    (train_data / "broken.svg").write_text("<svg")
    r = invoke(svgnet_main, "eval", scenes, "--baseline", "nn", "--train", train_data, "--json")
    assert r.exit_code == 1
    row = json.loads(r.output.splitlines()[0])
    assert row["failed"] == 0 and math.isfinite(row["FDE"])
    assert errors(r.output)[0].startswith(f"error: {train_data / 'broken.svg'}:")
