"""Mirrored training scenes (svgnet.trajectories.augment, ``svgnet train --mirror``)."""

from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner
from lxml import etree

import svgkit
from cli.svgnet import main
from svgkit.scenes.frames import city_to_svg
from svgnet.config import DataConfig, TrainConfig
from svgnet.engine import checkpoint
from svgnet.engine.loop import collate
from svgnet.trajectories.augment import POINT_KEYS, mirror, random_mirror
from svgnet.trajectories.scenes import load_sample
from svgnet.trajectories.train import train

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "examples" / "scenes"
SVG = "{http://www.w3.org/2000/svg}"


def mirrored_file(src: Path, dst: Path) -> Path:
    """The scene in the mirror image of its city, (x, y) -> (x, -y), written by hand: the
    tracks' city coordinates, the origin and heading (-heading), the new city-to-SVG map, and
    under it ``scale(1 -1)`` for the map's own city coordinates. The loader's frames and
    transforms then do the mirroring, not augment.mirror."""
    root = etree.parse(str(src)).getroot()
    ox, oy = (float(v) for v in root.get("data-origin").split())
    heading = -float(root.get("data-heading"))
    t = city_to_svg((ox, -oy), heading)
    matrix = " ".join(repr(v) for v in (t.a, t.b, t.c, t.d, t.e, t.f))
    root.set("data-origin", f"{ox!r} {-oy!r}")
    root.set("data-heading", repr(heading))
    root.set("data-city-to-svg", matrix)
    for g in root.iter(f"{SVG}g"):
        if g.getparent() is root:
            g.set("transform", f"matrix({matrix}) scale(1 -1)")
    for el in root.iter():
        if el.get("data-city-xy"):
            xy = np.array(el.get("data-city-xy").split(), dtype=float).reshape(-1, 2) * [1, -1]
            el.set("data-city-xy", " ".join(f"{v:.6f}" for v in xy.ravel()))
    dst.write_bytes(etree.tostring(root))
    return dst


def batch_of(files, cfg: DataConfig) -> dict[str, torch.Tensor]:
    return dict(collate([{k: torch.from_numpy(v) for k, v in load_sample(p, cfg).items()} for p in files]))


@pytest.mark.parametrize("name", ["sim-spider-5.svg", "sim-grid-val-3.svg"])
def test_mirror_equals_the_scene_drawn_mirrored(tmp_path, name):
    """Differential: mirror() of a scene's sample is the sample of the same scene in the
    mirror image of its city."""
    cfg = DataConfig()
    src = SCENES / name
    flipped = batch_of([mirrored_file(src, tmp_path / name)], cfg)
    ours = mirror(batch_of([src], cfg), torch.tensor([True]))
    assert set(ours) == set(flipped)
    for k in ours:
        if ours[k].dtype.is_floating_point:
            torch.testing.assert_close(ours[k], flipped[k], atol=2e-3, rtol=0, msg=k)
        else:
            assert torch.equal(ours[k], flipped[k]), k
    assert float(ours["path_args"][..., 1].abs().max()) > 1  # the map is not on the x axis alone


def test_mirror_flips_only_the_chosen_scenes_and_undoes_itself():
    cfg = DataConfig(raster=32)
    files = sorted(SCENES.glob("*.svg"))[:3]
    b = batch_of(files, cfg)
    which = torch.tensor([True, False, True])
    m = mirror(b, which)
    for k in POINT_KEYS:
        assert torch.equal(m[k][..., 0], b[k][..., 0]), k
        assert torch.equal(m[k][1], b[k][1]), k
        assert torch.equal(m[k][0][..., 1], -b[k][0][..., 1]), k
    assert torch.equal(m["raster"][0], b["raster"][0].flip(-2)) and torch.equal(m["raster"][1], b["raster"][1])
    assert not torch.equal(b["raster"][0], b["raster"][0].flip(-2))  # the test can see a flip
    for k in b:
        if k not in POINT_KEYS + ("raster",):
            assert m[k] is b[k], k
    twice = mirror(m, which)
    for k in b:
        assert torch.equal(twice[k], b[k]), k


def test_random_mirror_is_seeded_and_bounded():
    b = batch_of(sorted(SCENES.glob("*.svg")), DataConfig())
    assert random_mirror(b, 0.0) is b
    flipped = random_mirror(b, 1.0)
    assert torch.equal(flipped["hist"], mirror(b, torch.ones(len(b["hist"]), dtype=torch.bool))["hist"])
    big = {"hist": torch.ones(4000, 20, 2), "agents": torch.zeros(4000, 1, 20, 2),
           "path_args": torch.zeros(4000, 1, 1, 4, 2), "future": torch.zeros(4000, 30, 2)}
    torch.manual_seed(3)
    first = random_mirror(big, 0.5)["hist"][:, 0, 1]
    torch.manual_seed(3)
    assert torch.equal(random_mirror(big, 0.5)["hist"][:, 0, 1], first)
    assert 0.45 < float((first < 0).float().mean()) < 0.55


@pytest.fixture
def scenes(tmp_path) -> Path:
    d = tmp_path / "scenes"
    shutil.copytree(SCENES, d, ignore=shutil.ignore_patterns(".svgnet-cache"))
    return d


def test_train_records_the_mirror_and_a_resume_keeps_it(scenes, tmp_path):
    run = tmp_path / "run"
    tc = TrainConfig(epochs=1, batch_size=4)
    train(scenes, run, preset="cpu", mirror=0.5, train_config=tc, device="cpu", log=lambda m: None)
    assert checkpoint.load(run / "last.pt")["extra"]["mirror"] == 0.5
    train(scenes, run, preset="cpu", resume=True, train_config=replace(tc, epochs=2), device="cpu",
          log=lambda m: None)
    state = checkpoint.load(run / "last.pt")
    assert state["epoch"] == 2 and state["extra"]["mirror"] == 0.5
    with pytest.raises(svgkit.InputError, match="mirrored its scenes with probability 0.5, not 0.0"):
        train(scenes, run, preset="cpu", resume=True, mirror=0.0, train_config=replace(tc, epochs=3),
              device="cpu", log=lambda m: None)
    with pytest.raises(svgkit.InputError, match="mirror 1.5"):
        train(scenes, tmp_path / "bad", preset="cpu", mirror=1.5, train_config=tc, device="cpu", log=lambda m: None)


def test_mirrored_training_differs_from_plain_and_the_cli_takes_it(scenes, tmp_path):
    """The option reaches the step: the same seeded run with and without mirroring learns
    other weights; the CLI passes --mirror and refuses a value outside [0, 1]."""
    args = ["train", str(scenes), "--preset", "cpu", "--epochs", "1", "--batch-size", "4", "--device", "cpu"]
    for name, extra in (("plain", []), ("mirrored", ["--mirror", "1"])):
        r = CliRunner().invoke(main, args + ["--out", str(tmp_path / name)] + extra)
        assert r.exit_code == 0, r.output
    plain, mirrored = (checkpoint.load(tmp_path / n / "last.pt") for n in ("plain", "mirrored"))
    assert plain["extra"]["mirror"] == 0.0 and mirrored["extra"]["mirror"] == 1.0
    assert any(not torch.equal(plain["model"][k], mirrored["model"][k]) for k in plain["model"])
    r = CliRunner().invoke(main, args + ["--out", str(tmp_path / "bad"), "--mirror", "2"])
    assert r.exit_code == 2 and "--mirror" in r.output
