"""svgnet classify --augment: the random affine map per training glyph (outline and raster alike)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from svgnet.config import SvgConfig
from svgnet.glyphs.data import MAX_VIEWS, CLASS_SETS, AffineJitter, load_glyphs, loader, map_item, model_keys, views
from test_classify import make_glyphs, run


def test_maps_stay_in_their_ranges_and_never_reflect():
    j = AffineJitter(shear=0.25, aspect=0.2, scale=0.1, rotate=5.0)
    gen = torch.Generator().manual_seed(0)
    for _ in range(200):
        m = j.matrix(gen)
        assert float(torch.linalg.det(m)) > 0  # no reflection: the canonical contour direction is kept
        s = math.sqrt(float(torch.linalg.det(m)))  # shear, rotation and aspect keep the area
        assert 1 / 1.1 - 1e-6 <= s <= 1.1 + 1e-6
    assert torch.allclose(AffineJitter(0, 0, 0, 0).matrix(gen), torch.eye(2))


def test_outline_coordinates_are_mapped_and_padding_stays_zero(tmp_path):
    g = load_glyphs(make_glyphs(tmp_path, families=1, styles=("Regular",)), SvgConfig(canonical=True), CLASS_SETS["all"])
    item = g.dataset[int(g.index[0])]
    m = torch.tensor([[1.1, -0.2], [0.05, 0.9]])
    out = map_item(item, m, torch.zeros(2))
    used = item["path_arg_mask"]
    assert torch.allclose(out["path_args"][used], item["path_args"][used] @ m.T)
    assert (out["path_args"][~used] == 0).all()
    for k in item:  # only the coordinates change, and the input is not modified
        if k != "path_args":
            assert torch.equal(out[k], item[k])
    assert not torch.equal(out["path_args"], item["path_args"])


def test_a_batch_is_moved_as_each_of_its_items_alone(tmp_path):
    from svgnet.glyphs.data import AFFINE, Collate

    g = load_glyphs(make_glyphs(tmp_path, families=1, styles=("Regular",)), SvgConfig(canonical=True, raster=32),
                    CLASS_SETS["all"])
    items = [{k: v for k, v in g.dataset[int(i)].items() if k in model_keys("svgnet") + ("raster",)}
             for i in g.index[:5]]
    gen = torch.Generator().manual_seed(0)
    maps = [(AffineJitter().matrix(gen), torch.rand(2, generator=gen)) for _ in items]
    batch = Collate(rows=len(items[0]["path_cmd"]))([{**x, AFFINE: torch.cat([m, t[:, None]], 1)}
                                                     for x, (m, t) in zip(items, maps)])
    assert AFFINE not in batch
    for b, (x, (m, t)) in enumerate(zip(items, maps)):
        alone = map_item(x, m, t)
        assert torch.allclose(batch["path_args"][b], alone["path_args"], atol=1e-5)
        assert (batch["raster"][b].int() - alone["raster"].int()).abs().max() <= 1  # the same warp, rounded
        assert torch.equal(batch["path_cmd"][b], x["path_cmd"])


def test_items_kept_short_are_padded_back_in_the_batch(tmp_path):
    from svgnet.glyphs.data import Collate
    from svgnet.glyphs.resample import _ROWS
    from svgkit import CMD_END

    g = load_glyphs(make_glyphs(tmp_path, families=1, styles=("Regular",)), SvgConfig(canonical=True), CLASS_SETS["all"])
    full = [g.dataset[int(i)] for i in g.index[:4]]
    full = [{k: x[k] for k in model_keys("svgnet")} for x in full]
    rows = len(full[0]["path_cmd"])
    short = []
    for x in full:  # what Resampled keeps: only the rows in use
        n = int(x["path_mask"].nonzero().max()) + 1
        short.append({k: (v[:n] if k in _ROWS else v) for k, v in x.items()})
    assert any(len(x["path_cmd"]) < rows for x in short)
    got, want = Collate(rows)(short), Collate(rows)(full)
    assert got.keys() == want.keys()
    for k in want:
        assert got[k].dtype == want[k].dtype and torch.equal(got[k], want[k]), k
    assert int(got["path_cmd"][0, -1, 0]) == CMD_END


def test_raster_moves_as_the_outline_does():
    ink = torch.zeros(1, 64, 64, dtype=torch.uint8)
    ink[0, 10:20, 30:34] = 255  # a bar above the centre: y from -22 to -12 pixels (SVG y-down)
    slant = torch.tensor([[1.0, -0.5], [0.0, 1.0]])  # x' = x - 0.5 y: the top goes right, as italics lean
    out = map_item({"raster": ink}, slant, torch.zeros(2))["raster"]
    assert out.shape == ink.shape and out.dtype == torch.uint8
    ys, xs = (out[0] > 127).nonzero(as_tuple=True)
    # The bar's centre (x 0, y -17 about the image centre) goes to x = +8.5 pixels.
    assert float(xs.float().mean()) - 31.5 == pytest.approx(8.5, abs=1.0)
    assert float(ys.float().mean()) == pytest.approx(14.5, abs=0.6)


def test_only_the_training_loader_is_augmented(tmp_path):
    g = load_glyphs(make_glyphs(tmp_path, families=1, styles=("Regular",)), SvgConfig(), CLASS_SETS["all"])
    pos = np.arange(len(g))
    plain = next(iter(loader(g, pos, model_keys("svgnet"), 8, shuffle=False)))
    again = next(iter(loader(g, pos, model_keys("svgnet"), 8, shuffle=False)))
    assert torch.equal(plain["path_args"], again["path_args"])
    torch.manual_seed(0)
    jittered = next(iter(loader(g, pos, model_keys("svgnet"), 8, shuffle=False, augment=AffineJitter())))
    assert not torch.equal(plain["path_args"], jittered["path_args"])
    assert torch.equal(plain["label"], jittered["label"])


@pytest.mark.parametrize("model", ["svgnet", "resnet18"])
def test_train_with_augment_records_it_and_a_resume_must_match(tmp_path, model):
    data = make_glyphs(tmp_path / "glyphs", families=3)
    out = tmp_path / "run"
    r = run("train", data, "--out", out, "--model", model, "--augment", "--epochs", 1, "--raster", 32)
    assert r.exit_code == 0, r.stderr
    assert json.loads(r.stdout)["augment"] is True
    from svgnet.glyphs.classify import load_classifier

    _, state = load_classifier(out / "best.pt")
    assert state["extra"]["augment"] == {"shear": 0.25, "aspect": 0.2, "scale": 0.1, "rotate": 5.0}
    r = run("train", data, "--out", out, "--model", model, "--no-augment", "--epochs", 2, "--raster", 32, "--resume")
    assert r.exit_code == 1 and "a run of other settings" in r.stderr
    r = run("eval", data, "--checkpoint", out / "best.pt", "--json")  # evaluation is never augmented
    assert r.exit_code == 0 and json.loads(r.stdout) == json.loads(
        run("eval", data, "--checkpoint", out / "best.pt", "--json").stdout)


# -- test-time views (svgnet classify eval --views) -------------------------------------------

def test_views_start_with_the_glyph_as_it_is_and_never_reflect():
    vs = views(MAX_VIEWS)
    assert torch.equal(vs[0].matrix(), torch.eye(2)) and [v.m for v in views(3)] == [v.m for v in vs[:3]]
    assert len({v.m for v in vs}) == MAX_VIEWS
    for v in vs:
        assert float(torch.linalg.det(v.matrix())) == pytest.approx(1.0)  # slant and stretch keep the area
    # Half the training jitter's largest slant: x' = x - 0.125 y, the top to the right (as italics lean).
    assert vs[1].m == ((1.0, -0.125), (0.0, 1.0)) and vs[2].m == ((1.0, 0.125), (0.0, 1.0))
    for n in (0, MAX_VIEWS + 1):
        with pytest.raises(ValueError):
            views(n)


@pytest.mark.parametrize("kind,frame", [("svgnet", "viewbox"), ("svgnet", "em"), ("resnet18", "em")])
def test_a_view_moves_the_loaders_glyphs_and_the_first_view_leaves_them(tmp_path, kind, frame):
    cfg = SvgConfig(canonical=True, raster=32 if kind == "resnet18" else 0)
    g = load_glyphs(make_glyphs(tmp_path, families=1, styles=("Regular",)), cfg, CLASS_SETS["all"])
    pos = np.arange(len(g))
    key = "raster" if kind == "resnet18" else "path_args"

    def batch(view=None):
        return next(iter(loader(g, pos, model_keys(kind), 8, shuffle=False, augment=view, frame=frame)))

    plain, first, slanted = batch(), batch(views(1)[0]), batch(views(2)[1])
    assert torch.equal(plain[key], first[key]) and torch.equal(plain["label"], slanted["label"])
    assert not torch.equal(plain[key], slanted[key])
    if kind == "svgnet":  # the outline moves exactly: x' = x - 0.125 y
        used = plain["path_arg_mask"]
        assert torch.allclose(slanted["path_args"][used], plain["path_args"][used] @ views(2)[1].matrix().T,
                              atol=1e-5)
