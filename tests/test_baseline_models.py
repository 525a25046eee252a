"""The comparison models: the plain-MLP reference (``--model mlp``) and the rasterized-scene +
ResNet-18 SVG-Net (the ``raster-resnet18`` ablation row): shapes, what they read, and a tiny
train -> eval -> predict on real scenes."""

from __future__ import annotations

from dataclasses import replace

import pytest

import torch  # a dependency of svgnet, not an extra: without it these fail, never skip

from click.testing import CliRunner  # noqa: E402

from cli.svgnet import main  # noqa: E402
from conftest import AV1  # noqa: E402
from svgnet.config import ModelConfig, TrainConfig  # noqa: E402
from svgnet.trajectories.losses import loss  # noqa: E402
from svgnet.model import MODELS, MLPBaseline, SVGNet, build_model  # noqa: E402
from svgnet.model.mlp_baseline import N_CENTERLINES, nearest_centerlines  # noqa: E402

B, P, S, N, T, H, R = 2, 14, 6, 10, 20, 30, 32
TINY = ModelConfig(d_m=32, d_z=32, d_f=64, n_heads=4, n_layers_path=1, n_layers_dec=1, n_res_history=1,
                   n_res_dec=2, speed_hidden=16, head_hidden=(32, 32), max_commands=8, raster=R)
CENTERLINE, BOUNDARY = 0, 1
#: Scene 0's rows, nearest first: two boundaries nearer than any centerline, 10 centerlines
#: (only the first 8 are read) with a crosswalk between them, one padding row (kind 0 too).
KINDS0 = [BOUNDARY, BOUNDARY, CENTERLINE, CENTERLINE, 2, CENTERLINE, CENTERLINE, CENTERLINE,
          CENTERLINE, CENTERLINE, CENTERLINE, CENTERLINE, CENTERLINE, CENTERLINE]
CL_ROWS0 = [2, 3, 5, 6, 7, 8, 9, 10]  # its first 8 centerline rows


def make_batch(seed: int = 0) -> dict[str, torch.Tensor]:
    """B = 2 scenes with M + L rows; scene 1 has 3 rows, 2 agents and missing frames."""
    g = torch.Generator().manual_seed(seed)
    n_cmds = torch.randint(2, S + 1, (B, P), generator=g)
    n_cmds[0, -1] = 0  # a padding row
    n_cmds[1, 3:] = 0
    s = torch.arange(S)
    cmd = torch.where(s < n_cmds[..., None], torch.where(s == 0, 0, 1), 4)   # [B, P, S] M, L..., END
    cmd_mask = cmd != 4
    arg_mask = torch.zeros(B, P, S, 4, dtype=torch.bool)
    arg_mask[..., 3] = cmd_mask
    arg_mask[..., 0] = cmd == 1
    args = torch.randn(B, P, S, 4, 2, generator=g) * 20 * arg_mask.unsqueeze(-1)
    kind = torch.tensor([KINDS0, [CENTERLINE, BOUNDARY, CENTERLINE] + [0] * (P - 3)])
    t = torch.arange(-T + 1, H + 1, dtype=torch.float32).view(1, -1, 1)
    track = torch.cat([t * (1 + torch.rand(B, 1, 1, generator=g)), 0.01 * t**2 * torch.ones(B, 1, 1)], -1)
    hist_mask = torch.ones(B, T, dtype=torch.bool)
    hist_mask[1, :4] = False
    agents_valid = torch.ones(B, N, dtype=torch.bool)
    agents_valid[1, 2:] = False
    agents_mask = (torch.rand(B, N, T, generator=g) > 0.2) & agents_valid.unsqueeze(-1)
    agents_mask[:, :, -1] |= agents_valid
    return {
        "path_cmd": cmd, "path_args": args, "path_arg_mask": arg_mask, "path_cmd_mask": cmd_mask,
        "path_mask": cmd_mask.any(-1), "path_kind": kind,
        "hist": track[:, :T] * hist_mask.unsqueeze(-1), "hist_mask": hist_mask,
        "agents": torch.randn(B, N, T, 2, generator=g) * 15 * agents_mask.unsqueeze(-1),
        "agents_mask": agents_mask, "agents_valid": agents_valid,
        "future": track[:, T:].clone(), "future_mask": torch.ones(B, H, dtype=torch.bool),
        "raster": torch.randint(0, 256, (B, 3, R, R), dtype=torch.uint8, generator=g),
    }


def _model(kind: str, **over):
    torch.manual_seed(0)
    return build_model(kind, replace(TINY, **over)).eval()


# -- the plain MLP ------------------------------------------------------------------------------

