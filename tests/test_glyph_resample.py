"""svgnet classify --resample: outlines redrawn as evenly spaced polygons, whatever the font's segments."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from svgkit import CMD_C, CMD_M, CMD_Z
from svgnet.config import SvgConfig
from svgnet.drawings import read_svg
from svgnet.glyphs.resample import (Resampled, Resampling, contours, fit_cubics, ink_sides, offset_contour, resample,
                                    resample_levels, smooth_contour, top_left_start)
from svgnet.icons.geometry import chamfer, icon_geometry, sample_points
from test_classify import GLYPH, make_glyphs, run

SQUARE_4 = "M10 10 L90 10 L90 90 L10 90 Z M40 40 L40 60 L60 60 L60 40 Z"
SQUARE_8 = "M10 10 L50 10 L90 10 L90 50 L90 90 L50 90 L10 90 L10 50 Z M40 40 L40 50 L40 60 L60 60 L60 40 Z"
K = 0.5523 * 40
CIRCLE_4 = (f"M90 50 C90 {50 + K} {50 + K} 90 50 90 C{50 - K} 90 10 {50 + K} 10 50 "
            f"C10 {50 - K} {50 - K} 10 50 10 C{50 + K} 10 90 {50 - K} 90 50 Z")


def _item(tmp_path, d: str, name: str, canonical: bool = True) -> dict[str, torch.Tensor]:
    f = tmp_path / f"{name}.svg"
    f.write_text(GLYPH.format(c="A", cp=65, fam="F", style="Regular", file="f.ttf", d=d))
    arrays, _, _ = read_svg(f, SvgConfig(max_paths=32, max_commands=16, canonical=canonical))
    return {k: torch.from_numpy(v) for k, v in arrays.items()}


def _points(item, per_segment: int = 64) -> np.ndarray:
    return sample_points(icon_geometry(item["path_cmd"].numpy(), item["path_args"].numpy(),
                                       item["path_mask"].numpy()), per_segment)


def test_a_straight_polyline_becomes_straight_cubics_of_equal_length():
    c = fit_cubics(np.array([[0.0, 0], [2, 0], [3, 0], [9, 0]]), 3, closed=False)  # uneven vertices
    assert np.allclose(c[:, 0, 0], [0, 3, 6]) and np.allclose(c[:, 3, 0], [3, 6, 9])
    assert np.allclose(c[..., 1], 0)  # the controls on the line too
    assert np.allclose(c[:, 1, 0], c[:, 0, 0] + 1) and np.allclose(c[:, 2, 0], c[:, 0, 0] + 2)  # uniform speed


def test_rows_follow_the_tensor_schema_and_keep_the_shape(tmp_path):
    item = _item(tmp_path, SQUARE_4, "sq")
    out = resample(item, 40)
    cmd, amask = out["path_cmd"], out["path_arg_mask"]
    assert cmd.shape == item["path_cmd"].shape and out["path_args"].shape == item["path_args"].shape
    rows = out["path_mask"].nonzero().flatten().tolist()
    assert rows == [0, 1]  # one row per contour
    assert (cmd[rows, 0] == CMD_M).all()
    assert int((cmd == CMD_Z).sum()) == 2  # two closed contours, each closed once
    # 40 by length: 32 on the outer square (4 x 80), at most 14 fit its row; 8 on the hole (4 x 20).
    assert cmd[0].tolist() == [CMD_M] + [CMD_C] * 14 + [CMD_Z] and int((cmd[1] == CMD_C).sum()) == 8
    used = out["path_cmd_mask"]
    assert (amask[..., 3] == used).all()  # every command has its end slot
    assert (amask[..., 0] == (used & (cmd != CMD_M))).all()  # C and Z their start, M none
    assert (amask[..., 1:3].all(-1) == (cmd == CMD_C)).all() and (out["path_args"][~amask] == 0).all()
    # Z closes to the contour's start; each C starts where the last ended.
    assert torch.equal(out["path_args"][0, 15, 3], out["path_args"][0, 0, 3])
    c = out["path_args"][0, 1:15]                                             # [14, 4, 2]
    assert torch.allclose(c[1:, 0], c[:-1, 3]) and torch.allclose(c[-1, 3], out["path_args"][0, 0, 3], atol=1e-5)
    assert chamfer(_points(item), _points(out)) < 0.5  # box units (of 100): the corners are rounded a little
    assert resample(item, 40)["path_args"].equal(out["path_args"])  # deterministic
    assert item["path_cmd"].equal(_item(tmp_path, SQUARE_4, "sq")["path_cmd"])  # the input is not modified


@pytest.mark.parametrize("a, b", [(SQUARE_4, SQUARE_8)])
def test_the_same_outline_in_other_segments_gives_the_same_tensors(tmp_path, a, b):
    x, y = _item(tmp_path, a, "a"), _item(tmp_path, b, "b")
    assert not torch.equal(x["path_cmd"], y["path_cmd"])
    rx, ry = resample(x, 48), resample(y, 48)
    assert torch.equal(rx["path_cmd"], ry["path_cmd"])
    assert torch.allclose(rx["path_args"], ry["path_args"], atol=1e-3)


def _circle(first_degrees: float) -> str:
    """A circle (centre (50, 50), radius 40) in four quarter cubics, the first vertex at this angle."""
    c, r = np.array([50.0, 50.0]), 40.0
    at = lambda t: c + r * np.array([np.cos(t), np.sin(t)])                  # noqa: E731
    tangent = lambda t: np.array([-np.sin(t), np.cos(t)])                    # noqa: E731
    t0 = np.radians(first_degrees)
    d = "M{:.4f} {:.4f}".format(*at(t0))
    for k in range(4):
        a, b = t0 + k * np.pi / 2, t0 + (k + 1) * np.pi / 2
        p1, p2 = at(a) + 0.5523 * r * tangent(a), at(b) - 0.5523 * r * tangent(b)
        d += " C{:.4f} {:.4f} {:.4f} {:.4f} {:.4f} {:.4f}".format(*p1, *p2, *at(b))
    return d + " Z"


def test_the_top_left_start_is_the_leftmost_point_near_the_top():
    p = np.array([[0.0, 5], [3, 0.2], [1, 0], [2, 0.1], [4, 4]])
    assert top_left_start(p, tol=0.5).tolist() == [[1, 0], [2, 0.1], [4, 4], [0, 5], [3, 0.2]]  # rolled
    assert top_left_start(p, tol=0.01)[0].tolist() == [1, 0]
    # Where an edge crosses the level left of every vertex near the top: that point, inserted.
    out = top_left_start(np.array([[0.0, 5], [1, 0], [2, 0], [3, 5]]), tol=1.0)
    assert np.allclose(out, [[0.8, 1], [1, 0], [2, 0], [3, 5], [0, 5]])
    assert top_left_start(p + [0, 9], tol=5.5)[0].tolist() == [0, 14]


def test_resampled_contours_start_where_the_outline_is_not_where_the_font_put_a_vertex(tmp_path):
    """One circle, its four vertices at the extremes in one font and at the diagonals in
    another: the canonical order starts them at different vertices (the top; the top-left
    diagonal), and so does ``start="first"``; the default top-left start gives both the same cubics."""
    x, y = _item(tmp_path, _circle(0.0), "x"), _item(tmp_path, _circle(45.0), "y")
    first = resample(x, 12, start="first"), resample(y, 12, start="first")
    assert not torch.allclose(first[0]["path_args"], first[1]["path_args"], atol=1.0)
    rx, ry = resample(x, 12), resample(y, 12)
    assert (rx["path_args"] - ry["path_args"]).abs().max() < 0.5  # box units (of 100): the dense sampling
    with pytest.raises(ValueError, match="start"):
        resample(x, 12, start="bottom")


def test_a_circle_of_four_cubics_becomes_evenly_spaced_cubics_on_it(tmp_path):
    item = _item(tmp_path, CIRCLE_4, "c")
    out = resample(item, 12)
    cmd = out["path_cmd"]
    c = out["path_args"][cmd == CMD_C].double().numpy()                       # [12, 4, 2]
    assert len(c) == 12
    centre = np.array([0.0, -100 / 120 * 10])  # (50, 50) of the 100 x 120 viewBox, in the box
    r = np.linalg.norm(c[:, 3] - centre, axis=1)
    assert r.std() / r.mean() < 1e-3
    gaps = np.linalg.norm(c[:, 3] - c[:, 0], axis=1)
    assert gaps.std() / gaps.mean() < 1e-3
    assert chamfer(_points(item), _points(out)) < 0.3  # mostly the sampling: 64 points on 4 and on 12 cubics


def test_train_with_resample_stores_it_and_eval_applies_it(tmp_path):
    data = make_glyphs(tmp_path / "glyphs", families=3)
    out = tmp_path / "run"
    r = run("train", data, "--out", out, "--resample", 32, "--epochs", 1)
    assert r.exit_code == 0, r.stderr
    assert json.loads(r.stdout)["resample"] == 32
    from svgnet.glyphs.classify import load_classifier

    assert load_classifier(out / "best.pt")[1]["extra"]["resample"] == 32
    r = run("train", data, "--out", out, "--resample", 0, "--epochs", 2, "--resume")
    assert r.exit_code == 1 and "a run of other settings" in r.stderr
    r = run("eval", data, "--checkpoint", out / "best.pt", "--json")
    assert r.exit_code == 0, r.stderr
    r = run("train", data, "--out", tmp_path / "bad", "--resample", 3)
    assert r.exit_code == 1 and "between 8 and 256" in r.stderr


def test_the_start_rule_is_stored_and_a_resumed_run_keeps_its_own(tmp_path):
    from svgnet.glyphs.classify import load_classifier

    data = make_glyphs(tmp_path / "glyphs", families=3)
    for rule in ("top-left", "first"):
        out = tmp_path / rule
        extra = [] if rule == "top-left" else ["--resample-start", rule]
        assert run("train", data, "--out", out, "--epochs", 1, *extra).exit_code == 0
        assert load_classifier(out / "best.pt")[1]["extra"]["resample_start"] == rule
        r = run("train", data, "--out", out, "--epochs", 2, "--resume")
        assert r.exit_code == 0, r.stderr
        assert load_classifier(out / "last.pt")[1]["extra"]["resample_start"] == rule
    r = run("train", data, "--out", tmp_path / "first", "--epochs", 3, "--resume", "--resample-start", "top-left")
    assert r.exit_code == 1 and "a run of other settings" in r.stderr


def _loop(points: np.ndarray, n: int = 400) -> np.ndarray:
    """The closed polygon ``points`` [k, 2] sampled at ``n`` evenly spaced points."""
    q = np.concatenate([points, points[:1]])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
    t = np.linspace(0, s[-1], n, endpoint=False)
    return np.stack([np.interp(t, s, q[:, 0]), np.interp(t, s, q[:, 1])], 1)


def test_smoothing_keeps_the_letter_and_takes_off_detail_a_few_units_wide():
    t = np.linspace(0, 2 * np.pi, 600, endpoint=False)
    circle = 30 * np.stack([np.cos(t), np.sin(t)], 1)
    r = np.linalg.norm(smooth_contour(circle, 3.0), axis=1)
    assert abs(r.mean() - (30 - 9 / 60)) < 0.02 and r.std() < 1e-3  # shrinks by about sigma^2 / (2 r)
    # A wiggle of 1 unit, 20 times around (one every 10.4 units of the wiggly length, the scale
    # of serifs and ink traps), keeps exp(-2 pi^2 sigma^2 / wavelength^2) of itself: 19 % at sigma 3.
    wiggly = (30 + np.sin(20 * t))[:, None] * np.stack([np.cos(t), np.sin(t)], 1)
    r = np.linalg.norm(smooth_contour(wiggly, 3.0), axis=1)
    assert 0.15 < (r.max() - r.min()) / 2 < 0.23
    assert len(smooth_contour(circle, 3.0)) == int(np.ceil(2 * np.pi * 30 / 0.25))  # one point per 0.25 units


def test_resample_smooths_closed_contours_only_when_asked(tmp_path):
    item = _item(tmp_path, SQUARE_4, "sq")
    sharp, soft = resample(item, 40), resample(item, 40, smooth=3.0)
    assert torch.equal(sharp["path_mask"], soft["path_mask"])  # the same two contours
    corner = (np.array([10.0, 10.0]) - [50, 60]) * 100 / 120  # the viewBox 100 x 120 in the box

    def gap(out):  # box units from the square's top-left corner to the resampled outline
        return np.linalg.norm(_points(out) - corner, axis=1).min()
    # A Gaussian of sigma cuts a right angle's corner by about sigma / sqrt(pi) = 1.7 (and the
    # cubic fit a little more).
    assert gap(sharp) < 0.5 and 1.4 < gap(soft) < 2.4
    with pytest.raises(ValueError, match="smooth"):
        resample(item, 40, smooth=-1)


def _check_stored_and_resumed(tmp_path, key: str, option: str, default: float, off: float, bad: float,
                              refusal: str):
    """Trained with the default and with ``option off``, the checkpoints store ``key``; a resume
    keeps the run's own; a resume with the other value and a ``bad`` value are refused."""
    from svgnet.glyphs.classify import load_classifier

    data = make_glyphs(tmp_path / "glyphs", families=3)
    for value, extra in ((default, []), (off, [option, off])):
        out = tmp_path / f"v{value}"
        assert run("train", data, "--out", out, "--epochs", 1, *extra).exit_code == 0
        assert load_classifier(out / "best.pt")[1]["extra"][key] == value
        r = run("train", data, "--out", out, "--epochs", 2, "--resume")
        assert r.exit_code == 0, r.stderr
        assert load_classifier(out / "last.pt")[1]["extra"][key] == value
    r = run("train", data, "--out", tmp_path / f"v{off}", "--epochs", 3, "--resume", option, default)
    assert r.exit_code == 1 and "a run of other settings" in r.stderr
    r = run("train", data, "--out", tmp_path / "bad", option, bad)
    assert r.exit_code == 1 and refusal in r.stderr
    return data


