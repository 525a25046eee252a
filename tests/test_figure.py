"""Scene figures (svgkit.scenes.figure): structure of the SVG, pixels of its rendering, the PNG path."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from lxml import etree

import svgkit
from conftest import pixels
from svgkit.scenes import scene as sc
from svgkit.scenes.figure import figure_svg, figure_window, render_scene, scale_bar_length

HEADING = math.radians(30.0)
BASE = np.array([1000.0, 2000.0])
U = np.array([math.cos(HEADING), math.sin(HEADING)])   # along the road (city frame)
N = np.array([-math.sin(HEADING), math.cos(HEADING)])  # to its left
T = np.round(np.arange(50) * 0.1, 10)

FOCAL_RGB = (0x1c, 0x7e, 0xd6)
TRUTH_RGB = (0xe0, 0x31, 0x31)
PRED_RGB = [(0xf0, 0x8c, 0x00), (0xae, 0x3e, 0xc9), (0x10, 0x98, 0xad)]


def road(s, d=0.0):
    """City point(s) at arclength s along the road and lateral offset d (left positive)."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    return BASE + s[:, None] * U + np.asarray(d, dtype=float).reshape(-1, 1) * N


def line(s0, s1, d, n=25):
    return road(np.linspace(s0, s1, n), np.full(n, d))


def make_scene(predictions: bool = False, attention: bool = False) -> sc.Scene:
    """A straight 3-lane road heading 30 deg in the city frame, a crossing lane, a crosswalk;
    the focal agent drives 1 m per frame along the middle lane (20 observed + 30 future)."""
    s = np.arange(50) - 19.0
    focal_xy = road(s, np.where(s > 0, 0.04 * s, 0.0))  # drifts a little left in the future
    tracks = [
        sc.Track("focal", "vehicle", "focal", T.copy(), focal_xy, 20),
        sc.Track("av", "vehicle", "av", T.copy(), road(np.arange(50) * 0.9 - 38.0, 0.0), 20),
        sc.Track("a1", "vehicle", "other", T.copy(), road(np.arange(50) * 0.7 + 4.0, 3.5), 20),
        sc.Track("a2", "vehicle", "other", T.copy(), road(np.full(50, 26.75), np.arange(50) * 0.6 - 30.0), 20),
    ]
    m = [
        sc.MapElement("da0", "drivable_area", np.concatenate([line(-70, 70, -5.25, 2), line(70, -70, 5.25, 2)]),
                      closed=True),
        sc.MapElement("da1", "drivable_area", np.array([road(21.5, -60)[0], road(28.5, -60)[0],
                                                        road(28.5, 60)[0], road(21.5, 60)[0]]), closed=True),
        sc.MapElement("cw0", "crosswalk", np.array([road(16, -5.25)[0], road(19, -5.25)[0],
                                                    road(19, 5.25)[0], road(16, 5.25)[0]]), closed=True),
    ]
    for i, d in enumerate((-5.25, -1.75, 1.75, 5.25)):
        m.append(sc.MapElement(f"b{i}", "boundary", line(-70, 70, d)))
    lanes = {"L0": 0.0, "L1": 3.5, "L2": -3.5}
    weights = {"L0": 0.9, "L1": 0.05, "L2": 1.0, "L3": 0.5}
    for lid, d in lanes.items():
        m.append(sc.MapElement(lid, "centerline", line(-70, 70, d), attention=weights[lid] if attention else None))
    cross = np.array([road(25.0, d)[0] for d in np.linspace(-60, 60, 25)])
    m.append(sc.MapElement("L3", "centerline", cross, attention=weights["L3"] if attention else None))
    scene = sc.Scene("synthetic-0001", "argoverse2", "PIT", 20, T.copy(), tracks, m,
                     origin=tuple(BASE), heading=HEADING, radius=60.0)
    if predictions:
        h = np.arange(1, 31, dtype=float)
        straight = road(h, np.zeros(30))
        left = road(h, 3.5 * np.clip(h / 20.0, 0, 1))
        turn = road(np.minimum(h, 25.0), np.zeros(30)) - np.maximum(h - 25.0, 0)[:, None] * N * 2.0
        scene.predictions = sc.Prediction(np.stack([straight, left, turn]), np.array([0.62, 0.28, 0.10]), "test")
    if attention:
        scene.attention = {"av": 0.2, "a1": 0.8, "a2": 0.1}
    return scene


