"""Any SVG -> scene-encoder tensors (svgnet.drawings) and the cache over SVG datasets."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import svgkit
from svgnet.cache import CachedSamples, build_cache
from svgnet.config import SvgConfig
from svgnet.drawings import DRAWINGS, read_svg, svg_fields

ROOT = Path(__file__).resolve().parents[1]
ICON = ROOT / "examples" / "svg" / "icon-arcs.svg"

GLYPH = """<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 50 100" data-char="{c}"
  data-font-family="{fam}" data-font-style="Regular"><path d="M10 90 L25 10 L40 90 Z"/></svg>"""


def test_read_svg_shapes_range_and_info(tmp_path):
    cfg = SvgConfig()
    f = tmp_path / "a.svg"
    f.write_text(GLYPH.format(c="A", fam="Test Sans"))
    arrays, info, _ = read_svg(f, cfg)
    fields = svg_fields(cfg)
    assert set(arrays) == set(fields)
    for k, (shape, dt) in fields.items():
        assert arrays[k].shape == shape and arrays[k].dtype == dt, k
    assert info == {"char": "A", "font-family": "Test Sans", "font-style": "Regular"}
    used = arrays["path_args"][arrays["path_arg_mask"]]
    # viewBox 50 x 100 into the 100-box centred on the origin: scale 1, x shifted by 25.
    assert used[:, 0].min() == pytest.approx(-15) and used[:, 0].max() == pytest.approx(15)
    assert used[:, 1].min() == pytest.approx(-40) and used[:, 1].max() == pytest.approx(40)
    assert arrays["path_cmd"][0, :5].tolist() == [0, 1, 1, 3, 4]  # M L L Z END
    assert arrays["path_mask"].sum() == 1


def test_read_svg_matches_svgkit_tensors_of_the_normalized_drawing():
    cfg = SvgConfig(max_paths=16, max_commands=16)
    arrays, _, _ = read_svg(ICON, cfg)
    d = svgkit.load(ICON).normalized(box=cfg.box)
    t = d.to_tensors(max_paths=16, max_commands=16)
    assert np.array_equal(arrays["path_cmd"], t.commands.astype(np.int64))
    got = arrays["path_args"][arrays["path_arg_mask"]]
    assert np.allclose(got, t.args[t.arg_mask] - cfg.box / 2, atol=1e-4)


def test_raster_is_ink_of_the_shape(tmp_path):
    f = tmp_path / "sq.svg"
    f.write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10">'
                 '<rect x="0" y="0" width="5" height="10" fill="red" opacity="0.3"/></svg>')
    arrays, _, _ = read_svg(f, SvgConfig(raster=16))
    r = arrays["raster"]
    assert r.shape == (1, 16, 16) and r.dtype == np.uint8
    assert r[0, :, :8].min() > 200 and r[0, :, 8:].max() < 20  # full ink whatever the colour


def test_no_geometry_is_an_error_naming_the_file(tmp_path):
    f = tmp_path / "empty.svg"
    f.write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10"><text>hi</text></svg>')
    with pytest.raises(svgkit.InputError, match="empty.svg: no geometry"):
        read_svg(f, SvgConfig())


def test_cache_of_svg_files_keeps_info_and_skips_bad_files(tmp_path):
    for c in "AB":
        (tmp_path / f"{c}.svg").write_text(GLYPH.format(c=c, fam="F1"))
    (tmp_path / "bad.svg").write_text("<svg")
    (tmp_path / "empty.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 1 1"/>')
    cfg = SvgConfig(raster=8)
    ds = CachedSamples(tmp_path, DRAWINGS, cfg)
    assert len(ds) == 2
    assert [ds.about(i)["info"]["char"] for i in range(2)] == ["A", "B"]
    assert {Path(f).name for f, _ in ds.failures} == {"bad.svg", "empty.svg"}
    item = ds[0]
    assert item["path_cmd"].dtype.is_floating_point is False and tuple(item["raster"].shape) == (1, 8, 8)
    again = build_cache(tmp_path, DRAWINGS, cfg)
    assert again.parsed_files == [] and again.about[1]["info"]["char"] == "B"  # reused, labels kept
    with pytest.raises(TypeError):
        ds.meta(0)


def test_checkpoint_keeps_an_svg_data_config(tmp_path):
    import torch

    from svgnet.engine import checkpoint
    from svgnet.config import ModelConfig

    cfg = SvgConfig(max_paths=4, raster=8)
    checkpoint.save(tmp_path / "c.pt", model=torch.nn.Linear(2, 2), model_config=ModelConfig(), data_config=cfg,
                    extra={"classes": "AB"})
    state = checkpoint.load(tmp_path / "c.pt")
    assert state["data_config"] == cfg and state["extra"]["classes"] == "AB"


def test_canonical_option_gives_one_sequence_for_two_drawing_orders(tmp_path):
    a, b = tmp_path / "a.svg", tmp_path / "b.svg"
    a.write_text(GLYPH.format(c="A", fam="F").replace("M10 90 L25 10 L40 90 Z", "M10 90 L25 10 L40 90 Z"))
    b.write_text(GLYPH.format(c="A", fam="G").replace("M10 90 L25 10 L40 90 Z", "M25 10 L10 90 L40 90 Z"))
    plain = [read_svg(f, SvgConfig())[0] for f in (a, b)]
    canon = [read_svg(f, SvgConfig(canonical=True))[0] for f in (a, b)]
    assert not np.allclose(plain[0]["path_args"], plain[1]["path_args"])
    assert np.array_equal(canon[0]["path_cmd"], canon[1]["path_cmd"])
    assert np.allclose(canon[0]["path_args"], canon[1]["path_args"])
    assert SvgConfig().cache_key() != SvgConfig(canonical=True).cache_key()


def test_caches_built_before_the_size_notes_are_not_reused():
    """Their manifests cannot say which drawings lost contours to the rows, so the key moved on."""
    import hashlib
    import json
    from dataclasses import asdict
    before = "svg-" + hashlib.sha256(json.dumps(asdict(SvgConfig()), sort_keys=True).encode()).hexdigest()[:12]
    assert SvgConfig().cache_key() != before and SvgConfig().cache_key().startswith("svg-")