def test_the_smoothing_is_stored_and_a_resumed_run_keeps_its_own(tmp_path):
    _check_stored_and_resumed(tmp_path, "resample_smooth", "--resample-smooth", 5.0, 0.0, -1, "between 0 and 20")
    # A checkpoint from before the option read its outlines unsmoothed.
    assert Resampling.stored({"resample": 32}) == Resampling(32, "first", 0.0)
    assert Resampling.stored({"resample": None}) is None


def test_the_default_jitter_is_off_for_hundreds_of_training_families(tmp_path, monkeypatch):
    from svgnet.glyphs import resample as module
    from svgnet.glyphs.classify import load_classifier, train_classifier

    assert module.default_jitter(11) == 0.4 and module.default_jitter(99) == 0.4
    assert module.default_jitter(100) == 0.0 and module.default_jitter(374) == 0.0
    data = make_glyphs(tmp_path / "glyphs", families=3)
    lines = []
    train_classifier(data, tmp_path / "few", epochs=1, log=lines.append)
    assert load_classifier(tmp_path / "few" / "best.pt")[1]["extra"]["resample_smooth_jitter"] == 0.4
    assert not any("no smoothing jitter" in line for line in lines)
    monkeypatch.setattr(module, "JITTER_FAMILIES", 1)  # these few families stand for hundreds
    lines = []
    train_classifier(data, tmp_path / "many", epochs=1, log=lines.append)
    assert load_classifier(tmp_path / "many" / "best.pt")[1]["extra"]["resample_smooth_jitter"] == 0.0
    assert any("no smoothing jitter" in line for line in lines)
    train_classifier(data, tmp_path / "given", epochs=1, resample_smooth_jitter=0.2, log=lines.append)
    assert load_classifier(tmp_path / "given" / "best.pt")[1]["extra"]["resample_smooth_jitter"] == 0.2