# -- helpers --------------------------------------------------------------------------------

def color_mask(img: np.ndarray, rgb, tol: int = 40) -> np.ndarray:
    return (np.abs(img.astype(int) - np.array(rgb)).max(axis=-1) <= tol)


def overlay_mask(svg_text: str, size: int) -> np.ndarray:
    """True on the legend box's pixels (its swatches use every color)."""
    root = etree.fromstring(svg_text.encode())
    ns = {"s": "http://www.w3.org/2000/svg"}
    g = root.find(".//s:g[@id='legend']", ns)
    tx, ty = (float(v) for v in re.findall(r"[-\d.]+", g.get("transform")))
    rect = g.find("s:rect", ns)
    w, h = float(rect.get("width")), float(rect.get("height"))
    mask = np.zeros((size, size), dtype=bool)
    mask[max(0, int(ty) - 2): int(ty + h) + 3, max(0, int(tx) - 2): int(tx + w) + 3] = True
    return mask


def to_px(svg_text: str, scene: sc.Scene, city_xy: np.ndarray, size: int) -> np.ndarray:
    vx, vy, vw, _ = svgkit.load(svg_text).viewbox
    xy = scene.city_to_svg.apply(np.atleast_2d(city_xy))
    return (xy - (vx, vy)) / vw * size


def patch(img: np.ndarray, p, r: int = 3) -> np.ndarray:
    x, y = int(round(p[0])), int(round(p[1]))
    return img[max(0, y - r): y + r + 1, max(0, x - r): x + r + 1]


SIZE = 400


# -- structure ------------------------------------------------------------------------------

def test_figure_is_an_svg_with_legend_scale_bar_and_caption():
    scene = make_scene(predictions=True)
    text = figure_svg(scene, size=800, title="Scene 1")
    root = etree.fromstring(text.encode())
    assert root.tag == "{http://www.w3.org/2000/svg}svg" and root.get("width") == "800"
    d = svgkit.load(text)
    assert not sc.is_scene(d)  # a figure is not a scene file
    assert len(d.paths) > 20
    words = " ".join(t.text or "" for t in root.iter("{http://www.w3.org/2000/svg}text"))
    for label in ("focal history", "ground truth", "predictions (K=3)", "other agents", "AV", "lanes",
                  "0.62", "0.28", "0.10", "PIT", "synthetic-0001", "Scene 1"):
        assert label in words, label
    bar = root.find(".//{http://www.w3.org/2000/svg}g[@id='scale-bar']")
    length = bar.get("data-length-m")
    assert f"{length} m" in words and float(length) in (10.0, 20.0)
    assert root.get("font-family") is None and 'font-family="sans-serif"' in text
    # The window is a square around the focal agent, in the scene's SVG frame (metres).
    vx, vy, vw, vh = d.viewbox
    assert vw == vh >= 60 and vx < -19 < 30 < vx + vw and vy < 0 < vy + vh


def test_window_and_scale_bar_choice():
    scene = make_scene()
    w = figure_window(scene, 800)
    assert w.side == pytest.approx(49.0 + 2 * 8.0)  # 49 m of history + future, 8 m margins
    assert w.side >= 60 and w.x0 < -19 and w.x0 + w.side > 30
    assert [scale_bar_length(s) for s in (40, 60, 100, 300)] == [10, 10, 25, 50]
    no_future = figure_window(scene, 800, show_future=False)
    assert no_future.side == 60 and no_future.x0 + no_future.side < 30


def test_single_mode_and_no_future():
    scene = make_scene(predictions=True)
    scene.predictions = sc.Prediction(scene.predictions.xy[:1], np.array([1.0]))
    text = figure_svg(scene, show_future=False)
    assert ">prediction<" in text and ">1.00<" in text and "ground truth" not in text
    svgkit.load(text)


# -- pixels ---------------------------------------------------------------------------------

