"""Bézier futures (svgnet.model.future).

The basis: its shapes, the fixed start at the current position, the continuity at the joints,
the jerk bound that makes the futures smooth, cubics it must reproduce exactly; the model
option: old checkpoints load as free points, a Bézier model exports to ONNX and writes its
curves through ``svgnet predict``.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner

import svgkit.scenes
from cli.svgnet import main
from svgkit import InputError
from svgnet.config import PRESETS, DataConfig, ModelConfig, check_config
from svgnet.engine import checkpoint
from svgnet.model import MLPBaseline, SVGNet
from svgnet.model.future import FutureHead, bernstein, bezier_matrix, future_basis, knots
from svgnet.trajectories.export import example_batch
from svgnet.trajectories.metrics import STEP_S, jerk
from svgnet.trajectories.train import load_model

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / "examples" / "model" / "svgnet-sim.pt"
SCENES = sorted((ROOT / "examples" / "scenes").glob("*.svg"))
H = 30
torch.set_num_threads(1)


def n_free(segments: int, continuity: int) -> int:
    return (3 - continuity) * (segments - 1) + 3


def times(h: int = H) -> np.ndarray:
    return np.arange(1, h + 1) * STEP_S                                       # [H] seconds


def de_casteljau(polygon: np.ndarray, t: float, duration: float) -> np.ndarray:
    """The Bézier chain ``polygon`` (3G + 1, 2) at time t of [0, duration]: an independent evaluation."""
    G = (len(polygon) - 1) // 3
    u = t / duration * G
    g = min(int(u), G - 1)
    p = list(polygon[3 * g: 3 * g + 4])
    s = u - g
    while len(p) > 1:
        p = [(1 - s) * a + s * b for a, b in zip(p[:-1], p[1:])]
    return p[0]


# -- the basis --------------------------------------------------------------------------------

@pytest.mark.parametrize("continuity", [0, 1, 2])
@pytest.mark.parametrize("segments", [1, 2, 3, 5])
def test_basis_shapes_and_start_at_the_current_position(segments, continuity):
    basis, bez = future_basis(H, segments, continuity)
    M = n_free(segments, continuity)
    assert basis.shape == (H, M) and bez.shape == (3 * segments + 1, M)
    assert np.all(bez[0] == 0)                       # polygon[0] is the origin whatever the controls
    assert np.linalg.matrix_rank(basis) == M         # every control reaches the sampled future
    full = bezier_matrix(segments, continuity)
    np.testing.assert_allclose(full.sum(1), 1.0, atol=1e-12)  # affine: the curve moves with its points
    np.testing.assert_allclose(basis[-1], np.eye(M)[-1], atol=1e-12)  # the last control is the end point


@pytest.mark.parametrize("continuity", [1, 2])
def test_joints_are_as_continuous_as_asked(continuity):
    G = 4
    _, bez = future_basis(H, G, continuity)
    ctrl = np.random.default_rng(0).normal(size=(bez.shape[1], 2)) * 10
    p = bez @ ctrl                                                            # [C, 2]
    for g in range(1, G):
        j = 3 * g                                                             # the joint's index
        np.testing.assert_allclose(p[j] - p[j - 1], p[j + 1] - p[j], atol=1e-9)          # C1 (equal durations)
        acc_before, acc_after = p[j] - 2 * p[j - 1] + p[j - 2], p[j + 2] - 2 * p[j + 1] + p[j]
        if continuity == 2:
            np.testing.assert_allclose(acc_before, acc_after, atol=1e-9)                  # C2
        else:
            assert np.abs(acc_before - acc_after).max() > 1e-3                # C1 leaves it free


def test_knots_are_clamped_with_repeated_interior_knots():
    assert knots(3, continuity=1).tolist() == [0, 0, 0, 0, 1, 1, 2, 2, 3, 3, 3, 3]
    with pytest.raises(ValueError):
        knots(0)


@pytest.mark.parametrize("continuity", [0, 1, 2])
@pytest.mark.parametrize("segments", [1, 3])
def test_a_cubic_from_the_origin_is_reproduced_exactly(segments, continuity):
    """Any cubic q(t) with q(0) = 0 is in the span: the fit is exact at the samples, and the
    Bézier polygon of the fit is that cubic between the samples too."""
    basis, bez = future_basis(H, segments, continuity)
    t = times()
    a, b, c = np.array([12.0, 0.5]), np.array([-1.5, 0.8]), np.array([0.2, -0.1])

    def q(t):
        return np.outer(t, a) + np.outer(t ** 2, b) + np.outer(t ** 3, c)

    ctrl, *_ = np.linalg.lstsq(basis, q(t), rcond=None)
    np.testing.assert_allclose(basis @ ctrl, q(t), atol=1e-9)
    polygon = bez @ ctrl
    for tm in (0.0, 0.05, 1.234, 2.999, 3.0):
        np.testing.assert_allclose(de_casteljau(polygon, tm, H * STEP_S), q(np.array([tm]))[0], atol=1e-9)


def test_basis_samples_the_polygon_at_10_hz():
    basis, bez = future_basis(H, 3)
    ctrl = np.random.default_rng(1).normal(size=(5, 2)) * 20
    want = np.stack([de_casteljau(bez @ ctrl, t, H * STEP_S) for t in times()])
    np.testing.assert_allclose(basis @ ctrl, want, atol=1e-9)
    assert bernstein(np.array([0.0, 1.0])).tolist() == [[1, 0, 0, 0], [0, 0, 0, 1]]


def test_c2_futures_have_bounded_jerk():
    """The metric's jerk of a C2 future never exceeds its largest segment jerk (the third
    difference of a C2 piecewise cubic averages the segments' jerks); a C1 future's can (the
    acceleration jumps at a joint), and free points zigzag far above."""
    rng = np.random.default_rng(2)
    G, duration = 3, H * STEP_S
    for continuity, bounded in ((2, True), (1, False)):
        basis, bez = future_basis(H, G, continuity)
        worst = 0.0
        for _ in range(20):
            ctrl = rng.normal(size=(basis.shape[1], 2)) * 10
            p = bez @ ctrl
            seg_jerk = [np.linalg.norm(6 * (p[3 * g + 3] - 3 * p[3 * g + 2] + 3 * p[3 * g + 1] - p[3 * g]))
                        / (duration / G) ** 3 for g in range(G)]              # |q'''| on each segment, m/s^3
            got = float(jerk(torch.tensor(basis @ ctrl)[None]))
            worst = max(worst, got / max(seg_jerk))
        assert (worst <= 1 + 1e-6) == bounded, (continuity, worst)


# -- the model option -------------------------------------------------------------------------

def test_head_output_sizes_and_start_point():
    head = FutureHead("bezier", 6, H, 3, scale=50.0)
    out = torch.randn(4, 6 * head.n_out)
    traj, polygon = head(out)
    assert head.n_out == 10 and traj.shape == (4, 6, H, 2) and polygon.shape == (4, 6, 10, 2)
    assert torch.all(polygon[:, :, 0] == 0)
    torch.testing.assert_close(traj[:, :, -1], polygon[:, :, -1])             # both end at the last control
    traj, polygon = FutureHead("points", 6, H, 3, scale=50.0)(torch.randn(4, 6 * 60))
    assert traj.shape == (4, 6, H, 2) and polygon is None
    assert not dict(head.state_dict())                                         # nothing stored in checkpoints


@pytest.mark.parametrize("cls", [SVGNet, MLPBaseline])
def test_models_predict_bezier_futures(cls):
    torch.manual_seed(0)
    over = PRESETS["cpu"] if cls is SVGNet else {"d_m": 64}
    model = cls(ModelConfig(**over, modes=2, future="bezier", future_segments=3)).eval()
    with torch.no_grad():
        pred = model(example_batch(DataConfig(), 4, batch=3))
    assert pred.traj.shape == (3, 2, H, 2) and pred.bezier.shape == (3, 2, 10, 2)
    basis, _ = future_basis(H, 3)
    # The sampled future lies on the returned curve.
    for b in range(3):
        want = np.stack([de_casteljau(pred.bezier[b, 1].double().numpy(), t, H * STEP_S) for t in times()])
        np.testing.assert_allclose(pred.traj[b, 1].numpy(), want, atol=1e-4)


def test_config_checks_the_future_fields():
    check_config(ModelConfig(future="bezier", future_segments=30))
    for bad in (dict(future="spline"), dict(future_segments=0), dict(future_segments=31)):
        with pytest.raises(InputError):
            check_config(ModelConfig(**bad))


def test_the_bundled_model_predicts_bezier_futures():
    model, state = load_model(BUNDLED)
    assert state["model_config"].future == "bezier"
    batch = example_batch(state["data_config"], state["model_config"].n_path_kinds, batch=2)
    with torch.no_grad():
        pred = model(batch)
    assert pred.traj.shape == (2, 1, H, 2) and pred.bezier is not None


def test_a_checkpoint_without_the_future_field_loads_as_points(tmp_path):
    """Files written before ModelConfig.future existed hold point models, whatever the
    dataclass's default: they load as points and predict the same."""
    # A fresh points model saved, its future fields then removed: the same predictions, bit for bit.
    torch.manual_seed(0)
    mc = ModelConfig(**PRESETS["cpu"], modes=6)
    fresh = SVGNet(mc).eval()
    path = tmp_path / "old.pt"
    checkpoint.save(path, model=fresh, model_config=mc, data_config=DataConfig())
    state = torch.load(path, weights_only=True)
    for k in ("future", "future_segments"):
        del state["model_config"][k]
    buf = io.BytesIO()
    torch.save(state, buf)
    path.write_bytes(buf.getvalue())
    loaded, st = load_model(path)
    assert st["model_config"] == mc
    batch = example_batch(DataConfig(), 4, batch=3)
    with torch.no_grad():
        assert torch.equal(loaded(batch).traj, fresh(batch).traj)


