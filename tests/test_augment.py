"""Mirrored and warped training scenes (svgnet.trajectories.augment, ``svgnet train --mirror``,
``--warp``)."""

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
from svgnet.trajectories.augment import POINT_KEYS, mirror, random_maps, random_mirror, random_warp, warp
from svgnet.trajectories.scenes import load_sample, read_sample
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
    other weights; the CLI passes --mirror, has its defaults and refuses a value outside [0, 1]."""
    args = ["train", str(scenes), "--preset", "cpu", "--epochs", "1", "--batch-size", "4", "--device", "cpu"]
    for name, extra in (("plain", ["--mirror", "0"]), ("mirrored", ["--mirror", "1"]), ("default", []),
                        ("lstm", ["--model", "lstm"])):
        r = CliRunner().invoke(main, args + ["--out", str(tmp_path / name)] + extra)
        assert r.exit_code == 0, r.output
    plain, mirrored, default, lstm = (checkpoint.load(tmp_path / n / "last.pt")
                                      for n in ("plain", "mirrored", "default", "lstm"))
    assert plain["extra"]["mirror"] == 0.0 and mirrored["extra"]["mirror"] == 1.0
    # The default: half the scenes for SVG-Net (then mirror-averaged), none for a baseline.
    assert default["extra"]["mirror"] == 0.5 and lstm["extra"]["mirror"] == 0.0
    assert any(not torch.equal(plain["model"][k], mirrored["model"][k]) for k in plain["model"])
    r = CliRunner().invoke(main, args + ["--out", str(tmp_path / "bad"), "--mirror", "2"])
    assert r.exit_code == 2 and "--mirror" in r.output


# -- warp ------------------------------------------------------------------------------------

def warped_file(src: Path, dst: Path, focal_map: np.ndarray) -> Path:
    """The scene with its city warped by hand so that its focal frame sees ``focal_map``
    [2, 2] (which keeps +x, so origin and heading stay): p -> o + R A R^T (p - o) on the tracks'
    city coordinates, and the same as an SVG ``matrix()`` under each top-level group's
    transform for the map's own city coordinates."""
    root = etree.parse(str(src)).getroot()
    o = np.array(root.get("data-origin").split(), dtype=float)
    h = float(root.get("data-heading"))
    rot = np.array([[np.cos(h), -np.sin(h)], [np.sin(h), np.cos(h)]])
    m = rot @ focal_map @ rot.T
    shift = o - m @ o
    matrix = " ".join(repr(float(v)) for v in (m[0, 0], m[1, 0], m[0, 1], m[1, 1], shift[0], shift[1]))
    for g in root.iter(f"{SVG}g"):
        if g.getparent() is root:
            g.set("transform", f"{g.get('transform', '')} matrix({matrix})".strip())
    for el in root.iter():
        if el.get("data-city-xy"):
            xy = np.array(el.get("data-city-xy").split(), dtype=float).reshape(-1, 2) @ m.T + shift
            el.set("data-city-xy", " ".join(f"{v:.6f}" for v in xy.ravel()))
    dst.write_bytes(etree.tostring(root))
    return dst


def rows_by_id(arrays: dict, ids: tuple[str, ...], key: str, mask: str) -> dict:
    """A sample's rows of ``key`` by (element id, piece number): the warp may reorder the
    nearest-first rows, not change them."""
    seen: dict[str, int] = {}
    out = {}
    for row, i in enumerate(ids):
        out[(i, seen.setdefault(i, 0))] = arrays[key][row], arrays[mask][row]
        seen[i] += 1
    return out


@pytest.mark.parametrize("name", ["sim-spider-5.svg", "sim-grid-val-3.svg"])
def test_warp_equals_the_scene_drawn_warped(tmp_path, name):
    """Differential: warp() of a scene's sample is the sample of the same scene with its city
    warped by hand (the loader's frames and the SVG transforms do the mapping), row by row
    (every path and agent kept, so the nearest-first selection cannot differ)."""
    cfg = DataConfig(max_paths=512, max_agents=64, path_radius=1e4)
    focal_map = np.array([[1.15, -0.2], [0.0, 0.85]])
    src = SCENES / name
    plain, meta = read_sample(src, cfg)
    drawn, drawn_meta = read_sample(warped_file(src, tmp_path / name, focal_map), cfg)
    assert len(meta.path_ids) < cfg.max_paths and len(meta.agent_ids) < cfg.max_agents
    batch = {k: torch.from_numpy(v)[None] for k, v in plain.items()}
    ours = {k: v[0].numpy() for k, v in warp(batch, torch.tensor(focal_map, dtype=torch.float32)[None]).items()}
    for k in ("hist", "future"):
        np.testing.assert_allclose(ours[k], drawn[k], atol=2e-3, rtol=0, err_msg=k)
    for key, mask, ids, drawn_ids in (("path_args", "path_arg_mask", meta.path_ids, drawn_meta.path_ids),
                                      ("agents", "agents_mask", meta.agent_ids, drawn_meta.agent_ids)):
        a, b = rows_by_id(ours, ids, key, mask), rows_by_id(drawn, drawn_ids, key, mask)
        assert a.keys() == b.keys() and len(a) > 3, key
        for r in a:
            assert np.array_equal(a[r][1], b[r][1]), (key, r)
            np.testing.assert_allclose(a[r][0][a[r][1]], b[r][0][b[r][1]], atol=2e-3, rtol=0, err_msg=f"{key} {r}")
    moved = np.abs(ours["path_args"] - plain["path_args"]).max()
    assert moved > 1  # the test can see the warp


