"""svgnet classify --frame em: one em the same size and the baseline at the same height in every font."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from svgnet.config import SvgConfig
from svgnet.glyphs.data import CLASS_SETS, EM_BOX, em_maps, load_glyphs, loader, model_keys
from test_classify import make_glyphs, run

# The same letter (a 500 x 700 unit box on the baseline, 1000 units per em) in two fonts whose
# vertical metrics differ, as URW's Nimbus Roman (683 / -317) and TeX Gyre Termes (1055 / -281).
FONT = ('<svg xmlns="http://www.w3.org/2000/svg" viewBox="{vx} 0 {vw} {h}" data-char="H" data-font-family="{fam}" '
        'data-font-style="Regular" data-units-per-em="1000" data-ascender="{asc}" data-descender="{desc}" '
        'data-advance="600"><path d="M50 {top} H550 V{base} H50 Z"/></svg>')


def _write(folder, fam, asc, desc, vx=0, vw=600):
    d = folder / fam.lower().replace(" ", "-")
    d.mkdir(parents=True)
    (d / "upper-H.svg").write_text(FONT.format(vx=vx, vw=vw, h=asc - desc, fam=fam, asc=asc, desc=desc,
                                               top=asc - 700, base=asc))


def test_the_em_frame_puts_one_letter_of_two_fonts_in_the_same_place(tmp_path):
    _write(tmp_path, "Tight", 683, -317)
    _write(tmp_path, "Tall", 1055, -281)
    _write(tmp_path, "Overhang", 683, -317, vx=-100, vw=800)  # a viewBox grown past the advance
    g = load_glyphs(tmp_path, SvgConfig(canonical=True), CLASS_SETS["all"])
    pos = np.arange(len(g))
    plain = next(iter(loader(g, pos, model_keys("svgnet"), 8, shuffle=False)))
    em = next(iter(loader(g, pos, model_keys("svgnet"), 8, shuffle=False, frame="em")))
    used = plain["path_arg_mask"][0]
    assert not torch.allclose(plain["path_args"][0][used], plain["path_args"][1][used], atol=1.0)
    for j in (1, 2):
        assert torch.allclose(em["path_args"][0][used], em["path_args"][j][used], atol=1e-3)
    pts = em["path_args"][0][used]
    # 500 x 700 units = 0.5 x 0.7 em, centred on the advance, the baseline a quarter em below the origin.
    assert pts[:, 0].min() == pytest.approx(-0.25 * EM_BOX, abs=1e-3) and pts[:, 0].max() == pytest.approx(0.25 * EM_BOX, abs=1e-3)
    assert pts[:, 1].max() == pytest.approx(EM_BOX / 4, abs=1e-3) and pts[:, 1].min() == pytest.approx(-0.45 * EM_BOX, abs=1e-3)
    assert (em["path_args"][0][~used] == 0).all()


def test_glyphs_without_metrics_stay_in_the_viewbox_frame(tmp_path):
    g = load_glyphs(make_glyphs(tmp_path, families=1, styles=("Regular",)), SvgConfig(), CLASS_SETS["all"])
    assert np.array_equal(em_maps(g, np.arange(len(g))), np.tile([1.0, 0.0, 0.0], (len(g), 1)))


def test_train_with_the_em_frame_stores_it_and_eval_uses_it(tmp_path):
    data = make_glyphs(tmp_path / "glyphs", families=3)
    out = tmp_path / "run"
    r = run("train", data, "--out", out, "--frame", "em", "--epochs", 1)
    assert r.exit_code == 0, r.stderr
    assert json.loads(r.stdout)["frame"] == "em"
    from svgnet.glyphs.classify import load_classifier

    assert load_classifier(out / "best.pt")[1]["extra"]["frame"] == "em"
    r = run("train", data, "--out", out, "--frame", "viewbox", "--epochs", 2, "--resume")
    assert r.exit_code == 1 and "a run of other settings" in r.stderr
    assert run("eval", data, "--checkpoint", out / "best.pt", "--json").exit_code == 0


def test_the_em_frame_moves_the_raster_as_it_moves_the_outline(tmp_path):
    """ResNet-18's ink image in the em frame: the letter of the two fonts in the same pixels,
    where the viewBox frame draws it at two sizes."""
    _write(tmp_path, "Tight", 683, -317)
    _write(tmp_path, "Tall", 1055, -281)
    g = load_glyphs(tmp_path, SvgConfig(raster=64), CLASS_SETS["all"])
    pos = np.arange(len(g))
    plain = next(iter(loader(g, pos, model_keys("resnet18"), 8, shuffle=False)))["raster"].float() / 255
    em = next(iter(loader(g, pos, model_keys("resnet18"), 8, shuffle=False, frame="em")))["raster"].float() / 255
    assert (plain[0] - plain[1]).abs().mean() > 0.1
    assert (em[0] - em[1]).abs().mean() < 0.02
    # The 0.5 x 0.7 em box: 40 x 56 of the 80-unit em in a 100-unit square of 64 px, centred
    # on x, the baseline a quarter em (20 units) below the centre.
    ink = em[0, 0] > 0.5                                                      # [R, R]
    cols, rows = ink.any(0).nonzero().flatten(), ink.any(1).nonzero().flatten()
    px = 64 / 100
    assert abs(int(cols.min()) - (50 - 20) * px) <= 1.5 and abs(int(cols.max()) + 1 - (50 + 20) * px) <= 1.5
    assert abs(int(rows.max()) + 1 - (50 + 20) * px) <= 1.5 and abs(int(rows.min()) - (50 - 36) * px) <= 1.5


def test_a_remembered_validation_raster_is_warped_once_and_kept(tmp_path, monkeypatch):
    """The validation loader (remember, no augmentation) warps each raster into the em frame at
    its first epoch only, and gives the same tensors every epoch."""
    import svgnet.glyphs.data as data

    _write(tmp_path, "Tight", 683, -317)
    _write(tmp_path, "Tall", 1055, -281)
    g = load_glyphs(tmp_path, SvgConfig(raster=64), CLASS_SETS["all"])
    pos = np.arange(len(g))
    calls = []
    real = data.map_item
    monkeypatch.setattr(data, "map_item", lambda *a: calls.append(1) or real(*a))
    fresh = next(iter(loader(g, pos, model_keys("resnet18"), 8, shuffle=False, frame="em")))["raster"]
    assert len(calls) == 2
    kept = loader(g, pos, model_keys("resnet18"), 8, shuffle=False, frame="em", remember=True)
    epochs = [next(iter(kept))["raster"] for _ in range(3)]
    assert len(calls) == 4 and all(torch.equal(e, fresh) for e in epochs)
    # The outlines are kept by the resampling above the frame, not twice.
    from svgnet.glyphs.resample import Resampling

    outline = loader(g, pos, model_keys("svgnet"), 8, shuffle=False, frame="em", remember=True,
                     resample=Resampling(32, "top-left", 5.0)).dataset
    assert outline.items.kept is None


def test_a_training_raster_is_warped_once_by_the_frame_and_the_jitter_together(tmp_path):
    """Each bilinear warp blurs the ink: the em frame and the augmentation's map are one warp."""
    from svgnet.glyphs.data import AffineJitter, warp_raster

    _write(tmp_path, "Tight", 683, -317)
    _write(tmp_path, "Tall", 1055, -281)
    g = load_glyphs(tmp_path, SvgConfig(raster=64), CLASS_SETS["all"])
    pos = np.arange(len(g))
    raw = next(iter(loader(g, pos, model_keys("resnet18"), 8, shuffle=False)))["raster"]
    m = torch.tensor([[1.1, -0.2], [0.05, 0.9]])

    class Fixed(AffineJitter):
        def matrix(self, gen=None):
            return m

    got = next(iter(loader(g, pos, model_keys("resnet18"), 8, shuffle=False, frame="em", augment=Fixed())))["raster"]
    for k, (a, dx, dy) in enumerate(torch.as_tensor(em_maps(g, pos), dtype=torch.float32)):
        once = warp_raster(raw[k], m * a, m @ torch.stack([dx, dy]))
        twice = warp_raster(warp_raster(raw[k], a * torch.eye(2), torch.stack([dx, dy])), m, torch.zeros(2))
        assert torch.equal(got[k], once)
        assert not torch.equal(got[k], twice)


def test_the_em_frame_is_the_default_and_a_resumed_run_keeps_its_own(tmp_path):
    data = make_glyphs(tmp_path / "glyphs", families=3)
    from svgnet.glyphs.classify import load_classifier

    fresh, old = tmp_path / "fresh", tmp_path / "old"
    assert run("train", data, "--out", fresh, "--epochs", 1).exit_code == 0
    assert load_classifier(fresh / "best.pt")[1]["extra"]["frame"] == "em"
    assert run("train", data, "--out", old, "--frame", "viewbox", "--epochs", 1).exit_code == 0
    r = run("train", data, "--out", old, "--epochs", 2, "--resume")
    assert r.exit_code == 0, r.stderr
    assert json.loads(r.stdout)["frame"] == "viewbox" and json.loads(r.stdout)["epochs"] == 2