@pytest.mark.parametrize("modes", [1, 3])
def test_mlp_shapes_loss_and_purity(modes):
    torch.manual_seed(0)
    model = build_model("mlp", replace(TINY, modes=modes))
    assert isinstance(model, MLPBaseline) and MODELS["mlp"] is MLPBaseline
    batch = make_batch()
    before = {k: v.clone() for k, v in batch.items()}
    pred = model(batch)
    assert pred.traj.shape == (B, modes, H, 2) and torch.isfinite(pred.traj).all()
    assert (pred.logits is None) if modes == 1 else (pred.logits.shape == (B, modes))
    assert pred.attention is None and pred.n_paths == 0
    total, parts = loss(pred, batch)
    total.backward()
    assert set(parts) == ({"mse"} if modes == 1 else {"mse", "mse0", "cls", "risk"})
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in model.parameters())
    assert all(torch.equal(v, before[k]) for k, v in batch.items()), "forward modified the batch"


def test_mlp_picks_the_first_centerline_rows_in_order():
    batch = make_batch()
    pts, mask, rows = nearest_centerlines(batch, N_CENTERLINES, TINY.max_commands)
    assert pts.shape == (B, N_CENTERLINES, TINY.max_commands, 2) and rows.shape == (B, N_CENTERLINES)
    torch.testing.assert_close(pts[0, :, :S], batch["path_args"][0, CL_ROWS0, :, 3])
    assert torch.equal(mask[0, :, :S], batch["path_cmd_mask"][0, CL_ROWS0]) and not mask[..., S:].any()
    assert rows[0].all() and rows[1].tolist() == [True, True] + [False] * 6  # scene 1: rows 0 and 2 only
    torch.testing.assert_close(pts[1, 1, :S], batch["path_args"][1, 2, :, 3])
    assert (pts[1, 2:] == 0).all() and not mask[1, 2:].any()


def test_mlp_ignores_non_centerlines_far_centerlines_and_padding():
    model, batch = _model("mlp"), make_batch()
    g = torch.Generator().manual_seed(1)

    def perturbed(rows_of_scene: dict[int, list[int]]) -> torch.Tensor:
        b = dict(batch)
        args = batch["path_args"].clone()
        for scene, rows in rows_of_scene.items():
            args[scene, rows] += torch.randn(args[scene, rows].shape, generator=g) * 30
        b["path_args"] = args
        with torch.no_grad():
            return model(b).traj

    with torch.no_grad():
        ref = model(batch).traj
    # Nearer boundaries, the crosswalk, the 9th and 10th centerline, padding rows (kind 0, no path).
    ignored = {0: [0, 1, 4, 11, 12, 13], 1: [1] + list(range(3, P))}
    torch.testing.assert_close(perturbed(ignored), ref, atol=1e-5, rtol=0)
    for scene, row in ((0, 2), (0, 10), (1, 2)):  # the nearest, the 8th, scene 1's second centerline
        assert (perturbed({scene: [row]})[scene] - ref[scene]).abs().max() > 1e-3, (scene, row)


def test_mlp_reads_the_8_nearest_agents_only():
    model, batch = _model("mlp"), make_batch()
    with torch.no_grad():
        ref = model(batch).traj
        far = dict(batch, agents=batch["agents"].clone())
        far["agents"][0, 8:] += 50.0
        torch.testing.assert_close(model(far).traj, ref, atol=1e-5, rtol=0)
        near = dict(batch, agents=batch["agents"].clone())
        near["agents"][0, 7] += 50.0 * batch["agents_mask"][0, 7].unsqueeze(-1)
        assert (model(near).traj[0] - ref[0]).abs().max() > 1e-3
        few = {k: (v[:, :3] if k.startswith("agents") else v) for k, v in batch.items()}  # N < 8: padded
        assert torch.isfinite(model(few).traj).all()


# -- SVG-Net over the rasterized scene --------------------------------------------------------------

@pytest.mark.parametrize("modes", [1, 3])
def test_raster_svgnet_has_one_scene_token(modes):
    torch.manual_seed(0)
    model = SVGNet(replace(TINY, path_encoder="raster", modes=modes))
    batch = {k: v for k, v in make_batch().items() if not k.startswith("path_")}  # no path tensors needed
    pred = model(batch)
    assert pred.traj.shape == (B, modes, H, 2) and torch.isfinite(pred.traj).all()
    assert (pred.logits is None) if modes == 1 else (pred.logits.shape == (B, modes))
    assert (pred.n_paths, pred.n_agents) == (1, N) and pred.attention.shape == (B, 1 + N + 1)
    parts = pred.split_attention()
    assert parts["paths"].shape == (B, 1) and (parts["paths"] > 0).all()  # the scene token is never masked
    torch.testing.assert_close(pred.attention.sum(-1), torch.ones(B), atol=1e-5, rtol=0)
    loss(pred, batch)[0].backward()
    assert all(p.grad is not None for p in model.path_encoder.parameters())


