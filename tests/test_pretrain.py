"""svgnet pretrain: the icon autoencoder, its loss and metrics, the run's files, and the transfer
of its scene encoder into SVG-Net (svgnet train --init-scene-encoder --freeze-scene-encoder)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner

import svgkit
from cli.svgnet import main
from svgkit.tensors import CMD_C, CMD_END, CMD_L, CMD_M
from svgnet.cache import CachedSamples
from svgnet.config import SvgConfig, TrainConfig
from svgnet.drawings import DRAWINGS
from svgnet.engine import checkpoint
from svgnet.engine.loop import collate
from svgnet.model.layers import COORD_SCALE_M
from svgnet.model.reconstruct import Reconstruction, SVGAutoencoder
from svgnet.icons.geometry import chamfer, sample_points
from svgnet.icons.objective import command_counts, finish_counts, loss, pack_rows
from svgnet.icons.pretrain import load_autoencoder, model_config, pretrain
from svgnet.trajectories.train import train

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "examples" / "scenes"


def write_icons(folder: Path, n: int = 20, seed: int = 0) -> Path:
    """n small icons: polygons, cubic blobs, circles and rects in a 24-unit viewBox."""
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(n):
        parts = []
        for _ in range(int(rng.integers(1, 4))):
            kind = int(rng.integers(0, 4))
            cx, cy = rng.uniform(6, 18, 2)
            if kind == 0:
                pts = " L".join(f"{cx + rng.uniform(-5, 5):.2f} {cy + rng.uniform(-5, 5):.2f}" for _ in range(4))
                parts.append(f'<path d="M{pts} Z"/>')
            elif kind == 1:
                c = " ".join(f"{v:.2f}" for v in rng.uniform(2, 22, 6))
                parts.append(f'<path d="M{cx:.2f} {cy:.2f} C{c}" fill="none" stroke="black"/>')
            elif kind == 2:
                parts.append(f'<circle cx="{cx:.2f}" cy="{cy:.2f}" r="{rng.uniform(1, 5):.2f}"/>')
            else:
                parts.append(f'<rect x="{cx - 4:.2f}" y="{cy - 3:.2f}" width="8" height="6"/>')
        (folder / f"icon{i:02d}.svg").write_text(
            f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24">{"".join(parts)}</svg>')
    return folder


@pytest.fixture(scope="module")
def pretrained(tmp_path_factory):
    """A tiny pretraining run on 20 generated icons: (run folder, its result)."""
    base = tmp_path_factory.mktemp("pretrain")
    icons = write_icons(base / "icons")
    result = pretrain(icons, base / "run", epochs=2, batch_size=8, reconstructions=3, log=lambda m: None)
    return base / "run", result


@pytest.fixture
def scenes(tmp_path):
    """The bundled scenes, copied so that their cache is written under tmp_path."""
    return Path(shutil.copytree(SCENES, tmp_path / "scenes"))


def test_a_tiny_run_saves_loads_and_writes_metrics_and_pictures(pretrained):
    run, result = pretrained
    assert (run / "best.pt").exists() and (run / "last.pt").exists()
    assert len((run / "log.csv").read_text().splitlines()) == 3  # header + 2 epochs
    split = json.loads((run / "split.json").read_text())
    assert len(split["val_files"]) == 2 and split["train_files"] == 18  # round(20 x 0.1)
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["val_icons"] == 2 and metrics["epochs"] == 2
    for k in ("command_accuracy", "command_accuracy_with_end", "argument_error", "chamfer", "loss"):
        assert k in metrics and k in result
    assert 0.0 <= metrics["command_accuracy"] <= 1.0
    svgs = sorted((run / "reconstructions").glob("*.svg"))
    assert len(svgs) == 2  # 3 asked, 2 held out
    for s in svgs:
        assert len(svgkit.load(s).paths) >= 3  # two frames and the input at least
        assert s.with_suffix(".png").read_bytes()[:4] == b"\x89PNG"
    assert (run / "reconstructions" / "overview.png").exists()
    model, state = load_autoencoder(run / "best.pt")
    assert state["model_kind"] == "svg-autoencoder" and state["data_config"] == SvgConfig()
    assert state["model_config"] == model_config("cpu", SvgConfig())
    assert state["extra"]["split_seed"] == 0 and state["extra"]["loss_weights"]["args"] > 0
    assert all(k.startswith(("path_encoder.", "decoder.")) for k in model.state_dict())


def test_loss_goes_down_on_a_repeated_tiny_batch(tmp_path):
    torch.manual_seed(0)
    ds = CachedSamples(write_icons(tmp_path / "icons", n=4), DRAWINGS, SvgConfig(max_paths=8))
    batch = pack_rows(collate([ds[i] for i in range(4)]))
    model = SVGAutoencoder(model_config("cpu", SvgConfig(max_paths=8)))
    opt = torch.optim.AdamW(model.parameters(), lr=3e-3)
    first = None
    for _ in range(200):
        value, _ = loss(model(batch), batch)
        first = float(value.detach()) if first is None else first
        opt.zero_grad()
        value.backward()
        opt.step()
    with torch.no_grad():
        rec = model(batch)
        last = float(loss(rec, batch)[0])
    assert last < 0.2 * first, (first, last)
    assert finish_counts(command_counts(rec, batch))["command_accuracy"] > 0.95


def _toy():
    """One icon, 2 rows (the second padding), S = 4: true M L END END."""
    S = 4
    cmd = torch.full((1, 2, S), CMD_END)
    cmd[0, 0, :2] = torch.tensor([CMD_M, CMD_L])
    args = torch.zeros(1, 2, S, 4, 2)
    args[0, 0, 0, 3] = torch.tensor([10.0, -20.0])
    args[0, 0, 1, 0], args[0, 0, 1, 3] = torch.tensor([10.0, -20.0]), torch.tensor([30.0, 5.0])
    arg_mask = torch.zeros(1, 2, S, 4, dtype=torch.bool)
    arg_mask[0, 0, 0, 3] = True
    arg_mask[0, 0, 1, [0, 3]] = True
    batch = {"path_cmd": cmd, "path_args": args, "path_arg_mask": arg_mask, "path_cmd_mask": cmd != CMD_END,
             "path_mask": torch.tensor([[True, False]]), "path_kind": torch.zeros(1, 2, dtype=torch.long)}
    return batch


def _prediction(commands: list[list[int]], args: torch.Tensor) -> Reconstruction:
    logits = torch.nn.functional.one_hot(torch.tensor([commands]), 5).float() * 10
    return Reconstruction(logits, args, torch.zeros(1, 2, 8))


def test_command_accuracy_and_argument_error_count_right():
    batch = _toy()
    args = batch["path_args"] / COORD_SCALE_M
    args = args + torch.tensor([3.0, 4.0]) / COORD_SCALE_M * batch["path_arg_mask"].unsqueeze(-1)  # 5 units off
    # Row 0: M right, L right, END right, L where END is; row 1 (padding) all wrong, not counted.
    rec = _prediction([[CMD_M, CMD_L, CMD_END, CMD_L], [CMD_C] * 4], args)
    m = finish_counts(command_counts(rec, batch))
    assert m["command_accuracy"] == 1.0  # the 2 real commands
    assert m["command_accuracy_with_end"] == 0.75  # 3 of the row's 4 positions
    assert m["argument_error"] == pytest.approx(5.0)
    rec = _prediction([[CMD_M, CMD_C, CMD_END, CMD_END], [CMD_C] * 4], args)
    m = finish_counts(command_counts(rec, batch))
    assert m["command_accuracy"] == 0.5 and m["command_accuracy_with_end"] == 0.75
    assert m["argument_error"] == pytest.approx(5.0)  # only the M's slot: the L was mispredicted
    assert finish_counts(command_counts(rec, batch, box=50.0))["argument_error"] == pytest.approx(10.0)


def test_loss_ignores_padding_rows_and_unused_slots():
    batch = _toy()
    args = batch["path_args"] / COORD_SCALE_M
    rec = _prediction([[CMD_M, CMD_L, CMD_END, CMD_END], [CMD_M] * 4], args)
    base, parts = loss(rec, batch)
    assert float(parts["args"]) == 0.0
    noisy = args + torch.randn_like(args) * ~batch["path_arg_mask"].unsqueeze(-1)  # unused slots only
    logits = rec.logits.clone()
    logits[0, 1] = torch.randn(4, 5)  # the padding row
    assert float(loss(Reconstruction(logits, noisy, rec.latent), batch)[0]) == pytest.approx(float(base))
    moved = args.clone()
    moved[0, 0, 1, 3] += 1.0  # a used slot: the L's end
    assert float(loss(Reconstruction(rec.logits, moved, rec.latent), batch)[1]["args"]) > 0.1
    wrong = rec.logits.clone()
    wrong[0, 0, 2] = torch.nn.functional.one_hot(torch.tensor(CMD_L), 5).float() * 10  # END of a real row
    assert float(loss(Reconstruction(wrong, args, rec.latent), batch)[1]["command"]) > 1.0


def test_chamfer_on_known_point_sets():
    rng = np.random.default_rng(0)
    a = rng.uniform(0, 1, (50, 2)) * 100 // 10 * 10  # on a 10-unit grid: neighbours are >= 10 apart
    a = np.unique(a, axis=0)
    assert chamfer(a, a) == 0.0
    assert chamfer(a, a + [0.0, 1.5]) == pytest.approx(1.5)
    assert chamfer(a, a + [-2.0, 0.0]) == pytest.approx(2.0)
    b = np.array([[0.0, 0.0]])
    c = np.array([[3.0, 4.0], [0.0, 0.0]])
    assert chamfer(b, c) == pytest.approx(0.5 * (0.0 + 2.5))  # symmetric: the mean of the two ways
    assert chamfer(b, c) == chamfer(c, b)
    assert np.isnan(chamfer(b, np.zeros((0, 2))))


def test_sample_points_lie_on_lines_cubics_and_closing_lines():
    sq = svgkit.load('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10">'
                     '<path d="M0 0 L10 0 L10 10 Z"/><path d="M0 5 C0 0 10 0 10 5" fill="none"/></svg>')
    tri, arch = sq.paths[0].subpaths, sq.paths[1].subpaths
    p = sample_points(tri, per_segment=8)
    assert p.shape == (3 * 8, 2)  # two lines and the closing line
    on_edge = (np.isclose(p[:, 1], 0) | np.isclose(p[:, 0], 10) | np.isclose(p[:, 0], p[:, 1]))
    assert on_edge.all()
    assert np.allclose(p[:8, 0], np.linspace(0, 10, 8))  # evenly along the first line
    q = sample_points(arch, per_segment=3)
    assert q.tolist() == [[0.0, 5.0], [5.0, 1.25], [10.0, 5.0]]  # t = 0, 0.5, 1 of the cubic
    assert sample_points([]).shape == (0, 2)


def test_input_geometry_from_tensors_is_the_drawing_also_across_split_rows(tmp_path):
    """A closed 40-gon takes 3 rows of 16 commands; its Z sits in a continuation row."""
    from svgnet.drawings import normalize, read_svg
    from svgnet.icons.geometry import icon_geometry

    t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    pts = " L".join(f"{12 + 10 * np.cos(a):.3f} {12 + 8 * np.sin(a):.3f}" for a in t)
    f = tmp_path / "gon.svg"
    f.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><path d="M{pts} Z"/>'
                 '<path d="M2 2 C2 8 8 8 8 2" fill="none"/></svg>')
    cfg = SvgConfig()
    arrays, _, _ = read_svg(f, cfg)
    assert arrays["path_mask"].sum() == 4  # 3 rows for the 40-gon, 1 for the cubic
    got = sample_points(icon_geometry(arrays["path_cmd"], arrays["path_args"], arrays["path_mask"]))
    want = sample_points([s for p in normalize(svgkit.load(f), cfg).paths for s in p.subpaths])
    assert chamfer(got, want) < 1e-4


def _encoder_weights(path: Path) -> dict[str, torch.Tensor]:
    return {k: v for k, v in checkpoint.load(path)["model"].items() if k.startswith("path_encoder.")}


def test_transfer_keeps_the_frozen_encoder_and_trains_the_rest(pretrained, scenes, tmp_path):
    run, _ = pretrained
    tc = TrainConfig(epochs=1, batch_size=2, lr=1e-2)
    train(scenes, tmp_path / "frozen", preset="cpu", train_config=tc, init_scene_encoder=str(run / "best.pt"),
          freeze_scene_encoder=True, log=lambda m: None)
    before, after = _encoder_weights(run / "best.pt"), _encoder_weights(tmp_path / "frozen" / "best.pt")
    assert before.keys() == after.keys() and len(before) > 10
    assert all(torch.equal(before[k], after[k]) for k in before)
    # The control: not frozen, the same start moves (so the check above can fail).
    train(scenes, tmp_path / "free", preset="cpu", train_config=tc, init_scene_encoder=str(run / "best.pt"),
          log=lambda m: None)
    moved = _encoder_weights(tmp_path / "free" / "best.pt")
    assert not all(torch.equal(before[k], moved[k]) for k in before)


def test_an_encoder_of_another_preset_or_model_is_a_clear_error(pretrained, scenes, tmp_path):
    run, _ = pretrained
    tc = TrainConfig(epochs=1, batch_size=2)
    ckpt = str(run / "best.pt")
    with pytest.raises(svgkit.InputError, match=r"best\.pt: its scene encoder does not fit.*the cpu preset.*"
                                                r"the paper preset.*d_m 64 vs 256"):
        train(scenes, tmp_path / "p", preset="paper", train_config=tc, init_scene_encoder=ckpt, log=lambda m: None)
    with pytest.raises(svgkit.InputError, match=r"best\.pt: this model has no scene encoder"):
        train(scenes, tmp_path / "l", model_kind="lstm", preset="cpu", train_config=tc, init_scene_encoder=ckpt,
              log=lambda m: None)
    short = tmp_path / "short"
    pretrain(write_icons(tmp_path / "icons", n=4), short, svg_config=SvgConfig(max_commands=8), epochs=1,
             reconstructions=0, log=lambda m: None)
    with pytest.raises(svgkit.InputError, match=r"max_commands 8 vs 16"):
        train(scenes, tmp_path / "s", preset="cpu", train_config=tc, init_scene_encoder=str(short / "best.pt"),
              log=lambda m: None)


def test_cli_pretrains_and_reports_bad_folders(tmp_path):
    runner = CliRunner()
    icons = write_icons(tmp_path / "icons", n=6)
    r = runner.invoke(main, ["pretrain", str(icons), "--out", str(tmp_path / "run"), "--epochs", "1",
                             "--reconstructions", "1", "--val-fraction", "0.2"])
    assert r.exit_code == 0, r.output
    line = [line for line in r.output.splitlines() if line.startswith("{")][-1]
    result = json.loads(line, parse_constant=lambda c: pytest.fail(f"not strict JSON: {c}"))  # no NaN
    assert result["val_icons"] == 1 and result["train_icons"] == 5
    assert len(list((tmp_path / "run" / "reconstructions").glob("*.png"))) == 2  # the icon and the overview
    empty = tmp_path / "empty"
    empty.mkdir()
    r = runner.invoke(main, ["pretrain", str(empty), "--out", str(tmp_path / "r")])
    assert r.exit_code != 0 and "empty: no SVG files" in r.output and "Traceback" not in r.output
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "a.svg").write_text("<svg")
    (broken / "b.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 1 1"/>')
    r = runner.invoke(main, ["pretrain", str(broken), "--out", str(tmp_path / "r")])
    assert r.exit_code != 0 and "no usable SVG among 2 files" in r.output, r.output
    r = runner.invoke(main, ["pretrain", str(icons), "--out", str(tmp_path / "r"), "--val-fraction", "1.5"])
    assert r.exit_code != 0 and "val_fraction" in r.output


def test_an_icon_whose_paths_do_not_fit_the_rows_is_counted_and_named(tmp_path):
    icons = write_icons(tmp_path / "icons", n=6)
    dense = " ".join(f"M{1 + i % 20} {1 + i // 20} h0.5 v0.5 h-0.5 Z" for i in range(120))  # 600 commands
    (icons / "dense.svg").write_text(
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><path d="{dense}"/></svg>')
    args = ["pretrain", str(icons), "--epochs", "1", "--reconstructions", "0", "--val-fraction", "0.2"]
    r = CliRunner().invoke(main, [*args, "--out", str(tmp_path / "run")])
    assert r.exit_code == 0, r.output
    assert "warning: 1 of 7 icons have more contours than 32 rows hold" in r.output and "dense.svg" in r.output
    assert "--max-paths 64 keeps more" in r.output
    r = CliRunner().invoke(main, [*args, "--out", str(tmp_path / "run64"), "--max-paths", "64"])
    assert r.exit_code == 0 and "rows hold" not in r.output


def test_trajectory_commands_refuse_a_pretraining_checkpoint(tmp_path):
    """svgnet eval given a checkpoint of another task: a clear error, no traceback."""
    from click.testing import CliRunner

    from cli.svgnet import main
    from svgnet.engine import checkpoint
    from svgnet.config import ModelConfig, SvgConfig
    from svgnet.model.reconstruct import SVGAutoencoder

    mc = ModelConfig(d_m=16, d_z=16, n_heads=2, n_layers_path=1)
    ckpt = tmp_path / "icons.pt"
    checkpoint.save(ckpt, model=SVGAutoencoder(mc), model_config=mc, data_config=SvgConfig(),
                    model_kind="svg-autoencoder", extra={"decoder_layers": 1})
    (tmp_path / "scenes").mkdir()
    r = CliRunner().invoke(main, ["eval", str(tmp_path / "scenes"), "--checkpoint", str(ckpt)])
    assert r.exit_code == 1 and "'svg-autoencoder' checkpoint, not a trajectory model" in r.output
    assert "Traceback" not in r.output