@pytest.mark.parametrize("model,given,expected", [("svgnet", None, "bezier"), ("lstm", None, "points"),
                                                  ("mlp", None, "points"), ("svgnet", "points", "points"),
                                                  ("mlp", "bezier", "bezier")])
def test_svgnet_train_predicts_bezier_futures_by_default(model, given, expected, tmp_path):
    """SVG-Net's default future is the Bézier spline (smooth and, in 40 CPU minutes on six towns,
    more accurate: README, issue 13); the baselines keep the points they were measured with. The
    library's train() decides, so `svgnet ablate` and library callers get the same (test_svgnet_cli)."""
    import shutil

    scenes = tmp_path / "scenes"
    shutil.copytree(ROOT / "examples" / "scenes", scenes, ignore=shutil.ignore_patterns(".svgnet-cache"))
    extra = ["--future", given] if given else []
    r = CliRunner().invoke(main, ["train", str(scenes), "--out", str(tmp_path / "r"), "--model", model, "--preset",
                                  "cpu", "--epochs", "1", "--batch-size", "4", "--device", "cpu", *extra])
    assert r.exit_code == 0, r.output
    assert checkpoint.load(tmp_path / "r" / "best.pt")["model_config"].future == expected


def test_a_resumed_run_keeps_its_own_future(tmp_path):
    """A points run resumed without --future goes on as points (not the new default)."""
    from svgnet.config import TrainConfig
    from svgnet.trajectories.train import default_future, resumed_state, train

    import shutil

    scenes, run = tmp_path / "scenes", tmp_path / "run"
    shutil.copytree(ROOT / "examples" / "scenes", scenes, ignore=shutil.ignore_patterns(".svgnet-cache"))
    train(scenes, run, preset="cpu", model_overrides={"future": "points"},
          train_config=TrainConfig(epochs=1, batch_size=4), device="cpu", log=lambda m: None)
    assert checkpoint.load(run / "last.pt")["model_config"].future == "points"
    assert default_future("svgnet", resumed_state(run, resume=True)) == "points"
    assert default_future("svgnet", resumed_state(run, resume=False)) == "bezier"
    (run / "last.pt").write_bytes(b"damaged")
    assert resumed_state(run, resume=True) is None  # train's resume then names the file
    r = CliRunner().invoke(main, ["train", str(scenes), "--out", str(run), "--preset", "cpu",
                                  "--epochs", "2", "--batch-size", "4", "--resume", "--device", "cpu"])
    assert r.exit_code == 1 and "last.pt: not a readable checkpoint" in r.output