class _Items(torch.utils.data.Dataset):
    def __init__(self, items):
        self.items, self.reads = items, 0

    def __len__(self):
        return len(self.items)

    def __getitem__(self, i):
        self.reads += 1
        return self.items[i]


def test_training_reads_draw_the_smoothing_from_five_levels_each_computed_once(tmp_path):
    item = _item(tmp_path, SQUARE_4, "sq")
    items = _Items([item])
    rule = Resampling(40, "top-left", 5.0)
    ds = Resampled(items, rule, jitter=0.4)
    assert ds.smooths == pytest.approx([3.0, 4.0, 5.0, 6.0, 7.0])
    torch.manual_seed(0)
    seen = [ds[0] for _ in range(60)]
    want = {s: resample(item, 40, "top-left", s) for s in ds.smooths}
    hits = {s: sum(all(torch.equal(x[k], want[s][k]) for k in want[s]) for x in seen) for s in ds.smooths}
    assert sum(hits.values()) == 60 and min(hits.values()) >= 4  # every read is one level, each level drawn
    assert items.reads == 1  # every level resampled at the first read, then kept
    # No jitter, or no smoothing to spread: every read is the rule itself.
    assert Resampled(items, rule).smooths == [5.0]
    assert Resampled(items, Resampling(40, "top-left", 0.0), jitter=0.4).smooths == [0.0]
    with pytest.raises(ValueError, match="jitter"):
        Resampled(items, rule, jitter=1.0)


