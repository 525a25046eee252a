"""svgnet end to end on real scenes: cache, train (also DDP with 2 gloo processes), eval, predict."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from cli.svgnet import main
from conftest import AV1

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    from svgkit.datasets.convert import run

    out = tmp_path_factory.mktemp("scenes")
    run(AV1 / "forecasting_sample" / "data", out, maps=AV1 / "derived_city_centerlines")
    return out


def invoke(*args):
    r = CliRunner().invoke(main, [str(a) for a in args])
    assert "Traceback" not in r.output, r.output
    return r


def test_cache_train_eval_predict(scenes, tmp_path):
    r = invoke("cache", scenes, "--workers", 1)
    assert r.exit_code == 0, r.output
    run = tmp_path / "run"
    r = invoke("train", scenes, "--val", scenes, "--out", run, "--preset", "cpu", "--epochs", 2, "--batch-size", 4)
    assert r.exit_code == 0, r.output
    assert (run / "best.pt").exists() and (run / "last.pt").exists()
    assert len((run / "log.csv").read_text().splitlines()) == 3  # header + 2 epochs
    r = invoke("train", scenes, "--out", run, "--preset", "cpu", "--epochs", 3, "--batch-size", 4, "--resume")
    assert r.exit_code == 0 and "resumed" in r.output, r.output
    r = invoke("eval", scenes, "--checkpoint", run / "best.pt", "--baseline", "cv", "--json")
    rows = [json.loads(line) for line in r.output.splitlines()]
    assert {"ADE", "FDE", "MR"} <= set(rows[0]) and rows[1]["model"] == "constant velocity"
    pred = tmp_path / "pred"
    r = invoke("predict", scenes, "--checkpoint", run / "best.pt", "--out", pred, "--png")
    assert r.exit_code == 0, r.output
    out = [json.loads(line) for line in r.output.splitlines() if line.startswith("{")]
    assert len(out) == 5 and len(out[0]["modes"][0]["xy"]) == 30
    from svgkit.scenes import scene

    s = scene.read(pred / "2645.svg", future=True)
    assert s.predictions is not None and s.predictions.xy.shape == (1, 30, 2)
    assert any(m.attention is not None for m in s.map)
    assert (pred / "2645.png").read_bytes()[:4] == b"\x89PNG"


def test_multi_mode_training_and_metrics(scenes, tmp_path):
    run = tmp_path / "k6"
    r = invoke("train", scenes, "--out", run, "--preset", "cpu", "--epochs", 1, "--batch-size", 5, "--modes", 6,
               "--val", scenes)
    assert r.exit_code == 0, r.output
    row = json.loads(invoke("eval", scenes, "--checkpoint", run / "best.pt", "--json").output.splitlines()[0])
    assert {"minADE", "minFDE", "MR", "brier-minFDE"} <= set(row)


def test_bad_inputs_are_clear_errors(scenes, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    r = invoke("train", empty, "--out", tmp_path / "r", "--preset", "cpu")
    assert r.exit_code == 1 and "empty: no scene files" in r.output
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    r = invoke("eval", scenes, "--checkpoint", bad)
    assert r.exit_code == 1 and "bad.pt" in r.output
    mixed = tmp_path / "mixed"
    shutil.copytree(scenes, mixed, ignore=shutil.ignore_patterns(".svgnet-cache", "*.json"))
    (mixed / "broken.svg").write_text("<svg")
    run = tmp_path / "run"
    invoke("train", scenes, "--out", run, "--preset", "cpu", "--epochs", 1, "--batch-size", 5)
    r = invoke("predict", mixed, "--checkpoint", run / "best.pt")
    assert r.exit_code == 1 and "broken.svg" in r.output and "5 predicted, 1 failed" in r.output


def test_ddp_two_cpu_processes_with_gloo(scenes, tmp_path):
    run = tmp_path / "ddp"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2", "-m", "cli.svgnet",
           "train", str(scenes), "--out", str(run), "--preset", "cpu", "--epochs", "1", "--batch-size", "2",
           "--device", "cpu"]
    res = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    assert (run / "best.pt").exists()


def test_ablate_writes_a_table(scenes, tmp_path):
    out = tmp_path / "abl"
    r = invoke("ablate", scenes, "--val", scenes, "--out", out, "--rows", "history,history+scene+agents",
               "--epochs", 1, "--batch-size", 5)
    assert r.exit_code == 0, r.output
    table = (out / "ablation.md").read_text()
    assert "| history |" in table and "| history+scene+agents |" in table and "FDE" in table
    r = invoke("ablate", scenes, "--val", scenes, "--out", out, "--rows", "bogus")
    assert r.exit_code == 1 and "unknown ablation rows" in r.output


def test_ablate_rows_predict_what_train_predicts(scenes, tmp_path):
    """Each row is the model `svgnet train` trains with the same options: Bézier futures by
    default (the rows were points models while train's default was Bézier), --future for both."""
    from svgnet.engine import checkpoint

    for args, future, segments in (((), "bezier", 2), (("--future", "points"), "points", 2),
                                   (("--future-segments", 3), "bezier", 3)):
        out = tmp_path / "-".join(map(str, args or ("default",)))
        r = invoke("ablate", scenes, "--val", scenes, "--out", out, "--rows", "history", "--epochs", 1,
                   "--batch-size", 5, *args)
        assert r.exit_code == 0, r.output
        mc = checkpoint.load(out / "history" / "best.pt")["model_config"]
        assert (mc.future, mc.future_segments, mc.inputs) == (future, segments, "history")


def test_bundled_model_predicts_the_bundled_scenes(tmp_path):
    """The README's first command: the default checkpoint on examples/scenes."""
    from svgkit.scenes import scene

    r = invoke("predict", REPO / "examples" / "scenes", "--out", tmp_path, "--png")
    assert r.exit_code == 0, r.output
    outs = sorted(tmp_path.glob("*.svg"))
    assert len(outs) == 4 and all(p.with_suffix(".png").exists() for p in outs)
    # A trained model: the prediction ends near the ground truth for most example scenes.
    import numpy as np

    errs = []
    for p in outs:
        s = scene.read(p, future=True)
        errs.append(float(np.hypot(*(s.predictions.xy[0, -1] - s.focal.xy[-1]))))
    assert sorted(errs)[2] < 5.0, errs  # three of the four within 5 m at 3 s