def test_lstm_refuses_a_bezier_future(tmp_path):
    r = CliRunner().invoke(main, ["train", str(ROOT / "examples" / "scenes"), "--out", str(tmp_path / "r"),
                                  "--model", "lstm", "--future", "bezier", "--epochs", "1"])
    assert r.exit_code != 0 and "--future points" in r.output


@pytest.fixture(scope="module")
def bezier_checkpoint(tmp_path_factory):
    torch.manual_seed(0)
    mc = ModelConfig(**PRESETS["cpu"], modes=6, future="bezier", future_segments=3)
    path = tmp_path_factory.mktemp("bez") / "bezier.pt"
    checkpoint.save(path, model=SVGNet(mc), model_config=mc, data_config=DataConfig())
    return path


def test_predict_writes_the_curves(bezier_checkpoint, tmp_path):
    r = CliRunner().invoke(main, ["predict", str(SCENES[0]), "--checkpoint", str(bezier_checkpoint),
                                  "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    result = json.loads(r.output.strip().splitlines()[0])
    scene = svgkit.scenes.read(SCENES[0])
    for mode in result["modes"]:
        d = mode["path"]
        assert d.startswith("M") and d.count("C") == 3
        nums = np.array(d.replace("M", " ").replace("C", " ").split(), dtype=float).reshape(-1, 2)
        assert len(nums) == 10
        np.testing.assert_allclose(nums[0], scene.origin, atol=1e-5)          # from the current position
        np.testing.assert_allclose(nums[-1], mode["xy"][-1], atol=1e-5)       # to the last predicted step
    written = (tmp_path / SCENES[0].name).read_text()
    assert f'd="{result["modes"][0]["path"]}"' in written
    back = svgkit.scenes.read(tmp_path / SCENES[0].name)                      # the file still reads
    np.testing.assert_allclose(back.predictions.xy[0], result["modes"][0]["xy"], atol=1e-5)


def test_onnx_export_of_a_bezier_model(bezier_checkpoint, tmp_path):
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnxscript")
    from svgnet.trajectories.export import export, load_onnx

    result = export(bezier_checkpoint, tmp_path / "bez.onnx")
    assert result["outputs"] == ["traj", "logits", "attention", "bezier"] and result["max_abs_diff_m"] < 1e-4
    runner, _ = load_onnx(tmp_path / "bez.onnx")
    model, _ = load_model(bezier_checkpoint)
    for n in (1, 5):
        batch = example_batch(DataConfig(), 4, batch=n, seed=n)
        with torch.no_grad():
            want, got = model(batch), runner(batch)
        assert float((got.traj - want.traj).abs().max()) < 1e-4
        assert float((got.bezier - want.bezier).abs().max()) < 1e-4