@pytest.mark.parametrize("start", ["top-left", "first"])
def test_the_levels_at_once_are_each_level_alone_to_the_bit(tmp_path, start):
    # Open and closed contours, lines and cubics, a level without smoothing among them.
    d = CIRCLE_4 + " M20 20 L30 25 L35 40 " + SQUARE_8
    item = _item(tmp_path, d, "mix")
    smooths = [0.0, 3.0, 5.0, 7.0]
    levels = resample_levels(item, 32, start, smooths)
    assert len(levels) == 4
    for got, s in zip(levels, smooths):
        want = resample(item, 32, start, s)
        assert got.keys() == want.keys() and all(torch.equal(got[k], want[k]) for k in want), s
    assert not torch.equal(levels[1]["path_args"], levels[3]["path_args"])  # the smoothing does differ
    with pytest.raises(ValueError, match="smooth"):
        resample_levels(item, 32, start, [5.0, -1.0])


def test_an_offset_moves_a_contour_out_along_its_normal_whichever_way_it_runs():
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    circle = np.stack([20 * np.cos(t), 20 * np.sin(t)], 1)
    for p in (circle, circle[::-1]):
        assert np.linalg.norm(offset_contour(p, 1.5), axis=1) == pytest.approx(21.5)
        assert np.linalg.norm(offset_contour(p, -2.0), axis=1) == pytest.approx(18.0)
    square = np.array([[0.0, 0], [10, 0], [10, 10], [0, 10]])
    assert np.allclose(offset_contour(square, 0.0), square)


