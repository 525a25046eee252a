"""svgnet classify --resample: outlines redrawn as evenly spaced polygons, whatever the font's segments."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from svgkit import CMD_L, CMD_M, CMD_Z
from svgnet.config import SvgConfig
from svgnet.drawings import read_svg
from svgnet.glyphs.resample import even_points, resample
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
    arrays, _ = read_svg(f, SvgConfig(max_paths=32, max_commands=16, canonical=canonical))
    return {k: torch.from_numpy(v) for k, v in arrays.items()}


def _points(item, per_segment: int = 64) -> np.ndarray:
    return sample_points(icon_geometry(item["path_cmd"].numpy(), item["path_args"].numpy(),
                                       item["path_mask"].numpy()), per_segment)


def test_even_points_are_evenly_spaced_from_the_start():
    p = np.array([[0.0, 0], [3, 0], [4, 0], [4, 4], [0, 4]])  # uneven vertices on a 4 x 4 square
    q = even_points(p, 8, closed=True)
    assert q[0].tolist() == [0.0, 0.0]
    gaps = np.linalg.norm(np.diff(np.concatenate([q, q[:1]]), axis=0), axis=1)
    assert np.allclose(gaps, 2.0)
    assert even_points(np.array([[0.0, 0], [0, 0]]), 3, closed=False).tolist() == [[0, 0]] * 3


def test_rows_follow_the_tensor_schema_and_keep_the_shape(tmp_path):
    item = _item(tmp_path, SQUARE_4, "sq")
    out = resample(item, 64)
    cmd, amask = out["path_cmd"], out["path_arg_mask"]
    assert cmd.shape == item["path_cmd"].shape and out["path_args"].shape == item["path_args"].shape
    rows = out["path_mask"].nonzero().flatten().tolist()
    assert rows == list(range(len(rows))) and len(rows) >= 5  # 64 points in rows of 16 commands
    assert (cmd[rows, 0] == CMD_M).all() and (cmd[out["path_mask"]] != CMD_L).sum() > 0
    assert int((cmd == CMD_Z).sum()) == 2  # two closed contours, each closed once
    assert (cmd == CMD_L).sum() + 2 >= 64 - 2
    used = out["path_cmd_mask"]
    assert (amask[..., 3] == used).all()  # every command has its end slot
    assert (amask[..., 0] == (used & (cmd != CMD_M))).all()  # L and Z their start, M none
    assert not amask[..., 1:3].any() and (out["path_args"][~amask] == 0).all()
    # Z closes to the contour's start, also from a continuation row.
    first_z = (cmd == CMD_Z).nonzero()[0]
    assert torch.allclose(out["path_args"][first_z[0], first_z[1], 3], out["path_args"][0, 0, 3])
    assert chamfer(_points(item), _points(out)) < 0.5  # box units (of 100): the corners are cut a little
    assert resample(item, 64)["path_args"].equal(out["path_args"])  # deterministic
    assert item["path_cmd"].equal(_item(tmp_path, SQUARE_4, "sq")["path_cmd"])  # the input is not modified


@pytest.mark.parametrize("a, b", [(SQUARE_4, SQUARE_8)])
def test_the_same_outline_in_other_segments_gives_the_same_tensors(tmp_path, a, b):
    x, y = _item(tmp_path, a, "a"), _item(tmp_path, b, "b")
    assert not torch.equal(x["path_cmd"], y["path_cmd"])
    rx, ry = resample(x, 48), resample(y, 48)
    assert torch.equal(rx["path_cmd"], ry["path_cmd"])
    assert torch.allclose(rx["path_args"], ry["path_args"], atol=1e-3)


def test_a_circle_of_four_cubics_becomes_a_regular_polygon(tmp_path):
    out = resample(_item(tmp_path, CIRCLE_4, "c"), 24)
    cmd = out["path_cmd"]
    ends = out["path_args"][..., 3, :][cmd == CMD_L].double().numpy()     # the polygon's points but the first
    assert len(ends) == 23
    centre = np.array([0.0, -100 / 120 * 10])  # (50, 50) of the 100 x 120 viewBox, in the box
    r = np.linalg.norm(ends - centre, axis=1)
    assert r.std() / r.mean() < 0.01
    gaps = np.linalg.norm(np.diff(ends, axis=0), axis=1)
    assert gaps.std() / gaps.mean() < 0.01


def test_train_with_resample_stores_it_and_eval_applies_it(tmp_path):
    data = make_glyphs(tmp_path / "glyphs", families=3)
    out = tmp_path / "run"
    r = run("train", data, "--out", out, "--resample", 32, "--epochs", 1)
    assert r.exit_code == 0, r.stderr
    assert json.loads(r.stdout)["resample"] == 32
    from svgnet.glyphs.classify import load_classifier

    assert load_classifier(out / "best.pt")[1]["extra"]["resample"] == 32
    r = run("train", data, "--out", out, "--epochs", 2, "--resume")
    assert r.exit_code == 1 and "a run of other settings" in r.stderr
    r = run("eval", data, "--checkpoint", out / "best.pt", "--json")
    assert r.exit_code == 0, r.stderr
    r = run("train", data, "--out", tmp_path / "bad", "--resample", 3)
    assert r.exit_code == 1 and "between 8 and 256" in r.stderr
