"""SVG-Net and the LSTM baseline: shapes, masks, invariances, purity and that they can learn."""

from __future__ import annotations

import itertools
from dataclasses import replace

import pytest

import torch  # a dependency of svgnet, not an extra: without it these fail, never skip

from svgnet.config import PRESETS, ModelConfig  # noqa: E402
from svgnet.trajectories.losses import loss  # noqa: E402
from svgnet.model import INPUTS, LSTMBaseline, SVGNet, build_model  # noqa: E402

B, P, S, N, T, H = 3, 5, 7, 4, 20, 30
TINY = ModelConfig(d_m=32, d_z=32, d_f=64, n_heads=4, n_layers_path=2, n_layers_dec=2,
                   n_res_history=2, n_res_dec=2, speed_hidden=32, head_hidden=(64, 64), max_commands=8)

# svgkit arg slots (start, c1, c2, end) per command M, L, C, Z, END.
SLOTS = torch.tensor([[0, 0, 0, 1], [1, 0, 0, 1], [1, 1, 1, 1], [1, 0, 0, 1], [0, 0, 0, 0]], dtype=torch.bool)


def make_batch(seed: int = 0) -> dict[str, torch.Tensor]:
    """B = 3 scenes: 0 full, 1 with padding paths/agents/frames, 2 with no valid path or agent."""
    g = torch.Generator().manual_seed(seed)
    cmd = torch.full((B, P, S), 4, dtype=torch.long)
    n_paths = [P, P - 2, 0]
    for b, p in itertools.product(range(B), range(P)):
        if p < n_paths[b]:
            n = int(torch.randint(2, S + 1, (1,), generator=g))
            cmd[b, p, 0] = 0
            cmd[b, p, 1:n] = torch.randint(1, 3, (n - 1,), generator=g)
            if n > 2 and p % 2:
                cmd[b, p, n - 1] = 3
    arg_mask = SLOTS[cmd]                                                     # [B, P, S, 4]
    args = torch.randn(B, P, S, 4, 2, generator=g) * 20 * arg_mask.unsqueeze(-1)
    cmd_mask = cmd != 4
    speed = 1.0 + torch.rand(B, 1, 1, generator=g)                           # metres per step
    t = torch.arange(-T + 1, H + 1, dtype=torch.float32).view(1, -1, 1)
    track = torch.cat([t * speed, 0.02 * t**2 * torch.randn(B, 1, 1, generator=g)], dim=-1)
    hist, future = track[:, :T].clone(), track[:, T:].clone()
    hist_mask = torch.ones(B, T, dtype=torch.bool)
    hist_mask[1, :5] = False
    hist[~hist_mask] = 0.0
    future_mask = torch.ones(B, H, dtype=torch.bool)
    future_mask[1, -5:] = False
    agents_mask = torch.rand(B, N, T, generator=g) > 0.2
    agents_mask[1, 3] = False
    agents_mask[2] = False
    agents = torch.randn(B, N, T, 2, generator=g) * 15 * agents_mask.unsqueeze(-1)
    return {
        "path_cmd": cmd, "path_args": args, "path_arg_mask": arg_mask, "path_cmd_mask": cmd_mask,
        "path_mask": cmd_mask.any(-1), "path_kind": torch.randint(0, 4, (B, P), generator=g),
        "hist": hist, "hist_mask": hist_mask,
        "agents": agents, "agents_mask": agents_mask, "agents_valid": agents_mask.any(-1),
        "future": future, "future_mask": future_mask,
    }


def token_mask(batch, config) -> torch.Tensor:
    parts = []
    if "scene" in config.inputs:
        parts.append(batch["path_mask"])
    if "agents" in config.inputs:
        parts.append(batch["agents_valid"])
    return torch.cat(parts + [torch.ones(B, 1, dtype=torch.bool)], dim=1)


OPTIONS = [dict(inputs=i, path_encoder=p, history_encoder=h, shared_layers=s)
           for i, p, h, s in itertools.product(INPUTS, ("transformer", "mlp"), ("residual", "transformer"),
                                               (False, True))
           if i != "history" or p == "transformer"]  # "history" builds no path encoder


@pytest.mark.parametrize("modes", [1, 6])
@pytest.mark.parametrize("options", OPTIONS, ids=lambda o: "-".join(str(v) for v in o.values()))
def test_shapes_no_nan_pure(options, modes):
    torch.manual_seed(0)
    config = replace(TINY, modes=modes, **options)
    model = SVGNet(config)
    batch = make_batch()
    before = {k: v.clone() for k, v in batch.items()}
    pred = model(batch)
    assert pred.traj.shape == (B, modes, H, 2)
    assert (pred.logits is None) if modes == 1 else (pred.logits.shape == (B, modes))
    n_paths = P if "scene" in config.inputs else 0
    n_agents = N if "agents" in config.inputs else 0
    assert (pred.n_paths, pred.n_agents) == (n_paths, n_agents)
    assert pred.attention.shape == (B, n_paths + n_agents + 1)
    assert torch.isfinite(pred.traj).all() and torch.isfinite(pred.attention).all()
    total, parts = loss(pred, batch)
    total.backward()
    assert torch.isfinite(total) and set(parts) == ({"mse"} if modes == 1 else {"mse", "mse0", "cls", "risk"})
    assert all(torch.isfinite(p.grad).all() for p in model.parameters() if p.grad is not None)
    for k, v in batch.items():
        assert torch.equal(v, before[k]), f"forward modified batch[{k!r}]"