def test_warp_keeps_the_heading_zeros_and_other_keys():
    b = batch_of(sorted(SCENES.glob("*.svg"))[:3], DataConfig())
    torch.manual_seed(0)
    maps = random_maps(3, 0.3)
    w = warp(b, maps)
    assert torch.all(maps[:, 1, 0] == 0)
    assert torch.all((maps[:, 0, 0] - 1).abs() <= 0.3) and torch.all((maps[:, 1, 1] - 1).abs() <= 0.3)
    assert torch.all(maps[:, 0, 1].abs() <= 0.3) and float(maps[:, 0, 1].abs().max()) > 0
    # The focal agent's last position is the origin and its heading +x: both kept.
    assert torch.equal(w["hist"][:, -1], b["hist"][:, -1])
    hx, hy = b["hist"][:, -2].unbind(-1)
    torch.testing.assert_close(w["hist"][:, -2], torch.stack([maps[:, 0, 0] * hx + maps[:, 0, 1] * hy,
                                                              maps[:, 1, 1] * hy], -1))
    unused = ~b["path_arg_mask"]
    assert torch.all(w["path_args"][unused] == 0) and torch.all(b["path_args"][unused] == 0)
    for k in b:
        if k not in POINT_KEYS:
            assert w[k] is b[k], k
    assert random_warp(b, 0.0) is b
    with pytest.raises(ValueError, match="raster"):
        warp(batch_of(sorted(SCENES.glob("*.svg"))[:1], DataConfig(raster=16)), maps[:1])


def test_random_warp_is_seeded():
    b = batch_of(sorted(SCENES.glob("*.svg")), DataConfig())
    torch.manual_seed(5)
    first = random_warp(b, 0.2)["future"]
    torch.manual_seed(5)
    assert torch.equal(random_warp(b, 0.2)["future"], first)
    assert not torch.equal(first, b["future"])


def test_train_records_the_warp_a_resume_keeps_it_and_the_cli_takes_it(scenes, tmp_path):
    run = tmp_path / "run"
    tc = TrainConfig(epochs=1, batch_size=4)
    train(scenes, run, preset="cpu", warp=0.2, train_config=tc, device="cpu", log=lambda m: None)
    assert checkpoint.load(run / "last.pt")["extra"] == {**checkpoint.load(run / "last.pt")["extra"],
                                                        "warp": 0.2, "mirror": 0.5}
    train(scenes, run, preset="cpu", resume=True, train_config=replace(tc, epochs=2), device="cpu",
          log=lambda m: None)
    assert checkpoint.load(run / "last.pt")["extra"]["warp"] == 0.2
    with pytest.raises(svgkit.InputError, match="warped its scenes with strength 0.2, not 0.1"):
        train(scenes, run, preset="cpu", resume=True, warp=0.1, train_config=replace(tc, epochs=3),
              device="cpu", log=lambda m: None)
    with pytest.raises(svgkit.InputError, match="warp 0.6"):
        train(scenes, tmp_path / "bad", preset="cpu", warp=0.6, train_config=tc, device="cpu", log=lambda m: None)
    with pytest.raises(svgkit.InputError, match="raster"):
        train(scenes, tmp_path / "raster", preset="cpu", warp=0.1, model_overrides={"path_encoder": "raster"},
              train_config=tc, device="cpu", log=lambda m: None)
    args = ["train", str(scenes), "--preset", "cpu", "--epochs", "1", "--batch-size", "4", "--device", "cpu"]
    for name, extra in (("plain", []), ("warped", ["--warp", "0.3"])):
        r = CliRunner().invoke(main, args + ["--out", str(tmp_path / name)] + extra)
        assert r.exit_code == 0, r.output
    plain, warped = (checkpoint.load(tmp_path / n / "last.pt") for n in ("plain", "warped"))
    assert plain["extra"]["warp"] == 0.0 and warped["extra"]["warp"] == 0.3
    assert any(not torch.equal(plain["model"][k], warped["model"][k]) for k in plain["model"])
    r = CliRunner().invoke(main, args + ["--out", str(tmp_path / "bad-cli"), "--warp", "0.7"])
    assert r.exit_code == 2 and "--warp" in r.output
