"""The command-tensor layout, splitting of long paths, quantization and the inverse."""

from __future__ import annotations

import numpy as np
import pytest

import svgkit
from svgkit.tensors import CMD_C, CMD_END, CMD_L, CMD_M, CMD_Z, SLOTS
from conftest import svg


def drawing(body: str, viewbox: str = "0 0 100 100") -> svgkit.Drawing:
    return svgkit.load(svg(body, viewbox))


def same_geometry(a: svgkit.Drawing, b: svgkit.Drawing, atol: float) -> None:
    assert len(a.paths) == len(b.paths)
    for p, q in zip(a.paths, b.paths):
        assert [s.closed for s in p.subpaths] == [s.closed for s in q.subpaths]
        for s, t in zip(p.subpaths, q.subpaths):
            assert s.kinds.tolist() == t.kinds.tolist()
            np.testing.assert_allclose(s.points, t.points, atol=atol)


def test_layout_of_one_closed_path():
    t = drawing('<path d="M10 10 L90 10 C90 50 50 90 10 90 Z"/>').to_tensors(max_paths=2, max_commands=6)
    assert t.commands.tolist() == [[CMD_M, CMD_L, CMD_C, CMD_Z, CMD_END, CMD_END], [CMD_END] * 6]
    assert t.args.dtype == np.float32 and t.args.shape == (2, 6, 4, 2)
    np.testing.assert_array_equal(t.arg_mask, SLOTS[t.commands])
    np.testing.assert_allclose(t.args[0, 0, 3], [10, 10])            # M: end slot
    np.testing.assert_allclose(t.args[0, 1, [0, 3]], [[10, 10], [90, 10]])  # L: start, end
    np.testing.assert_allclose(t.args[0, 3, [0, 3]], [[10, 90], [10, 10]])  # Z: current point -> start
    assert t.path_mask.tolist() == [True, False] and t.path_index.tolist() == [0, -1]
    assert not t.args[~t.arg_mask].any()  # unused slots are zero


def test_long_paths_split_deterministically():
    d = drawing('<path d="M0 0' + "".join(f" L{i} {i % 7}" for i in range(1, 30)) + ' Z"/><rect width="5" height="5"/>')
    t = d.to_tensors(max_paths=16, max_commands=8)
    rows = t.path_mask.sum()
    assert t.path_index[:rows].tolist() == [0, 0, 0, 0, 0, 1]
    assert t.continues[:rows].tolist() == [False, True, True, True, True, False]
    assert all(t.commands[r, 0] == CMD_M for r in range(rows))  # every row is self-contained
    again = d.to_tensors(max_paths=16, max_commands=8)
    np.testing.assert_array_equal(t.args, again.args)
    same_geometry(d, svgkit.from_tensors(t), atol=1e-5)


def test_truncation_counts_dropped_paths():
    d = drawing("".join(f'<rect x="{i}" width="1" height="1"/>' for i in range(5)))
    t = d.to_tensors(max_paths=3, max_commands=8)
    assert t.dropped_paths == 2 and t.path_index.tolist() == [0, 1, 2]


def test_quantize_normalizes_and_rounds():
    d = drawing('<path d="M0 0 L200 100 C150 20 60 80 0 100"/>', viewbox="0 0 200 100")
    t = d.to_tensors(max_paths=1, max_commands=4, quantize=256)
    used = t.args[t.arg_mask]
    assert t.args.dtype == np.int32 and used.min() >= 0 and used.max() <= 255
    assert (t.args[~t.arg_mask] == -1).all()
    back = svgkit.from_tensors(t).denormalized()
    same_geometry(d, back, atol=200 / 255)


def test_npz_round_trip_of_dict(tmp_path):
    t = drawing('<circle cx="50" cy="50" r="20"/>').to_tensors(4, 8)
    np.savez(tmp_path / "t.npz", **t.as_dict())
    loaded = svgkit.CommandTensors.from_dict(np.load(tmp_path / "t.npz"))
    same_geometry(svgkit.from_tensors(t), svgkit.from_tensors(loaded), atol=0)


def test_bad_sizes_raise_input_error():
    with pytest.raises(svgkit.InputError):
        drawing('<rect width="1" height="1"/>').to_tensors(max_paths=0)


def test_coordinates_beyond_float32_are_an_error_not_inf():
    d = drawing('<path d="M0 0 L1e300 0"/>')
    with pytest.raises(svgkit.InputError, match="float32"):
        d.to_tensors(2, 4)
    t = d.to_tensors(2, 4, quantize=16)  # normalized first: fine
    assert t.args.max() == 15