@pytest.mark.parametrize("modes", [1, 6])
def test_lstm_baseline(modes):
    torch.manual_seed(0)
    model = build_model("lstm", replace(TINY, modes=modes))
    assert isinstance(model, LSTMBaseline)
    batch = {k: v for k, v in make_batch().items() if k.startswith(("hist", "future"))}  # history only
    pred = model(batch)
    assert pred.traj.shape == (B, modes, H, 2) and torch.isfinite(pred.traj).all()
    assert (pred.logits is None) if modes == 1 else (pred.logits.shape == (B, modes))
    loss(pred, batch)[0].backward()


def test_history_only_model_needs_no_scene_keys():
    model = SVGNet(replace(TINY, inputs="history"))
    batch = {k: v for k, v in make_batch().items() if k.startswith(("hist", "future"))}
    assert model(batch).traj.shape == (B, 1, H, 2)


def test_parameter_counts():
    counts = {name: SVGNet(ModelConfig(**over)).num_parameters() for name, over in PRESETS.items()}
    counts["lstm"] = LSTMBaseline(ModelConfig()).num_parameters()
    print("\nparameters:", counts)
    assert 1_000_000 < counts["paper"] < 5_000_000  # transformers of width 256 (paths) and 64
    assert counts["cpu"] < counts["paper"] / 4


def test_construction_is_silent(capsys):
    SVGNet(TINY)
    assert capsys.readouterr().out == ""


@pytest.mark.parametrize("bad", [dict(inputs="scene"), dict(path_encoder="cnn"), dict(history_encoder="gru"),
                                 dict(n_heads=5), dict(modes=0)])
def test_bad_config(bad):
    with pytest.raises(ValueError):
        SVGNet(replace(TINY, **bad))


def _eval_model(**over) -> SVGNet:
    torch.manual_seed(0)
    return SVGNet(replace(TINY, **over)).eval()


@pytest.mark.parametrize("modes", [1, 6])
def test_permuting_paths_and_agents_changes_nothing(modes):
    model, batch = _eval_model(modes=modes), make_batch()
    perm_p, perm_n = torch.randperm(P), torch.randperm(N)
    permuted = dict(batch)
    for k in ("path_cmd", "path_args", "path_arg_mask", "path_cmd_mask", "path_mask", "path_kind"):
        permuted[k] = batch[k][:, perm_p]
    for k in ("agents", "agents_mask", "agents_valid"):
        permuted[k] = batch[k][:, perm_n]
    with torch.no_grad():
        a, b = model(batch), model(permuted)
    torch.testing.assert_close(a.traj, b.traj, atol=1e-5, rtol=0)
    if modes > 1:
        torch.testing.assert_close(a.logits, b.logits, atol=1e-5, rtol=0)
    att_a, att_b = a.split_attention(), b.split_attention()
    torch.testing.assert_close(att_a["paths"][:, perm_p], att_b["paths"], atol=1e-6, rtol=0)
    torch.testing.assert_close(att_a["agents"][:, perm_n], att_b["agents"], atol=1e-6, rtol=0)


def test_padding_content_changes_nothing():
    """Whatever sits in invalid paths, agents, commands, arg slots or frames is ignored."""
    model, batch = _eval_model(path_encoder="transformer"), make_batch()
    g = torch.Generator().manual_seed(1)
    noisy = dict(batch)
    junk = lambda x: torch.randn(x.shape, generator=g) * 100  # noqa: E731
    used = batch["path_arg_mask"].unsqueeze(-1)
    noisy["path_args"] = torch.where(used, batch["path_args"], junk(batch["path_args"]))
    invalid_path = ~batch["path_mask"]                                        # [B, P]
    noisy["path_kind"] = torch.where(invalid_path, 3 - batch["path_kind"], batch["path_kind"])
    fake_commands = invalid_path.unsqueeze(-1) & (torch.rand(B, P, S, generator=g) > 0.5)
    noisy["path_cmd_mask"] = batch["path_cmd_mask"] | fake_commands          # masked paths with "commands"
    noisy["agents"] = torch.where(batch["agents_mask"].unsqueeze(-1), batch["agents"], junk(batch["agents"]))
    noisy["hist"] = torch.where(batch["hist_mask"].unsqueeze(-1), batch["hist"], junk(batch["hist"]))
    assert not torch.equal(noisy["agents"], batch["agents"])
    with torch.no_grad():
        a, b = model(batch), model(noisy)
    torch.testing.assert_close(a.traj, b.traj, atol=1e-5, rtol=0)


