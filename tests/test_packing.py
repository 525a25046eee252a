"""SVG-Net computes only the real paths, commands and agents (svgnet.model.layers.Packing):
its predictions and gradients equal the full-grid computation's, and padding never matters."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

import torch  # a dependency of svgnet, not an extra: without it these fail, never skip

import torch.nn.functional as F  # noqa: E402

from svgnet.model import SVGNet  # noqa: E402
from svgnet.model.history import history_features  # noqa: E402
from svgnet.model.layers import COORD_SCALE_M, Packing, masked_mean  # noqa: E402
from test_model import TINY, make_batch  # noqa: E402


def dense_attention_weights(layer, x, key_mask):
    """The head-averaged attention [R, L, L] of a TransformerLayer over the dense grid x [R, L, D]."""
    R, L, D = x.shape
    A = layer.attn.n_heads
    q, k, _ = layer.attn.qkv(layer.ln1(x)).view(R, L, 3, A, D // A).permute(2, 0, 3, 1, 4)
    scores = (q @ k.transpose(-2, -1) / math.sqrt(D // A)).masked_fill(~key_mask[:, None, None, :], -math.inf)
    return scores.softmax(-1).mean(1)


def full_grid(model: SVGNet, batch):
    """SVG-Net as it was computed before packing: every path slot (B x P x S), every agent slot
    and every decoder token through every layer, with the same weights."""
    pe, dec = model.path_encoder, model.decoder
    x = pe.embed(batch)                                                       # [B, P, S, D]
    B, P, S, D = x.shape
    cmd_mask = batch["path_cmd_mask"].reshape(B * P, S)
    h = pe.transformer(x.reshape(B * P, S, D), cmd_mask)                      # dense, [B*P, S, D]
    paths = pe.out(masked_mean(h, cmd_mask, 1)).view(B, P, -1)
    agents = model.agent_encoder(batch["agents"], batch["agents_mask"])       # every agent slot
    main = model.main_encoder(batch["hist"], batch["hist_mask"]).unsqueeze(1)
    tokens = torch.cat([paths, agents, main], 1)                              # [B, L, Z]
    mask = torch.cat([batch["path_mask"] & batch["path_cmd_mask"].any(-1),
                      batch["agents_valid"] & batch["agents_mask"].any(-1),
                      torch.ones(B, 1, dtype=torch.bool)], 1)
    t = dec.transformer
    for i in range(t.n_layers):
        if i == t.n_layers - 1:
            weights = dense_attention_weights(t.layers[i % len(t.layers)], tokens, mask)[:, -1]
        tokens = t.layers[i % len(t.layers)](tokens, mask)
    r = dec.residual(t.ln(tokens)[:, -1])
    speed = F.relu(dec.speed_profiler(history_features(batch["hist"], batch["hist_mask"])))
    out = dec.head(torch.cat([r, speed], -1))
    K, H = dec.modes, dec.t_pred
    traj = out[:, : K * H * 2].view(B, K, H, 2) * COORD_SCALE_M
    return traj, (out[:, K * H * 2:] if K > 1 else None), weights


@pytest.mark.parametrize("over", [dict(), dict(modes=6), dict(shared_layers=True),
                                  dict(history_encoder="transformer"), dict(n_layers_path=3, n_layers_dec=3),
                                  dict(arg_embedding="fourier"), dict(arg_embedding="quantized")],
                         ids=lambda o: "-".join(f"{k}={v}" for k, v in o.items()) or "default")
def test_packed_equals_full_grid(over):
    torch.manual_seed(0)
    model = SVGNet(replace(TINY, **over)).eval()
    batch = make_batch()                                                      # paths, agents, frames padded
    with torch.no_grad():
        pred = model(batch)
        traj, logits, weights = full_grid(model, batch)
    torch.testing.assert_close(pred.traj, traj, atol=1e-5, rtol=0)
    if logits is not None:
        torch.testing.assert_close(pred.logits, logits, atol=1e-5, rtol=0)
    torch.testing.assert_close(pred.attention, weights, atol=1e-6, rtol=0)


def test_packed_gradients_equal_full_grid():
    torch.manual_seed(0)
    model = SVGNet(replace(TINY, modes=6))
    batch = make_batch()
    grads = []
    for fn in (lambda: model(batch).traj, lambda: full_grid(model, batch)[0]):
        model.zero_grad()
        (fn() ** 2).mean().backward()
        grads.append({n: p.grad.clone() for n, p in model.named_parameters() if p.grad is not None})
    assert grads[0].keys() == grads[1].keys()
    for n in grads[0]:
        torch.testing.assert_close(grads[0][n], grads[1][n], atol=1e-5, rtol=1e-4, msg=n)


@pytest.mark.parametrize("embedding", ["linear", "fourier", "quantized"])
def test_padding_slots_never_matter(embedding):
    """Junk in every padding slot (commands, arguments, kinds, whole padding paths with
    "real" commands, padding agents and frames), and more padding slots, change nothing."""
    torch.manual_seed(0)
    model, batch = SVGNet(replace(TINY, arg_embedding=embedding)).eval(), make_batch()
    g = torch.Generator().manual_seed(3)
    junk = lambda x: torch.randn(x.shape, generator=g) * 100  # noqa: E731
    noisy = dict(batch)
    pad_cmd = ~batch["path_cmd_mask"]
    noisy["path_cmd"] = torch.where(pad_cmd, torch.randint(0, 5, pad_cmd.shape, generator=g), batch["path_cmd"])
    noisy["path_args"] = torch.where(batch["path_arg_mask"].unsqueeze(-1), batch["path_args"], junk(batch["path_args"]))
    noisy["path_arg_mask"] = batch["path_arg_mask"] | pad_cmd.unsqueeze(-1)
    pad_path = ~batch["path_mask"]
    noisy["path_cmd_mask"] = batch["path_cmd_mask"] | pad_path.unsqueeze(-1)  # padding paths "with commands"
    noisy["path_kind"] = torch.where(pad_path, -1, batch["path_kind"])
    pad_agent = ~(batch["agents_valid"] & batch["agents_mask"].any(-1))
    fake_frames = pad_agent.unsqueeze(-1) & (torch.rand(pad_agent.shape + (20,), generator=g) > 0.5)
    noisy["agents_mask"] = batch["agents_mask"] & ~pad_agent.unsqueeze(-1) | fake_frames  # frames, agent invalid
    noisy["agents_valid"] = batch["agents_valid"] & ~pad_agent
    noisy["agents"] = torch.where(batch["agents_mask"].unsqueeze(-1), batch["agents"], junk(batch["agents"]))
    # More padding: 3 path rows, 1 command slot and 2 agents, all empty.
    wider = {k: v.clone() for k, v in batch.items()}
    for k, fill in (("path_cmd", 4), ("path_args", 0.0), ("path_arg_mask", False), ("path_cmd_mask", False)):
        v = wider[k]
        v = torch.cat([v, torch.full_like(v[:, :, :1], fill)], 2)             # S + 1
        wider[k] = torch.cat([v, torch.full_like(v[:, :3], fill)], 1)         # P + 3
    wider["path_mask"] = F.pad(batch["path_mask"], (0, 3))
    wider["path_kind"] = F.pad(batch["path_kind"], (0, 3))
    wider["agents"] = F.pad(batch["agents"], (0, 0, 0, 0, 0, 2))
    wider["agents_mask"] = F.pad(batch["agents_mask"], (0, 0, 0, 2))
    wider["agents_valid"] = F.pad(batch["agents_valid"], (0, 2))
    with torch.no_grad():
        a, b, c = model(batch), model(noisy), model(wider)
    torch.testing.assert_close(b.traj, a.traj, atol=1e-5, rtol=0)
    torch.testing.assert_close(c.traj, a.traj, atol=1e-5, rtol=0)
    P, N = batch["path_mask"].shape[1], batch["agents_valid"].shape[1]
    att = c.split_attention()
    torch.testing.assert_close(att["paths"][:, :P], a.split_attention()["paths"], atol=1e-6, rtol=0)
    assert (att["paths"][:, P:] == 0).all() and (att["agents"][:, N:] == 0).all()


def test_batch_of_one_equals_its_row_in_a_batch():
    torch.manual_seed(0)
    model, batch = SVGNet(TINY).eval(), make_batch()
    with torch.no_grad():
        whole = model(batch).traj
        for i in range(whole.shape[0]):
            one = model({k: v[i:i + 1] for k, v in batch.items()}).traj
            torch.testing.assert_close(one, whole[i:i + 1], atol=1e-5, rtol=0)


def test_packing_covers_every_real_token_once():
    g = torch.Generator().manual_seed(0)
    extent = torch.randint(0, 17, (40,), generator=g)                         # rows of 0..16 slots
    mask = (torch.arange(16) < extent.unsqueeze(1)) & (torch.rand(40, 16, generator=g) > 0.3)  # with holes
    mask[torch.arange(40), (extent - 1).clamp(min=0)] = extent > 0            # the extent's last slot real
    mask[3], mask[5], mask[7] = False, True, torch.arange(16) == 0            # empty, full, one token
    p = Packing(mask)
    assert p.n == int(mask.sum()) and [b.length for b in p.buckets] == [2, 4, 8, 16]
    assert Packing(torch.zeros(3, 16, dtype=torch.bool)).n == 0 and Packing(mask[:, :2]).sizes == [int(mask[:, :2].sum())]
    assert torch.equal(p.flat.sort().values, mask.reshape(-1).nonzero().squeeze(1))  # each real token once
    assert p.sizes == [int(b.mask.sum()) for b in p.buckets] and sum(p.sizes) == p.n
    for b, flat in zip(p.buckets, p.flat.split(p.sizes)):                    # a group's slice of the packed axis
        rows = torch.div(flat, 16, rounding_mode="floor")
        assert ((flat % 16) < b.length).all() and rows.unique().numel() == b.rows
    x = torch.randn(40, 16, 3, generator=g)
    grid = p.unpack(p.pack(x))
    assert torch.equal(grid, torch.where(mask.unsqueeze(-1), x, 0.0))
    torch.testing.assert_close(p.mean(p.pack(x)), masked_mean(x, mask, 1))


def test_dropout_trains_and_eval_is_deterministic():
    torch.manual_seed(0)
    model, batch = SVGNet(replace(TINY, dropout=0.2)), make_batch()
    a, b = model(batch).traj, model(batch).traj
    assert torch.isfinite(a).all() and not torch.equal(a, b)                  # dropout acts in training
    (a ** 2).mean().backward()
    model.eval()
    with torch.no_grad():
        torch.testing.assert_close(model(batch).traj, full_grid(model, batch)[0], atol=1e-5, rtol=0)


@pytest.mark.parametrize("over", [dict(n_layers_dec=0), dict(n_layers_path=0), dict(inputs="history+scene")])
def test_degenerate_depths_and_inputs(over):
    torch.manual_seed(0)
    model, batch = SVGNet(replace(TINY, **over)).eval(), make_batch()
    with torch.no_grad():
        pred = model(batch)
    assert torch.isfinite(pred.traj).all()
    assert (pred.attention is None) == (over.get("n_layers_dec") == 0)


def test_torch_export_keeps_the_packing_data_dependent():
    """torch.export (the ONNX exporter's front end) traces the packed model once; the program
    then serves batches with other numbers of real paths, commands and agents."""
    torch.manual_seed(0)
    model, batch = SVGNet(TINY).eval(), make_batch()

    class Traj(torch.nn.Module):
        def __init__(self, m):
            super().__init__()
            self.m = m

        def forward(self, batch):
            return self.m(batch).traj

    program = torch.export.export(Traj(model), (batch,), strict=False).module()
    other = make_batch(seed=5)
    other["path_mask"][0, 2:] = False
    other["agents_valid"][0, 1:] = False
    with torch.no_grad():
        for b in (batch, other):
            torch.testing.assert_close(program(b), model(b).traj, atol=1e-5, rtol=0)
