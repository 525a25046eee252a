"""Test-time mirror averaging (svgnet.trajectories.tta, ``svgnet eval|predict --tta``)."""

from __future__ import annotations

import itertools
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner

import svgkit
from cli.svgnet import main
from svgnet.config import DataConfig, TrainConfig
from svgnet.engine.loop import collate
from svgnet.model.svgnet import Prediction
from svgnet.trajectories.baselines import ConstantVelocity
from svgnet.trajectories.evaluate import evaluate
from svgnet.trajectories.scenes import load_sample
from svgnet.trajectories.train import train
from svgnet.trajectories.tta import MirrorAveraged, average, match_modes, with_tta

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "examples" / "scenes"


def flip(t: torch.Tensor) -> torch.Tensor:
    return torch.stack([t[..., 0], -t[..., 1]], dim=-1)


def batch_of(files, cfg: DataConfig) -> dict[str, torch.Tensor]:
    return dict(collate([{k: torch.from_numpy(v) for k, v in load_sample(p, cfg).items()} for p in files]))


class TowardTheAgents(torch.nn.Module):
    """A predictor that commutes with the mirror: K = 2 futures from the origin toward the
    first agent's and the second agent's last positions (linear in the points), with logits
    from their x alone (the same for a scene and its mirror image)."""

    def forward(self, batch):
        ends = batch["agents"][:, :2, -1]                                     # [B, 2, 2]
        steps = torch.linspace(1 / 30, 1, 30)[None, None, :, None]           # [1, 1, H, 1]
        return Prediction(ends[:, :, None] * steps, ends[..., 0] / 10)


def test_a_predictor_that_commutes_with_the_mirror_is_unchanged():
    """Averaging a predictor with its own mirror image changes nothing: the mirror, its
    undoing and the mode matching agree."""
    b = batch_of(sorted(SCENES.glob("*.svg")), DataConfig())
    model = TowardTheAgents()
    plain, averaged = model(b), MirrorAveraged(model)(b)
    torch.testing.assert_close(averaged.traj, plain.traj, atol=1e-5, rtol=0)
    torch.testing.assert_close(averaged.probs, plain.probs, atol=1e-6, rtol=0)
    assert float(plain.traj[..., 1].abs().max()) > 1  # the test would see a wrong sign
    cv = ConstantVelocity(30)  # K = 1, no logits
    torch.testing.assert_close(MirrorAveraged(cv)(b).traj, cv(b).traj, atol=1e-6, rtol=0)


def test_the_mirrored_modes_are_matched_before_averaging():
    torch.manual_seed(0)
    traj = torch.randn(2, 4, 30, 2) * 5                                       # [B, K, H, 2]
    probs = torch.tensor([[0.1, 0.2, 0.3, 0.4], [0.4, 0.3, 0.2, 0.1]])
    bezier = torch.randn(2, 4, 7, 2)
    order = torch.tensor([[2, 0, 3, 1], [1, 3, 0, 2]])                       # the mirrored pass's mode order
    rows = torch.arange(2)[:, None]
    plain = Prediction(traj, probs.log(), torch.rand(2, 5), 2, 2, bezier)
    mirrored = Prediction(flip(traj[rows, order]) + 0.5 * torch.tensor([1.0, -1.0]), probs[rows, order].log(),
                          torch.rand(2, 5), 2, 2, flip(bezier[rows, order]))
    out = average(plain, mirrored)
    torch.testing.assert_close(out.traj, traj + 0.25)                         # each mode with its own twin
    torch.testing.assert_close(out.probs, probs)
    torch.testing.assert_close(out.bezier, bezier)
    assert torch.equal(out.attention, plain.attention)


def test_match_modes_is_the_least_total_distance_assignment():
    gen = torch.Generator().manual_seed(1)
    a, b = torch.randn(64, 5, 6, 2, generator=gen), torch.randn(64, 5, 6, 2, generator=gen)
    pick = match_modes(a, b)
    cost = (a[:, :, None] - b[:, None]).norm(dim=-1).mean(-1)                 # [B, K, K]
    for i in range(len(a)):
        best = min(itertools.permutations(range(5)), key=lambda p: float(cost[i, range(5), list(p)].sum()))
        assert float(cost[i, range(5), pick[i]].sum()) == pytest.approx(float(cost[i, range(5), list(best)].sum()))
        assert sorted(pick[i].tolist()) == list(range(5))


