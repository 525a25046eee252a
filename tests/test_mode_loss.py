"""The K > 1 training loss (svgnet.trajectories.losses): its soft mode targets, and logits
learnt with it that rank first the mode of the smallest expected final error."""

from __future__ import annotations

import torch

from svgnet.model import Prediction
from svgnet.trajectories import losses

H = 30
torch.set_num_threads(1)


def _fixed_modes(finals: list[tuple[float, float]]) -> torch.Tensor:
    """Straight-line futures from the origin to each final point: [K, H, 2]."""
    s = torch.arange(1, H + 1, dtype=torch.float32)[:, None] / H
    return torch.stack([s * torch.tensor(f) for f in finals])


def test_soft_targets_follow_the_final_errors():
    t = losses.mode_targets(torch.tensor([[1.0, 1.0, 3.0], [0.0, 50.0, 50.0]]))
    torch.testing.assert_close(t.sum(-1), torch.ones(2))
    assert t[0, 0] == t[0, 1] > t[0, 2] and t[1, 0] > 0.99


def _scenario():
    """Straight on happens 60 % of the time, at three speeds (20 % each); a left turn 40 %.
    Modes 0-2 are the three straight speeds, mode 3 the turn, 4-5 off the road: (traj
    [5, K, H, 2], batch of the 5 equally likely truths, expected FDE of each mode [K])."""
    modes = _fixed_modes([(26.0, 0.0), (30.0, 0.0), (34.0, 0.0), (20.0, 15.0), (-20.0, 0.0), (0.0, -30.0)])
    future = torch.stack([modes[0], modes[1], modes[2], modes[3], modes[3]])  # [5, H, 2]: the turn twice
    batch = {"future": future, "future_mask": torch.ones(5, H, dtype=torch.bool)}
    expected_fde = torch.linalg.vector_norm(modes[:, -1][None] - future[:, -1][:, None], dim=-1).mean(0)
    return modes[None].expand(5, -1, -1, -1), batch, expected_fde


def _learn_logits(loss_fn, traj, batch, steps: int = 600) -> torch.Tensor:
    """One logit vector for every sample, learnt with ``loss_fn``, the futures held fixed: [K]."""
    logits = torch.zeros(traj.shape[1], requires_grad=True)
    opt = torch.optim.Adam([logits], lr=0.05)
    for _ in range(steps):
        opt.zero_grad()
        loss_fn(Prediction(traj, logits.expand(len(traj), -1)), batch)[0].backward()
        opt.step()
    return logits.detach()


def test_the_most_probable_mode_is_the_one_of_smallest_expected_error():
    """The turn alone wins 40 %, each straight speed 20 %: a hard winner target (the loss
    before the risk term) ranks the turn first, though a straight mode's expected final error
    is 2 m smaller. Logits learnt with the loss rank that straight mode first."""
    traj, batch, expected_fde = _scenario()
    top = int(_learn_logits(losses.loss, traj, batch).argmax())
    assert top == int(expected_fde.argmin()) == 1, expected_fde
    assert expected_fde[3] - expected_fde[1] > 2.0

    def hard(pred, batch):
        best = torch.linalg.vector_norm(pred.traj[:, :, -1] - batch["future"][:, None, -1], dim=-1).argmin(1)
        return torch.nn.functional.cross_entropy(pred.logits, best), {}

    assert int(_learn_logits(hard, traj, batch).argmax()) == 3               # what the test guards against


def test_the_mean_mode_is_regressed_on_every_sample():
    """Mode 0 gets a gradient on every sample, winner or not; the other modes only where they win."""
    traj, batch, _ = _scenario()
    traj = traj.clone().requires_grad_(True)
    total, parts = losses.loss(Prediction(traj, torch.zeros(5, 6)), batch)
    assert set(parts) == {"mse", "mse0", "cls", "risk"} and parts["mse"] == 0   # the winners sit on the truths
    total.backward()
    moved = traj.grad.abs().sum((2, 3)) > 0                                   # [5 samples, K modes]
    assert moved[1:, 0].all()                                                 # mode 0: wherever it is not exact
    assert not moved[:, 1:].any()                                             # the others: exact winners or losers
    # The risk is the expected final error under uniform probabilities here.
    fde_k = torch.linalg.vector_norm(traj[:, :, -1] - batch["future"][:, None, -1], dim=-1)
    torch.testing.assert_close(parts["risk"], fde_k.mean(1).mean().detach())


def test_k1_loss_is_the_mse():
    torch.manual_seed(0)
    traj, future = torch.randn(3, 1, H, 2), torch.randn(3, H, 2)
    mask = torch.ones(3, H, dtype=torch.bool)
    mask[0, 20:] = False
    total, parts = losses.loss(Prediction(traj), {"future": future, "future_mask": mask})
    want = (((traj[:, 0] - future) ** 2).sum(-1) * mask).sum() / (2 * mask.sum())
    torch.testing.assert_close(total, want)
    assert set(parts) == {"mse"}