def test_holes_are_told_from_outer_contours_by_nesting_not_direction():
    t = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    ring = np.stack([np.cos(t), np.sin(t)], 1)
    found = [(30 * ring, True), (20 * ring, True), (10 * ring, True),  # a target: ink, hole, ink
             (30 * ring + 100, True), (5 * ring[:10], False)]             # a separate dot, an open stroke
    assert ink_sides(found).tolist() == [1.0, -1.0, 1.0, 1.0, 0.0]
    # Every contour in the canonical order runs clockwise; reversed, the answer is the same.
    assert ink_sides([(p[::-1], c) for p, c in found]).tolist() == [1.0, -1.0, 1.0, 1.0, 0.0]


def test_a_weight_offset_makes_the_strokes_bolder_or_lighter(tmp_path):
    k = 0.5523 * 15  # a ring: CIRCLE_4 (radius 40) with a hole of radius 15
    hole = (f"M65 50 C65 {50 + k} {50 + k} 65 50 65 C{50 - k} 65 35 {50 + k} 35 50 "
            f"C35 {50 - k} {50 - k} 35 50 35 C{50 + k} 35 65 {50 - k} 65 50 Z")
    item = _item(tmp_path, CIRCLE_4 + " " + hole, "ring")

    def extents(out):
        (outer, _), (hole, _) = contours(out["path_cmd"].numpy(), out["path_args"].numpy(),
                                         out["path_mask"].numpy())
        return np.ptp(outer, axis=0), np.ptp(hole, axis=0)

    (o0, h0), (o2, h2), (o_2, h_2) = (extents(resample(item, 40, weight=w)) for w in (0.0, 2.0, -2.0))
    assert o2 == pytest.approx(o0 + 4, abs=0.1) and h2 == pytest.approx(h0 - 4, abs=0.1)  # bolder: 2 + 2
    assert o_2 == pytest.approx(o0 - 4, abs=0.1) and h_2 == pytest.approx(h0 + 4, abs=0.1)
    assert torch.equal(resample(item, 40, weight=0.0)["path_args"], resample(item, 40)["path_args"])