def test_raster_encoder_output_follows_the_raster():
    model, batch = _model("svgnet", path_encoder="raster"), make_batch()
    with torch.no_grad():
        z = model.path_encoder(batch)                                         # [B, 1, Z]
        assert z.shape == (B, 1, TINY.d_z)
        torch.testing.assert_close(model.path_encoder(dict(batch)), z)
        changed = batch["raster"].clone()
        changed[0] = 255 - changed[0]
        z2 = model.path_encoder(dict(batch, raster=changed))
        assert (z2[0] - z[0]).abs().max() > 1e-4
        torch.testing.assert_close(z2[1], z[1])                                 # per sample (eval mode)
        y2 = model(dict(batch, raster=changed)).traj
        assert (y2[0] - model(batch).traj[0]).abs().max() > 1e-5


# -- end to end on real scenes ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    from svgkit.datasets.convert import run

    out = tmp_path_factory.mktemp("scenes")
    report = run(AV1 / "forecasting_sample" / "data", out, maps=AV1 / "derived_city_centerlines")
    assert not report.failed and len(report.done) == 5
    return out


TC = TrainConfig(epochs=1, batch_size=4, lr=1e-3)


def _train_eval_predict(scenes, tmp_path, **kw):
    from svgkit.scenes import scene as svgscene
    from svgnet.engine import checkpoint
    from svgnet.trajectories.evaluate import evaluate
    from svgnet.trajectories.predict import predict
    from svgnet.trajectories.train import train

    run = tmp_path / "run"
    result = train(scenes, run, val=scenes, preset="cpu", train_config=TC, log=lambda m: None, **kw)
    assert result["best"] is not None
    state = checkpoint.load(run / "best.pt")
    metrics = evaluate(scenes, checkpoint_path=run / "best.pt")
    assert metrics["scenes"] == 5 and all(metrics[k] >= 0 for k in ("ADE", "FDE", "MR"))
    report = predict([scenes], run / "best.pt", out=tmp_path / "pred")
    assert not report.failed and len(report.done) == 5, report.failed
    read = {p.name: svgscene.read(p, future=True) for p in sorted((tmp_path / "pred").glob("*.svg"))}
    assert all(s.predictions is not None and s.predictions.xy.shape == (1, 30, 2) for s in read.values())
    return state, read


def test_mlp_train_eval_predict(scenes, tmp_path):
    state, read = _train_eval_predict(scenes, tmp_path, model_kind="mlp")
    assert state["model_kind"] == "mlp" and state["data_config"].raster == 0
    assert all(not s.attention and all(m.attention is None for m in s.map) for s in read.values())


def test_raster_train_eval_predict_use_the_checkpoints_rasters(scenes, tmp_path):
    state, read = _train_eval_predict(scenes, tmp_path, model_overrides={"path_encoder": "raster", "raster": 24})
    # The data config that trained it carries the model's raster size; eval and predict read it
    # back from the checkpoint (a raster-less batch would fail: the encoder needs "raster").
    assert state["model_config"].path_encoder == "raster" and state["data_config"].raster == 24
    from svgnet.cache import cache_folder, sample_files as scene_files

    folder = cache_folder(scene_files(scenes), state["data_config"])
    assert folder.is_dir() and list(folder.glob("shard-*/raster.npy"))
    # Agents get their attention; no map element gets the raster token's single weight.
    assert all(m.attention is None for s in read.values() for m in s.map)
    assert any(s.attention for s in read.values())


def test_ablate_runs_the_raster_row(scenes, tmp_path):
    from svgnet.trajectories.ablate import ROWS, ablate

    assert ROWS["raster-resnet18"] == {"path_encoder": "raster"}
    results = ablate(scenes, scenes, tmp_path / "abl", rows=("raster-resnet18",), train_config=TC, log=lambda m: None)
    assert [r["model"] for r in results] == ["raster-resnet18"] and results[0]["scenes"] == 5
    assert "| raster-resnet18 |" in (tmp_path / "abl" / "ablation.md").read_text()


def test_cli_lists_the_new_models():
    r = CliRunner().invoke(main, ["train", "--help"])
    assert r.exit_code == 0 and "mlp" in r.output
    r = CliRunner().invoke(main, ["ablate", "--help"])
    assert r.exit_code == 0 and "raster-resnet18" in r.output


def test_model_overrides_win_over_the_preset(scenes, tmp_path):
    """A preset's own sizes can be overridden (a wider cpu model), not only the keys it leaves alone."""
    state, _ = _train_eval_predict(scenes, tmp_path, model_overrides={"d_m": 32, "n_layers_path": 1})
    assert state["model_config"].d_m == 32 and state["model_config"].n_layers_path == 1
