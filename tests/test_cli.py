"""The svgkit command: parse, normalize, render, tensorize; bad files never stop a batch."""

from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from cli.svgkit import main
from conftest import FIXTURES, svg

GOOD = svg('<rect id="r" width="50" height="40" fill="green"/>')


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def batch_dir(tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    (d / "a.svg").write_text(GOOD)
    (d / "b.svg").write_text("<svg broken")
    (d / "c.svg").write_text(svg('<circle r="5" cx="5" cy="5"/>'))
    return d


def test_parse_summary_and_json(tmp_path):
    f = tmp_path / "x.svg"
    f.write_text(GOOD)
    r = run("parse", f)
    assert r.exit_code == 0 and "1 paths, 3 segments" in r.output
    r = run("parse", "--json", f)
    obj = json.loads(r.output.splitlines()[0])
    assert obj["paths"][0]["id"] == "r" and obj["paths"][0]["subpaths"][0]["commands"][0] == ["L", 50.0, 0.0]
    assert obj["viewbox"] == [0, 0, 100, 100]


def test_batch_reports_bad_file_and_finishes_the_rest(tmp_path):
    d = batch_dir(tmp_path)
    r = run("parse", d)
    assert r.exit_code == 1
    assert "error:" in r.output and "b.svg" in r.output and "not well-formed" in r.output
    assert "Traceback" not in r.output
    assert "2 parsed, 1 failed" in r.output


def test_normalize_folder_and_single_file(tmp_path):
    d = batch_dir(tmp_path)
    out = tmp_path / "out"
    r = run("normalize", d, "-o", out)
    assert r.exit_code == 1
    assert sorted(p.name for p in out.iterdir()) == ["a.svg", "c.svg"]  # nothing half-written
    one = tmp_path / "one.svg"
    assert run("normalize", FIXTURES / "use-symbol.svg", "-o", one).exit_code == 0
    assert one.read_text() == (FIXTURES / "use-symbol.normalized.svg").read_text()


def test_render_writes_png(tmp_path):
    out = tmp_path / "x.png"
    r = run("render", FIXTURES / "css-cascade.svg", "-o", out, "--size", "64")
    assert r.exit_code == 0 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = run("render", tmp_path / "missing.svg", "-o", out)
    assert r.exit_code == 1 and "missing.svg" in r.output and "Traceback" not in r.output


def test_render_never_reads_local_files(tmp_path):
    from conftest import pixels

    secret = tmp_path / "secret.png"
    secret.write_bytes((FIXTURES / "css-cascade.svg").read_bytes())
    evil = svg(f'<image href="file://{secret}" width="100" height="100"/>')
    assert (pixels(evil) == 255).all()  # nothing drawn


def test_tensorize_folder(tmp_path):
    d = batch_dir(tmp_path)
    out = tmp_path / "t.npz"
    report = tmp_path / "report.json"
    r = run("tensorize", d, "-o", out, "--max-paths", 4, "--max-commands", 8, "--report", report)
    assert r.exit_code == 1 and "2 tensorized, 1 failed" in r.output
    z = np.load(out)
    assert z["commands"].shape == (2, 4, 8) and z["args"].shape == (2, 4, 8, 4, 2)
    assert [s.endswith(n) for s, n in zip(z["files"], ["a.svg", "c.svg"])] == [True, True]
    assert json.loads(report.read_text())["failed"][0][0].endswith("b.svg")


def test_missing_input_is_a_clean_error(tmp_path):
    r = run("parse", tmp_path / "nothing-here")
    assert r.exit_code == 1 and "no such file" in r.output


def test_written_files_get_ordinary_permissions(tmp_path):
    import os

    from svgkit.files import write_atomic

    write_atomic(tmp_path / "x.svg", "<svg/>")
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "x.svg").stat().st_mode & 0o777 == 0o666 & ~umask