def test_training_reads_draw_every_pair_of_smoothing_and_weight_each_computed_once(tmp_path):
    item = _item(tmp_path, SQUARE_4, "sq")
    items = _Items([item])
    ds = Resampled(items, Resampling(40, "top-left", 5.0), jitter=0.4, weight=1.5)
    assert ds.weights == pytest.approx([-1.5, -0.75, 0.0, 0.75, 1.5])
    pairs = [(s, w) for s in ds.smooths for w in ds.weights]
    levels = resample_levels(item, 40, "top-left", ds.smooths, ds.weights)
    for got, (s, w) in zip(levels, pairs):  # smoothing-major, each pair as one call
        want = resample(item, 40, "top-left", s, w)
        assert all(torch.equal(got[k], want[k]) for k in want), (s, w)
    torch.manual_seed(0)
    seen = [ds[0] for _ in range(200)]
    hits = [sum(torch.equal(x["path_args"], lv["path_args"]) for x in seen) for lv in levels]
    assert sum(hits) == 200 and min(hits) >= 1 and items.reads == 1
    assert Resampled(items, Resampling(40, "top-left", 5.0)).weights == [0.0]
    with pytest.raises(ValueError, match="weight"):
        Resampled(items, Resampling(40, "top-left", 5.0), weight=4.0)


def test_the_weight_jitter_is_stored_and_a_resumed_run_keeps_its_own(tmp_path):
    from svgnet.glyphs.classify import load_classifier

    data = _check_stored_and_resumed(tmp_path, "resample_weight_jitter", "--resample-weight-jitter", 0.0, 1.5, 4,
                                     "between 0 and 3.0 box units")
    out = tmp_path / "plain"  # without augmentation, no training jitter of any kind
    assert run("train", data, "--out", out, "--epochs", 1, "--no-augment", "--resample-weight-jitter", 1.5).exit_code == 0
    assert load_classifier(out / "best.pt")[1]["extra"]["resample_weight_jitter"] == 0.0


def test_a_kept_item_reads_back_exactly_as_resampled(tmp_path):
    item = _item(tmp_path, SQUARE_4, "sq")
    ds = Resampled(_Items([item]), Resampling(40, "top-left", 5.0))
    first, again = ds[0], ds[0]
    assert first.keys() == again.keys()
    for k in first:
        assert first[k].dtype == again[k].dtype and torch.equal(first[k], again[k]), k
    # Kept: only the two rows in use of the 32.
    assert len(ds.done[(0, 0)][1]["path_args"]) == 2


def test_the_smoothing_jitter_is_stored_and_a_resumed_run_keeps_its_own(tmp_path):
    from svgnet.glyphs.classify import load_classifier

    data = _check_stored_and_resumed(tmp_path, "resample_smooth_jitter", "--resample-smooth-jitter", 0.4, 0.0, 1,
                                     "a fraction in [0, 1)")
    # Without augmentation there is nothing to spread.
    out = tmp_path / "plain"
    assert run("train", data, "--out", out, "--epochs", 1, "--no-augment").exit_code == 0
    assert load_classifier(out / "best.pt")[1]["extra"]["resample_smooth_jitter"] == 0.0
