"""svgkit.scenes.track_table: the table built from a FlatDrawing's number buffer is the one
built from from_drawing's Tracks (the reference), for real scenes and for files whose track
parts come in unusual orders; what the fast table does not read goes through from_drawing."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import svgkit
from svgkit import accel, scenes

pytestmark = pytest.mark.skipif(accel.core is None, reason=f"svgkit runs {accel.DESCRIPTION}")


@pytest.fixture
def scene_files(converted_av1) -> list[Path]:
    return converted_av1


def _tables(path: Path, future: bool):
    flat = svgkit.flatten(path, numeric=scenes.TRACK_NUMBERS)
    assert flat is not None
    ref = scenes.track_table(svgkit.load(path), future)  # a Drawing: through from_drawing's Tracks
    return scenes.track_table(flat, future), ref


def _same(a: scenes.TrackTable, b: scenes.TrackTable) -> None:
    assert a.ids == b.ids and a.roles == b.roles
    for k in ("track", "timestamps", "xy"):
        x, y = getattr(a, k), getattr(b, k)
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), k


@pytest.mark.parametrize("future", [True, False])
def test_real_scenes(scene_files, future):
    for p in scene_files:
        _same(*_tables(p, future))


def _agent_paths(text: str) -> list[str]:
    return re.findall(r'<path class="agent [^>]*/>', text)


def test_parts_in_unusual_orders(scene_files, tmp_path):
    text = scene_files[0].read_text()
    parts = _agent_paths(text)
    obs = [p for p in parts if "agent observed" in p]
    fut = [p for p in parts if "agent future" in p]
    assert obs and fut
    # Every future part before every observed part, then a track's observed part twice.
    body = "".join(fut) + "".join(obs) + obs[0]
    start = text.index(parts[0])
    end = text.index(parts[-1]) + len(parts[-1])
    odd = tmp_path / "odd.svg"
    odd.write_text(text[:start] + body + text[end:])
    for future in (True, False):
        _same(*_tables(odd, future))


def test_what_the_fast_table_leaves_to_from_drawing(scene_files, tmp_path):
    text = scene_files[0].read_text()
    first = _agent_paths(text)[0]
    cases = {
        "attention": first.replace("<path ", '<path data-attention="0.5" ', 1),
        "no-timestamps": re.sub(r' data-timestamps="[^"]*"', "", first),
        "odd-xy": re.sub(r'(data-city-xy="[^"]*)"', r'\1 7"', first),
        "no-track-id": re.sub(r' data-track-id="[^"]*"', "", first),
    }
    for name, edited in cases.items():
        p = tmp_path / f"{name}.svg"
        p.write_text(text.replace(first, edited, 1))
        flat = svgkit.flatten(p, numeric=scenes.TRACK_NUMBERS)
        assert flat is not None
        try:
            want = scenes.track_table(svgkit.load(p), True)
        except svgkit.InputError as e:
            with pytest.raises(svgkit.InputError) as got:
                scenes.track_table(flat, True)
            assert str(got.value) == str(e), name
        else:
            _same(scenes.track_table(flat, True), want)


def test_no_tracks():
    d = svgkit.flatten(b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 1 1"/>', numeric=scenes.TRACK_NUMBERS)
    t = scenes.track_table(d, True)
    assert t.ids == [] and t.timestamps.shape == (0,) and t.xy.shape == (0, 2) and t.track.dtype == np.int64


def _compiled_and_reference(flat, future: bool):
    from svgkit.scenes import scene as scene_module

    return scene_module._flat_track_table(flat, future), scene_module._flat_track_table_reference(flat, future)


def test_the_compiled_loop_is_the_python_one(scene_files, tmp_path):
    """track_table_flat (svgkit/_tracks.c) answers what the Python loop over the flat lists
    answers, table for table, and None where it is None."""
    text = scene_files[0].read_text()
    parts = _agent_paths(text)
    first = parts[0]
    start, end = text.index(parts[0]), text.index(parts[-1]) + len(parts[-1])
    edits = {
        "as-is": text,
        "odd-order": text[:start] + "".join(p for p in parts if "agent future" in p)
        + "".join(p for p in parts if "agent observed" in p) + parts[0] + text[end:],
        "attention": text.replace(first, first.replace("<path ", '<path data-attention="0.5" ', 1), 1),
        "odd-xy": text.replace(first, re.sub(r'(data-city-xy="[^"]*)"', r'\1 7"', first), 1),
        "non-digit-observed": text.replace(first, re.sub(r'data-observed="[^"]*"', 'data-observed="2x"', first), 1),
        "no-role": text.replace(first, re.sub(r' data-role="[^"]*"', "", first), 1),
    }
    for name, edited in edits.items():
        p = tmp_path / f"{name}.svg"
        p.write_text(edited)
        flat = svgkit.flatten(p, numeric=scenes.TRACK_NUMBERS)
        for future in (True, False):
            got, want = _compiled_and_reference(flat, future)
            assert (got is None) == (want is None), name
            if want is not None:
                _same(got, want)
    for p in scene_files[1:]:
        _same(*_compiled_and_reference(svgkit.flatten(p, numeric=scenes.TRACK_NUMBERS), True))


def test_a_non_ascii_digit_goes_to_the_reference(scene_files, tmp_path):
    """'²'.isdigit() is True in Python: the compiled loop leaves such a value to from_drawing."""
    text = scene_files[0].read_text()
    first = _agent_paths(text)[0]
    p = tmp_path / "sup.svg"
    p.write_text(text.replace(first, re.sub(r'data-observed="[^"]*"', 'data-observed="2\u00b2"', first), 1),
                 encoding="utf-8")
    flat = svgkit.flatten(p, numeric=scenes.TRACK_NUMBERS)
    if flat is None:  # outside the flat subset: load reads it
        return
    got, _ = _compiled_and_reference(flat, True)
    assert got is None
    with pytest.raises(Exception) as want:
        scenes.track_table(svgkit.load(p), True)
    with pytest.raises(type(want.value)):
        scenes.track_table(flat, True)