@pytest.mark.parametrize("inputs", INPUTS)
def test_attention_is_a_distribution_over_valid_tokens(inputs):
    model, batch = _eval_model(inputs=inputs), make_batch()
    with torch.no_grad():
        att = model(batch).attention                                          # [B, L]
    valid = token_mask(batch, model.config)
    assert (att[~valid] == 0).all()
    torch.testing.assert_close(att.sum(-1), torch.ones(B), atol=1e-5, rtol=0)
    if inputs != "history":
        assert att[2, -1] == pytest.approx(1.0)                               # scene 2: only the main agent


def test_autocast_bfloat16_is_finite():
    model, batch = _eval_model(modes=6), make_batch()
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
        pred = model(batch)
        total, _ = loss(pred, batch)
    assert torch.isfinite(pred.traj).all() and torch.isfinite(total)


@pytest.mark.parametrize("modes", [1, 6])
def test_overfits_one_batch(modes):
    torch.manual_seed(0)
    model = SVGNet(replace(TINY, modes=modes))
    batch = make_batch()
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    first = None
    for _ in range(200):
        total, parts = loss(model(batch), batch)
        first = parts["mse"] if first is None else first
        opt.zero_grad()
        total.backward()
        opt.step()
    last = loss(model(batch), batch)[1]["mse"]
    print(f"\nK={modes}: mse {first:.3f} -> {last:.4f} m^2")
    assert last < first / 10


def test_resnet18_is_torchvisions_layout():
    from svgnet.model.resnet import ResNet18

    m = ResNet18()
    assert sum(p.numel() for p in m.parameters()) == 11_689_512  # torchvision.models.resnet18()
    keys = m.state_dict().keys()
    assert len(keys) == 122 and {"layer2.0.downsample.0.weight", "layer4.1.bn2.running_var", "fc.bias"} <= set(keys)
    assert ResNet18(1, 0)(torch.zeros(2, 1, 32, 32)).shape == (2, 512)
    assert ResNet18(3, 62)(torch.zeros(1, 3, 64, 64)).shape == (1, 62)


@pytest.mark.parametrize("preset", ["cpu", "paper"])
def test_a_fresh_embedding_is_mostly_the_coordinates(preset):
    """At initialization the coordinates' part of a command token outweighs the command,
    position and kind tables: after resampling every glyph is the same run of cubics, so
    those tables are the same for every glyph and, at torch's N(0, 1), drowned its outline
    (the paper preset from scratch then stayed at chance; README, "The `paper` preset trains now")."""
    from svgnet.config import sized
    from svgnet.model.embedding import CommandEmbedding

    torch.manual_seed(0)
    e = CommandEmbedding(sized(preset))
    batch = make_batch()
    base = e(batch)                                                           # [B, P, S, D]
    moved = e({**batch, "path_args": batch["path_args"].roll(1, dims=1)})      # other outlines
    real = batch["path_cmd_mask"] & batch["path_arg_mask"].any(-1)
    share = (moved - base)[real].std() / base[real].std()
    assert share > 0.8, share


def test_arg_embeddings_see_what_a_linear_map_cannot():
    """The "fourier" and "quantized" argument views: a "linear" model keeps the state-dict
    keys of the checkpoints before them; the others add weights, separate two values a
    linear map of one argument cannot order nonmonotonically, and never read unused slots."""
    from svgnet.model.embedding import ArgFeatures, CommandEmbedding
    linear = CommandEmbedding(TINY)
    assert not any("arg_features" in k for k in linear.state_dict())
    for kind in ("fourier", "quantized"):
        torch.manual_seed(0)
        f = ArgFeatures(kind, 16)
        used = torch.ones(3, 8, dtype=torch.bool)
        v = torch.zeros(3, 8)
        v[:, 0] = torch.tensor([-0.5, 0.0, 0.5])
        out = f(v, used)                                                      # [3, 16]
        mid = out[1] - (out[0] + out[2]) / 2                                  # zero for any affine map
        assert mid.abs().max() > 1e-3, kind
        junk = v.clone()
        junk[:, 5:] = torch.randn(3, 3) * 7
        unused = used.clone()
        unused[:, 5:] = False
        torch.testing.assert_close(f(v, unused), f(junk, unused), atol=0, rtol=0)
    # Quantized: the extremes fall in the first and last bin, beyond them clamped there.
    q = ArgFeatures("quantized", 4)
    at = lambda x: q(torch.full((1, 8), x), torch.ones(1, 8, dtype=torch.bool))  # noqa: E731
    assert torch.equal(at(-3.0), at(-1.0)) and torch.equal(at(3.0), at(1.0)) and torch.equal(at(0.999), at(1.0))
    assert not torch.equal(at(-1.0), at(1.0)) and not torch.equal(at(0.0), at(0.01))
    with pytest.raises(ValueError, match="arg_embedding"):
        ArgFeatures("cubic", 4)