def test_pixels_history_truth_and_predictions():
    scene = make_scene()
    text = figure_svg(scene, size=SIZE)
    img = pixels(text, SIZE)
    keep = ~overlay_mask(text, SIZE)
    blue = color_mask(img, FOCAL_RGB) & keep
    red = color_mask(img, TRUTH_RGB) & keep
    assert blue.sum() > 100 and red.sum() > 50
    by, bx = np.argwhere(blue).mean(axis=0)
    ry, rx = np.argwhere(red).mean(axis=0)
    assert 0.15 * SIZE < bx < 0.5 * SIZE and abs(by - SIZE / 2) < 0.15 * SIZE  # centre-left
    assert rx > bx + 0.15 * SIZE and abs(ry - SIZE / 2) < 0.15 * SIZE  # ahead: to the right
    for rgb in PRED_RGB:
        assert not color_mask(img, rgb, 30).any()

    scene = make_scene(predictions=True)
    text = figure_svg(scene, size=SIZE)
    img = pixels(text, SIZE)
    keep = ~overlay_mask(text, SIZE)
    for k, rgb in enumerate(PRED_RGB):  # colors by probability rank; each mode near its end
        mode = color_mask(img, rgb, 30) & keep
        assert mode.sum() > 20, k
        end = to_px(text, scene, scene.predictions.xy[k][-3], SIZE)[0]
        assert color_mask(patch(img, end, 4), rgb, 30).any(), k


def test_pixels_attention_fades_low_weight_lanes():
    scene = make_scene(attention=True)
    text = figure_svg(scene, size=SIZE)
    assert "attention (low" in text
    img = pixels(text, SIZE).astype(int).sum(axis=-1)  # darkness: lower is darker
    high = to_px(text, scene, road(-22.0, -3.5), SIZE)[0]  # L2, weight 1.0
    low = to_px(text, scene, road(-22.0, 3.5), SIZE)[0]    # L1, weight 0.05 -> the floor
    road_px = to_px(text, scene, road(-22.0, 2.6), SIZE)[0]  # between lines: drivable area
    dark_high, dark_low, bg = patch(img, high).min(), patch(img, low).min(), patch(img, road_px, 1).min()
    assert dark_high < dark_low - 200  # much darker
    assert dark_low < bg  # still faintly visible

    # Agents too: a1 (0.8) is drawn stronger than a2 (0.1).
    a1 = to_px(text, scene, scene.tracks[2].xy[10], SIZE)[0]
    a2 = to_px(text, scene, scene.tracks[3].xy[10], SIZE)[0]
    assert patch(img, a1, 2).min() < patch(img, a2, 2).min() - 100

    plain = pixels(figure_svg(make_scene(), size=SIZE), SIZE).astype(int).sum(axis=-1)
    assert patch(plain, high).min() == pytest.approx(patch(plain, low).min(), abs=40)  # same without attention


# -- PNG ------------------------------------------------------------------------------------

def test_render_scene_writes_png(tmp_path):
    src, png = tmp_path / "scene.svg", tmp_path / "out" / "scene.png"
    sc.write(make_scene(predictions=True, attention=True), src)
    render_scene(src, png, size=300)
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    import cairocffi
    import io

    surf = cairocffi.ImageSurface.create_from_png(io.BytesIO(data))
    assert (surf.get_width(), surf.get_height()) == (300, 300)
    assert not list(tmp_path.joinpath("out").glob(".*.tmp"))


def test_sparse_and_degenerate_scenes_still_draw():
    """Centerlines only (Argoverse 1), no other agents, one observed frame, no future, a NaN probability."""
    scene = make_scene(predictions=True)
    scene.map = [m for m in scene.map if m.kind == "centerline"]
    focal = scene.focal
    focal.xy, focal.timestamps, focal.observed = focal.xy[19:20], focal.timestamps[19:20], 1
    scene.tracks = [focal]
    scene.predictions.probabilities = np.array([0.5, np.nan, 0.2])
    scene.scene_id, scene.city = 'a"b<&>', "X&Y"  # dataset text is escaped
    text = figure_svg(scene, size=300, title="A & <B>")
    d = svgkit.load(text)
    assert d.viewbox[2] == 60 and "other agents" not in text and "ground truth" not in text
    words = [t.text for t in etree.fromstring(text.encode()).iter("{http://www.w3.org/2000/svg}text")]
    assert "0.50" in words and "0.20" in words and not any("nan" in w for w in words)
    img = pixels(text, 300)
    assert color_mask(img, FOCAL_RGB).sum() > 20  # the current-position marker


def test_others_future_is_optional():
    scene = make_scene()
    plain, faint = figure_svg(scene), figure_svg(scene, others_future=True)
    assert faint.count("<path") > plain.count("<path") and 'stroke-opacity="0.35"' in faint