def test_with_tta_follows_the_training_and_refuses_a_model_never_mirrored():
    cv = ConstantVelocity(30)
    mirrored, plain, old = {"extra": {"mirror": 0.5}}, {"extra": {"mirror": 0.0}}, {"extra": {}}
    assert isinstance(with_tta(cv, mirrored, "auto", "m.pt"), MirrorAveraged)
    assert with_tta(cv, mirrored, "off", "m.pt") is cv
    assert with_tta(cv, plain, "auto", "m.pt") is cv and with_tta(cv, old, "auto", "m.pt") is cv
    with pytest.raises(svgkit.InputError, match="p.pt: --tta mirror needs a model trained on mirrored scenes"):
        with_tta(cv, plain, "mirror", "p.pt")
    with pytest.raises(svgkit.InputError, match="unknown --tta"):
        with_tta(cv, mirrored, "sideways", "m.pt")


@pytest.fixture(scope="module")
def mirrored_run(tmp_path_factory):
    """A one-epoch K = 2 run trained with --mirror 0.5 on the example scenes, validated on them."""
    root = tmp_path_factory.mktemp("tta")
    scenes = root / "scenes"
    shutil.copytree(SCENES, scenes, ignore=shutil.ignore_patterns(".svgnet-cache"))
    result = train(scenes, root / "run", val=scenes, preset="cpu", mirror=0.5,
                   model_overrides={"modes": 2}, train_config=TrainConfig(epochs=1, batch_size=4),
                   device="cpu", log=lambda m: None)
    return scenes, root / "run" / "best.pt", result


def test_a_mirrored_run_is_validated_and_evaluated_mirror_averaged(mirrored_run):
    scenes, ckpt, result = mirrored_run
    auto = evaluate(scenes, checkpoint_path=ckpt)
    off = evaluate(scenes, checkpoint_path=ckpt, tta="off")
    assert auto["model"].endswith(", mirror-averaged") and not off["model"].endswith("mirror-averaged")
    assert auto["minFDE"] == pytest.approx(result["best"], abs=1e-5)          # what picked best.pt
    assert auto["minFDE"] != pytest.approx(off["minFDE"], abs=1e-6)


def test_the_cli_evaluates_and_predicts_with_tta(mirrored_run, tmp_path):
    scenes, ckpt, _ = mirrored_run
    r = CliRunner().invoke(main, ["eval", str(scenes), "--checkpoint", str(ckpt), "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.output.strip().splitlines()[-1])["model"].endswith("mirror-averaged")
    outs = {}
    for tta in ("auto", "off"):
        r = CliRunner().invoke(main, ["predict", str(scenes), "--checkpoint", str(ckpt), "--out",
                                      str(tmp_path / tta), "--tta", tta])
        assert r.exit_code == 0, r.output
        lines = [json.loads(line) for line in r.output.strip().splitlines() if line.startswith("{")]
        assert {x["tta"] for x in lines} == {"mirror" if tta == "auto" else "off"}
        outs[tta] = {Path(x["file"]).name: np.array(x["modes"][0]["xy"]) for x in lines}
    assert any(np.abs(outs["auto"][k] - outs["off"][k]).max() > 1e-4 for k in outs["auto"])
    # The written file holds the averaged prediction: the library's, in the city frame.
    name = sorted(outs["auto"])[0]
    written = svgkit.scenes.read(tmp_path / "auto" / name).predictions.xy
    assert np.abs(written[0] - outs["auto"][name]).max() < 1e-4
    r = CliRunner().invoke(main, ["eval", str(scenes), "--checkpoint", str(ROOT / "examples/model/svgnet-sim.pt"),
                                  "--tta", "mirror"])
    assert r.exit_code == 1 and "never saw one" in r.output and "Traceback" not in r.output


def test_an_export_of_a_mirrored_run_predicts_mirror_averaged(mirrored_run, tmp_path):
    """The export carries the run's mirror share, so predict --onnx averages as --checkpoint does."""
    pytest.importorskip("onnxruntime", reason="the onnx extra is not installed")
    scenes, ckpt, _ = mirrored_run
    onnx = tmp_path / "m.onnx"
    r = CliRunner().invoke(main, ["export", str(ckpt), "-o", str(onnx)])
    assert r.exit_code == 0, r.output
    got = {}
    for how in (["--onnx", str(onnx)], ["--checkpoint", str(ckpt)]):
        out = tmp_path / how[0].strip("-")
        r = CliRunner().invoke(main, ["predict", str(scenes), "--out", str(out), *how])
        assert r.exit_code == 0, r.output
        lines = [json.loads(line) for line in r.output.strip().splitlines() if line.startswith("{")]
        assert {x["tta"] for x in lines} == {"mirror"}
        got[how[0]] = {Path(x["file"]).name: np.array([m["xy"] for m in x["modes"]]) for x in lines}
    assert got["--onnx"].keys() == got["--checkpoint"].keys()
    for k in got["--onnx"]:
        assert np.abs(got["--onnx"][k] - got["--checkpoint"][k]).max() < 1e-4
