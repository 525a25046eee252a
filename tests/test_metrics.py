"""Metrics against hand-computed values and argoverse-api's loop; the loss on tiny cases."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import torch  # a dependency of svgnet, not an extra: without it these fail, never skip

from svgnet.trajectories.losses import RISK_WEIGHT, loss  # noqa: E402
from svgnet.trajectories.metrics import MetricSum, ade, displacement_metrics, fde, metric_names, miss_rate  # noqa: E402


def t(x) -> torch.Tensor:
    return torch.tensor(x, dtype=torch.float32)


def test_ade_fde_mr_by_hand():
    pred = t([[[[0, 0], [1, 0], [2, 0]]]])                                    # [1, 1, 3, 2]
    target = t([[[0, 1], [1, 1], [2, 3]]])                                    # errors 1, 1, 3
    assert ade(pred, target).item() == pytest.approx(5 / 3)
    assert fde(pred, target).item() == pytest.approx(3.0)
    assert miss_rate(fde(pred, target)).item() == 1.0
    mask = torch.tensor([[True, True, False]])                                # the last step unknown
    assert ade(pred, target, mask).item() == pytest.approx(1.0)
    assert fde(pred, target, mask).item() == pytest.approx(1.0)               # at the last valid step
    assert miss_rate(fde(pred, target, mask)).item() == 0.0
    none = torch.zeros(1, 3, dtype=torch.bool)
    assert ade(pred, target, none).item() == 0.0 and fde(pred, target, none).item() == 0.0


def two_mode_example():
    """Sample 0: mode 0 has the smaller ADE (0.75), mode 1 the smaller FDE (1.0); p = (0.75, 0.25).
    Sample 1: both modes miss (FDE 4 and 3)."""
    target = t([[[1, 0], [2, 0]], [[0, 0], [0, 0]]])                          # [2, 2, 2]
    traj = t([[[[1, 0], [2, 1.5]], [[1, 1], [2, 1]]],                         # errors (0, 1.5), (1, 1)
              [[[0, 4], [0, 4]], [[0, 3], [0, 3]]]])                          # errors (4, 4), (3, 3)
    logits = t([[math.log(3), 0.0], [0.0, 0.0]])                              # p = (.75, .25), (.5, .5)
    return traj, logits, target


def test_multimodal_metrics_by_hand():
    traj, logits, target = two_mode_example()
    m = displacement_metrics(traj, logits, target)
    torch.testing.assert_close(m["minFDE"], t([1.0, 3.0]))
    torch.testing.assert_close(m["minADE"], t([1.0, 3.0]))                    # of the min-FDE mode, not 0.75
    torch.testing.assert_close(m["MR"], t([0.0, 1.0]))
    torch.testing.assert_close(m["brier-minFDE"], t([1.0 + 0.75**2, 3.0 + 0.25]))
    torch.testing.assert_close(m["ADE@1"], t([0.75, 4.0]))                    # most probable; tie -> first
    torch.testing.assert_close(m["FDE@1"], t([1.5, 4.0]))
    torch.testing.assert_close(m["MR@1"], t([0.0, 1.0]))
    uniform = displacement_metrics(traj, None, target)                        # no logits: p = 1/K
    torch.testing.assert_close(uniform["brier-minFDE"], t([1.25, 3.25]))


def argoverse_reference(traj: np.ndarray, probs: np.ndarray, target: np.ndarray) -> dict[str, float]:
    """get_displacement_errors_and_miss_rate of argoverse-api, for full horizons, as a plain loop."""
    out = {"minADE": [], "minFDE": [], "MR": [], "brier-minFDE": []}
    for k_traj, p, gt in zip(traj, probs, target):
        min_fde, min_idx = float("inf"), 0
        for j, tr in enumerate(k_traj):
            f = float(np.linalg.norm(tr[-1] - gt[-1]))
            if f < min_fde:
                min_idx, min_fde = j, f
        out["minADE"].append(float(np.linalg.norm(k_traj[min_idx] - gt, axis=-1).mean()))
        out["minFDE"].append(min_fde)
        out["MR"].append(min_fde > 2.0)
        out["brier-minFDE"].append((1 - p[min_idx]) ** 2 + min_fde)
    return {k: float(np.mean(v)) for k, v in out.items()}


def test_matches_argoverse_loop():
    g = torch.Generator().manual_seed(0)
    target = torch.randn(16, 30, 2, generator=g).cumsum(1)
    traj = target.unsqueeze(1) + torch.randn(16, 6, 30, 2, generator=g).cumsum(2) * 0.3
    logits = torch.randn(16, 6, generator=g)
    acc = MetricSum(modes=6)
    full = torch.ones(16, 30, dtype=torch.bool)
    acc.update(SimpleNamespace(traj=traj, logits=logits), {"future": target, "future_mask": full})
    got = acc.compute()
    ref = argoverse_reference(traj.numpy(), logits.softmax(-1).numpy(), target.numpy())
    assert 0 < ref["MR"] < 1
    for name, value in ref.items():
        assert got[name] == pytest.approx(value, abs=1e-5), name


def test_metric_names():
    assert tuple(MetricSum(1).compute()) == ("ADE", "FDE", "MR", "jerk", "jerk_gt")
    assert set(MetricSum(6).compute()) == {"minADE", "minFDE", "MR", "brier-minFDE", "ADE@1", "FDE@1", "MR@1",
                                           "jerk", "jerk_gt"}
    assert metric_names(6)[:3] == ("minADE", "minFDE", "MR")
    assert all(math.isnan(v) for v in MetricSum(1).compute().values())       # nothing counted yet


@pytest.mark.parametrize("modes", [1, 6])
def test_metric_sum_halves_equal_whole(modes):
    g = torch.Generator().manual_seed(modes)
    Bn = 10
    target = torch.randn(Bn, 30, 2, generator=g).cumsum(1)
    traj = target.unsqueeze(1) + torch.randn(Bn, modes, 30, 2, generator=g) * 2
    logits = torch.randn(Bn, modes, generator=g) if modes > 1 else None
    mask = torch.rand(Bn, 30, generator=g) > 0.3
    mask[3] = False                                                           # no future: not counted
    batch = {"future": target, "future_mask": mask}
    pred = SimpleNamespace(traj=traj, logits=logits)
    whole = MetricSum(modes)
    whole.update(pred, batch)
    halves = [MetricSum(modes), MetricSum(modes)]
    for h, sl in zip(halves, (slice(0, 4), slice(4, Bn))):
        h.update(SimpleNamespace(traj=traj[sl], logits=None if logits is None else logits[sl]),
                 {k: v[sl] for k, v in batch.items()})
    merged = halves[0].merge(halves[1])
    assert float(merged.count) == float(whole.count) == Bn - 1
    for name, value in whole.compute().items():
        assert merged.compute()[name] == pytest.approx(value, rel=1e-6), name
    assert merged.all_reduce() is merged                                     # no process group: no-op


def test_metric_sum_takes_bare_tensor_and_checks_modes():
    traj, _, target = two_mode_example()
    acc = MetricSum(modes=1)
    acc.update(traj[:, :1], {"future": target})                               # no future_mask: all valid
    assert acc.compute()["FDE"] == pytest.approx((1.5 + 4.0) / 2)
    with pytest.raises(ValueError):
        acc.update(traj, {"future": target})


def test_loss_k1_is_masked_mse():
    target = t([[[0, 0], [0, 0], [0, 0]]])
    traj = t([[[[1, 0], [0, 2], [9, 9]]]])
    mask = torch.tensor([[True, True, False]])
    total, parts = loss(SimpleNamespace(traj=traj, logits=None), {"future": target, "future_mask": mask})
    assert total.item() == pytest.approx((1 + 4) / 4)                         # 4 valid coordinates
    assert set(parts) == {"mse"}


def test_loss_winner_takes_all():
    """K > 1 (losses.py): the winner's MSE, mode 0's MSE on every sample, the cross-entropy
    towards softmax(-FDE / 2 m) and the expected final error, by hand."""
    traj, logits, target = two_mode_example()
    traj.requires_grad_(True)
    mask = torch.ones(2, 2, dtype=torch.bool)
    total, parts = loss(SimpleNamespace(traj=traj, logits=logits), {"future": target, "future_mask": mask})
    # sample 0: the min-ADE mode is 0 (squared errors 0, 2.25); sample 1: mode 1 (9 + 9)
    assert parts["mse"].item() == pytest.approx((2.25 + 18) / 8)
    assert parts["mse0"].item() == pytest.approx((2.25 + 32) / 8)             # mode 0 on both samples
    # soft targets from the FDEs (1.5, 1.0) and (4, 3) at 2 m; p = (.75, .25) and (.5, .5)
    q0 = [1 / (1 + math.exp(0.25)), 1 / (1 + math.exp(0.5))]
    ce0 = -(q0[0] * math.log(0.75) + (1 - q0[0]) * math.log(0.25))
    ce = (ce0 + math.log(2)) / 2
    assert parts["cls"].item() == pytest.approx(ce, rel=1e-5)
    risk = (0.75 * 1.5 + 0.25 * 1.0 + 0.5 * 4 + 0.5 * 3) / 2                   # metres
    assert parts["risk"].item() == pytest.approx(risk, rel=1e-6)
    want = parts["mse"].item() + parts["mse0"].item() + ce + RISK_WEIGHT * risk
    assert total.item() == pytest.approx(want, rel=1e-5)
    total.backward()
    assert traj.grad[0, 1].abs().sum() == 0   # a loser other than mode 0 gets no gradient
    assert traj.grad[1, 0].abs().sum() > 0    # mode 0, the mean mode, always learns


def test_metric_sum_all_reduce_in_a_process_group(tmp_path):
    import torch.distributed as dist

    if not dist.is_available() or dist.is_initialized():
        pytest.skip("torch.distributed unavailable or already in use")
    traj, logits, target = two_mode_example()
    acc = MetricSum(modes=2, device="cpu")
    acc.update(SimpleNamespace(traj=traj, logits=logits), {"future": target})
    before = acc.compute()
    dist.init_process_group("gloo", init_method=f"file://{tmp_path / 'store'}", rank=0, world_size=1)
    try:
        assert acc.all_reduce().compute() == pytest.approx(before)            # one rank: unchanged
    finally:
        dist.destroy_process_group()


def test_jerk():
    from svgnet.trajectories.metrics import jerk

    t = torch.arange(30, dtype=torch.float32) * 0.1
    line = torch.stack([3 * t, 0 * t], -1)[None]              # constant velocity: no jerk
    cubic = torch.stack([t ** 3, 0 * t], -1)[None]             # x = t^3: jerk 6 m/s^3 everywhere
    zigzag = line + torch.tensor([0.0, 0.05]) * (-1) ** torch.arange(30)[None, :, None]
    torch.testing.assert_close(jerk(line), torch.zeros(1), atol=1e-3, rtol=0)
    torch.testing.assert_close(jerk(cubic), torch.full((1,), 6.0), atol=1e-2, rtol=0)
    torch.testing.assert_close(jerk(zigzag), torch.full((1,), 400.0), rtol=1e-4, atol=0)  # 8 x 5 cm / 0.1^3 s^3
    mask = torch.ones(1, 30, dtype=torch.bool)
    mask[0, 2] = False  # windows that hold step 2 are left out
    torch.testing.assert_close(jerk(cubic, mask), torch.full((1,), 6.0), atol=1e-2, rtol=0)
    assert float(jerk(cubic, torch.zeros(1, 30, dtype=torch.bool))) == 0.0
    m = MetricSum(1)
    m.update(zigzag[:, None], {"future": line, "future_mask": torch.ones(1, 30, dtype=torch.bool)})
    out = m.compute()
    assert out["jerk"] > 100 * out["jerk_gt"] and out["jerk_gt"] < 1e-2

