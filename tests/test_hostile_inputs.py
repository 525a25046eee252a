"""Hostile inputs to the svgkit batch commands (issue 10: nothing lost, nothing poisoned).

One table: each case builds its bad input (and good files beside it) in ``tmp_path`` and
states what the command must do. For every case the test checks

- the exit code;
- one ``error: FILE: reason`` line per failed input, naming the right file (the map, the
  output, the folder... not just the input that was being worked on);
- no traceback, and no raw control characters (terminal escape sequences) in the output;
- no temporary or partial files, outputs that must not change are unchanged, and the good
  files of the same batch are still processed.

Argoverse 1 data is the test data of conftest (``AV1``, tests/fixtures/argoverse1).
"""

from __future__ import annotations

import collections
import json
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import pytest
from click.testing import CliRunner
from lxml import etree

from cli.svgkit import main
from conftest import AV1, FIXTURES, svg

SAMPLE = AV1 / "forecasting_sample" / "data"
CENTERLINES = AV1 / "derived_city_centerlines"
FONTS = FIXTURES / "fonts"
GOOD = svg('<rect width="50" height="40" fill="green"/>')

needs_av1 = pytest.mark.skipif(not SAMPLE.is_dir(), reason="Argoverse 1 sample data not present")


@dataclass
class Case:
    """What one command run must give. Paths are absolute, under the test's tmp_path."""

    args: list
    code: int
    blame: list = field(default_factory=list)      # one entry per expected error line: the file it names first
    made: list = field(default_factory=list)       # outputs that must exist (SVGs must parse)
    not_made: list = field(default_factory=list)   # outputs that must not exist
    keep: list = field(default_factory=list)       # files or folders that must not change
    says: list = field(default_factory=list)       # text the output must contain
    check: Callable[[], None] | None = None        # more checks after the run


CASES: dict[str, Callable[[Path], Case]] = {}


def case(fn: Callable[[Path], Case]) -> Callable[[Path], Case]:
    CASES[fn.__name__] = fn
    return fn


# -- helpers ------------------------------------------------------------------------------------

def city_of(csv: Path) -> str:
    return csv.read_text().splitlines()[1].rsplit(",", 1)[1]


def av1_src(tmp: Path, names: list[str], maps: dict[str, str | bytes | None] | None = None) -> Path:
    """SRC/data/<name>.csv copied from the sample, SRC/map_files with the centerline maps;
    ``maps`` replaces a city's map file text (None: leave the city out)."""
    src = tmp / "src"
    (src / "data").mkdir(parents=True)
    for n in names:
        shutil.copy(SAMPLE / f"{n}.csv", src / "data" / f"{n}.csv")
    (src / "map_files").mkdir()
    for p in sorted(CENTERLINES.glob("*_lane_centerlines.json")):
        city = p.name.split("_")[0]
        content = (maps or {}).get(city, ...)
        if content is None:
            continue
        if content is ...:
            shutil.copy(p, src / "map_files" / p.name)
        else:
            (src / "map_files" / p.name).write_bytes(content.encode() if isinstance(content, str) else content)
    return src


def pit_map() -> Path:
    return next(CENTERLINES.glob("PIT_*_lane_centerlines.json"))


def rewrite_csv(path: Path, fn: Callable[[list[str]], list[str] | None]) -> None:
    """Apply ``fn`` to each data row (split on commas); None drops the row."""
    lines = path.read_text().splitlines()
    rows = [fn(line.split(",")) for line in lines[1:]]
    path.write_text("\n".join([lines[0], *(",".join(r) for r in rows if r is not None)]) + "\n")


def out_svg(tmp: Path, name: str) -> Path:
    return tmp / "out" / "data" / f"{name}.svg"


def convert_args(src: Path, tmp: Path, *more) -> list:
    return ["convert", "argoverse", src, tmp / "out", "--workers", "2", *more]


def snapshot(p: Path):
    if p.is_dir():
        return sorted((str(q.relative_to(p)), q.read_bytes() if q.is_file() else None) for q in p.rglob("*"))
    return p.read_bytes() if p.exists() else None


# -- convert argoverse --------------------------------------------------------------------------

@case
def convert_corrupt_map_of_a_city_not_needed(tmp):
    mia = [n for n in ("2645", "3828", "4791")]
    assert all(city_of(SAMPLE / f"{n}.csv") == "MIA" for n in mia)
    src = av1_src(tmp, mia, maps={"PIT": "{this is not json"})
    return Case(convert_args(src, tmp), 0, made=[out_svg(tmp, n) for n in mia])


@case
def convert_corrupt_map_of_a_needed_city(tmp):
    src = av1_src(tmp, ["2645", "3700", "3861"], maps={"PIT": b"\x00\x01 not json \x1b[31m"})
    bad = src / "map_files" / pit_map().name
    return Case(convert_args(src, tmp), 1, blame=[bad, bad], made=[out_svg(tmp, "2645")],
                not_made=[out_svg(tmp, "3700"), out_svg(tmp, "3861")],
                says=["not a lane centerline JSON", "needed by", "3700.csv", "3861.csv"])


@case
def convert_nan_inside_a_map(tmp):
    j = json.loads(pit_map().read_text())
    lane = next(iter(j["lanes"]))
    j["lanes"][lane][0] = [float("nan"), 1.0]
    src = av1_src(tmp, ["2645", "3700"], maps={"PIT": json.dumps(j)})
    bad = src / "map_files" / pit_map().name
    return Case(convert_args(src, tmp), 1, blame=[bad], made=[out_svg(tmp, "2645")],
                not_made=[out_svg(tmp, "3700")], says=["non-finite", f"lane {lane}"])


@case
def convert_missing_map_of_one_city(tmp):
    src = av1_src(tmp, ["2645", "3700"], maps={"PIT": None})
    return Case(convert_args(src, tmp), 1, blame=[src / "data" / "3700.csv"], made=[out_svg(tmp, "2645")],
                says=["no map for city 'PIT'"])


@case
def convert_no_maps_at_all(tmp):
    src = av1_src(tmp, ["2645"], maps={"PIT": None, "MIA": None})
    return Case(convert_args(src, tmp), 1, blame=[src], not_made=[out_svg(tmp, "2645")],
                says=["no Argoverse 1 city maps"])


@case
def convert_sequence_cut_short(tmp):
    src = av1_src(tmp, ["2645", "3828"])
    csv = src / "data" / "3828.csv"
    stamps = sorted({float(line.split(",")[0]) for line in csv.read_text().splitlines()[1:]})
    keep = set(stamps[:35])
    rewrite_csv(csv, lambda r: r if float(r[0]) in keep else None)
    return Case(convert_args(src, tmp), 1, blame=[csv], made=[out_svg(tmp, "2645")],
                not_made=[out_svg(tmp, "3828")], says=["35 frames", "wrong horizon"])


@case
def convert_agent_without_its_whole_future(tmp):
    src = av1_src(tmp, ["2645", "3828"])
    csv = src / "data" / "3828.csv"
    stamps = sorted({float(line.split(",")[0]) for line in csv.read_text().splitlines()[1:]})
    late = set(stamps[40:])
    rewrite_csv(csv, lambda r: None if r[2] == "AGENT" and float(r[0]) in late else r)
    return Case(convert_args(src, tmp), 1, blame=[csv], made=[out_svg(tmp, "2645")],
                not_made=[out_svg(tmp, "3828")], says=["20 of 30 future frames"])


@case
def convert_control_characters_in_a_track_id(tmp):
    src = av1_src(tmp, ["2645", "3828"])
    csv = src / "data" / "3828.csv"
    rewrite_csv(csv, lambda r: [r[0], r[1] + "\x1b[31m\x07", *r[2:]] if r[2] == "OTHERS" else r)
    return Case(convert_args(src, tmp), 1, blame=[csv], made=[out_svg(tmp, "2645")],
                not_made=[out_svg(tmp, "3828")], says=["\\x1b[31m\\x07", "U+001B"])


@case
def convert_tab_and_markup_in_a_track_id_round_trip(tmp):
    src = av1_src(tmp, ["3828"])
    csv = src / "data" / "3828.csv"
    evil = 'a\tb<&>"c'
    target = next(line.split(",")[1] for line in csv.read_text().splitlines()[1:] if ",OTHERS," in line)
    rewrite_csv(csv, lambda r: [r[0], f'"{evil.replace(chr(34), chr(34) * 2)}"', *r[2:]] if r[1] == target else r)

    def check():
        root = etree.parse(str(out_svg(tmp, "3828"))).getroot()
        ids = {el.get("data-track-id") for el in root.iter("{*}path")}
        assert evil in ids

    return Case(convert_args(src, tmp), 0, made=[out_svg(tmp, "3828")], check=check)


@case
def convert_binary_csv_with_escape_sequences(tmp):
    src = av1_src(tmp, ["2645"])
    bad = src / "data" / "bad.csv"
    bad.write_bytes(b"TIMESTAMP,TRACK_ID,OBJECT_TYPE,X,Y,CITY_NAME\n1,\x1b[2J\x1b]0;owned\x07,AGENT,1,2\n\xff\xfe\x00\n")
    return Case(convert_args(src, tmp), 1, blame=[bad], made=[out_svg(tmp, "2645")], not_made=[out_svg(tmp, "bad")])


@case
def convert_missing_columns(tmp):
    src = av1_src(tmp, ["2645"])
    bad = src / "data" / "broken.csv"
    bad.write_text("TIMESTAMP,TRACK_ID,X\n1,2,3\n")
    return Case(convert_args(src, tmp), 1, blame=[bad], made=[out_svg(tmp, "2645")], says=["missing columns"])


@case
def convert_csv_and_parquet_in_one_folder(tmp):
    src = av1_src(tmp, ["2645"])
    (src / "data" / "scenario_x.parquet").write_bytes(b"PAR1")
    return Case(convert_args(src, tmp), 1, blame=[src], not_made=[out_svg(tmp, "2645")],
                says=["both Argoverse 2 scenarios", "Argoverse 1"])


@case
def convert_out_is_a_file(tmp):
    src = av1_src(tmp, ["2645"])
    out = tmp / "out"
    out.write_text("precious")
    return Case(convert_args(src, tmp), 1, blame=[out], keep=[out], says=["is a file, not a folder"])


@case
def convert_report_is_a_folder(tmp):
    src = av1_src(tmp, ["2645"])
    rep = tmp / "rep"
    rep.mkdir()
    return Case(convert_args(src, tmp, "--report", rep), 1, blame=[rep], keep=[rep])


@case
def convert_nan_radius(tmp):
    src = av1_src(tmp, ["2645"])
    return Case(convert_args(src, tmp, "--radius", "nan"), 1, blame=["radius nan"], not_made=[tmp / "out"])


@case
def convert_read_only_out(tmp):
    if os.geteuid() == 0:
        pytest.skip("root writes into read-only folders (see test_read_only_output_names_the_output)")
    src = av1_src(tmp, ["2645"])
    out = tmp / "out"
    out.mkdir()
    out.chmod(0o555)
    return Case(convert_args(src, tmp), 1, blame=[out], keep=[out])


# -- render ------------------------------------------------------------------------------------

@case
def render_zero_byte_svg(tmp):
    f = tmp / "empty.svg"
    f.write_bytes(b"")
    return Case(["render", f, "-o", tmp / "x.png"], 1, blame=[f], not_made=[tmp / "x.png"], says=["empty"])


@case
def render_binary_with_escape_sequences(tmp):
    f = tmp / "bin.svg"
    f.write_bytes(b"\x1b[2J\x1b[31m\x89PNG\r\n\x1a\n\x00\x00")
    return Case(["render", f, "-o", tmp / "x.png"], 1, blame=[f], not_made=[tmp / "x.png"])


@case
def render_missing_input(tmp):
    return Case(["render", tmp / "missing.svg", "-o", tmp / "x.png"], 1, blame=[tmp / "missing.svg"],
                not_made=[tmp / "x.png"])


@case
def render_into_a_folder(tmp):
    f = tmp / "a.svg"
    f.write_text(GOOD)
    d = tmp / "pngs"
    d.mkdir()
    return Case(["render", f, "-o", d], 1, blame=[d], keep=[d], says=["is a folder"])


@case
def render_below_a_file(tmp):
    f = tmp / "a.svg"
    f.write_text(GOOD)
    blocker = tmp / "afile"
    blocker.write_text("precious")
    return Case(["render", f, "-o", blocker / "x.png"], 1, blame=[blocker / "x.png"], keep=[blocker])


# -- normalize ---------------------------------------------------------------------------------

def two_same_named(tmp: Path) -> Path:
    d = tmp / "in"
    (d / "a").mkdir(parents=True)
    (d / "b").mkdir()
    (d / "a" / "x.svg").write_text(GOOD)
    (d / "b" / "x.svg").write_text(svg('<circle r="5" cx="5" cy="5"/>'))
    return d


@case
def normalize_keeps_the_subfolder_layout(tmp):
    d = two_same_named(tmp)
    out = tmp / "out"

    def check():
        assert "circle" not in (out / "a" / "x.svg").read_text() and "<path" in (out / "b" / "x.svg").read_text()
        assert (out / "a" / "x.svg").read_text() != (out / "b" / "x.svg").read_text()

    return Case(["normalize", d, "-o", out], 0, made=[out / "a" / "x.svg", out / "b" / "x.svg"],
                not_made=[out / "x.svg"], check=check)


@case
def normalize_two_inputs_for_one_output(tmp):
    d = two_same_named(tmp)
    out = tmp / "out"

    def check():
        import svgkit

        assert svgkit.load(out / "x.svg").to_svg() == svgkit.load(d / "a" / "x.svg").to_svg()

    return Case(["normalize", d / "a", d / "b", "-o", out], 1, blame=[d / "b" / "x.svg"],
                made=[out / "x.svg"], says=["would overwrite"], check=check)


@case
def normalize_bad_file_in_a_batch(tmp):
    d = tmp / "in"
    d.mkdir()
    (d / "a.svg").write_text(GOOD)
    (d / "b.svg").write_text("<svg broken")
    (d / "c.svg").write_bytes(b"\x1b[31m\x00binary")
    out = tmp / "out"
    return Case(["normalize", d, "-o", out], 1, blame=[d / "b.svg", d / "c.svg"], made=[out / "a.svg"],
                not_made=[out / "b.svg", out / "c.svg"])


@case
def normalize_out_is_a_file(tmp):
    d = two_same_named(tmp)
    out = tmp / "out"
    out.write_text("precious")
    return Case(["normalize", d, "-o", out], 1, blame=[out], keep=[out])


@case
def normalize_folder_without_svgs(tmp):
    d = tmp / "in"
    d.mkdir()
    (d / "notes.txt").write_text("no svg here")
    return Case(["normalize", d, "-o", tmp / "out"], 1, blame=[d], says=["no SVG files"])


# -- tensorize / parse -------------------------------------------------------------------------

@case
def tensorize_into_a_folder(tmp):
    d = tmp / "in"
    d.mkdir()
    (d / "a.svg").write_text(GOOD)
    o = tmp / "t"
    o.mkdir()
    return Case(["tensorize", d, "-o", o], 1, blame=[o], keep=[o])


@case
def tensorize_bad_file_in_a_batch(tmp):
    d = tmp / "in"
    d.mkdir()
    (d / "a.svg").write_text(GOOD)
    (d / "b.svg").write_text("<svg broken")
    return Case(["tensorize", d, "-o", tmp / "t.npz"], 1, blame=[d / "b.svg"], made=[tmp / "t.npz"])


@case
def tensorize_folder_without_svgs(tmp):
    d = tmp / "in"
    d.mkdir()
    return Case(["tensorize", d, "-o", tmp / "t.npz"], 1, blame=[d], not_made=[tmp / "t.npz"])


@case
def tensorize_report_is_a_folder(tmp):
    d = tmp / "in"
    d.mkdir()
    (d / "a.svg").write_text(GOOD)
    rep = tmp / "rep"
    rep.mkdir()
    return Case(["tensorize", d, "-o", tmp / "t.npz", "--report", rep], 1, blame=[rep], keep=[rep],
                not_made=[tmp / "t.npz"])


@case
def parse_huge_path_attribute(tmp):
    f = tmp / "huge.svg"
    f.write_text(svg(f'<path d="M0 0{" L1 1" * 2_100_000}"/>'))
    g = tmp / "good.svg"
    g.write_text(GOOD)
    return Case(["parse", f, g], 1, blame=[f], says=["10,000,000 characters", "1 parsed"])


# -- fonts -------------------------------------------------------------------------------------

@case
def fonts_folder_without_fonts(tmp):
    d = tmp / "nofonts"
    d.mkdir()
    (d / "readme.txt").write_text("no fonts")
    return Case(["fonts", d, "-o", tmp / "out"], 1, blame=[d], says=["no font files"])


@case
def fonts_empty_folder_beside_a_good_one(tmp):
    d = tmp / "nofonts"
    d.mkdir()
    out = tmp / "out"

    def check():
        assert len(list(out.rglob("*.svg"))) == 62

    return Case(["fonts", d, FONTS, "-o", out], 1, blame=[d], check=check)


@case
def fonts_not_a_font_beside_a_good_one(tmp):
    d = tmp / "fonts"
    shutil.copytree(FONTS, d)
    bad = d / "evil.ttf"
    bad.write_bytes(b"\x1b[2J\x1b[31m not a font \x00\x01")
    out = tmp / "out"

    def check():
        assert len(list(out.rglob("*.svg"))) == 62

    return Case(["fonts", d, "-o", out], 1, blame=[bad], check=check)


@case
def fonts_report_is_a_folder(tmp):
    rep = tmp / "rep"
    rep.mkdir()
    return Case(["fonts", FONTS, "-o", tmp / "out", "--report", rep], 1, blame=[rep], keep=[rep],
                not_made=[tmp / "out"])


# -- simulate ----------------------------------------------------------------------------------

@case
def simulate_out_is_a_file(tmp):
    from svgkit.datasets import sumo

    try:
        sumo.find_sumo()
    except sumo.SumoNotInstalledError:
        pytest.skip("SUMO is not installed")
    out = tmp / "sim"
    out.write_text("precious")
    return Case(["simulate", "sumo", out, "--scenes", "2"], 1, blame=[out], keep=[out])


@case
def simulate_zero_scenes(tmp):
    return Case(["simulate", "sumo", tmp / "sim", "--scenes", "0"], 2, not_made=[tmp / "sim"],
                says=["Invalid value for '--scenes'"])


# -- the runner --------------------------------------------------------------------------------

AV1_CASES = {n for n in CASES if n.startswith("convert_")}


@pytest.mark.parametrize("name", [pytest.param(n, marks=needs_av1) if n in AV1_CASES else n for n in CASES])
def test_hostile_input(name, tmp_path):
    c = CASES[name](tmp_path)
    before = {p: snapshot(Path(p)) for p in c.keep}
    # color=True: click would strip escape sequences from the output when it is not a terminal.
    r = CliRunner().invoke(main, [str(a) for a in c.args], color=True)
    out = r.output
    assert r.exit_code == c.code, out
    assert r.exception is None or isinstance(r.exception, SystemExit), repr(r.exception)
    assert "Traceback" not in out
    assert not any(ch in out for ch in "\x1b\x07\x00\r"), repr(out)
    errors = [line for line in out.splitlines() if line.startswith("error: ")]
    named = []
    for line in errors:
        hits = [str(b) for b in c.blame if line.startswith(f"error: {b}: ")]
        assert hits, f"error line names none of {c.blame}: {line!r}"
        named.append(max(hits, key=len))
    assert collections.Counter(named) == collections.Counter(str(b) for b in c.blame), out
    for s in c.says:
        assert s in out, (s, out)
    for p in c.made:
        assert Path(p).is_file(), (p, out)
        if Path(p).suffix == ".svg":
            etree.parse(str(p))  # complete and well-formed
    for p in c.not_made:
        assert not Path(p).exists(), p
    for p, snap in before.items():
        assert snapshot(Path(p)) == snap, f"{p} changed"
    assert not [q for q in tmp_path.rglob("*.tmp")], "temporary files left"
    if c.check is not None:
        c.check()


# -- outside the table -------------------------------------------------------------------------

def test_read_only_output_names_the_output(tmp_path, monkeypatch):
    """What a read-only folder gives (simulated, as root could write there): the output named."""
    import tempfile

    import svgkit.files as w

    real = tempfile.mkstemp
    ro = tmp_path / "ro"

    def mkstemp(*a, dir=None, **k):
        if dir is not None and Path(dir).resolve().is_relative_to(ro.resolve()):
            raise PermissionError(13, "Permission denied")
        return real(*a, dir=dir, **k)

    monkeypatch.setattr(w.tempfile, "mkstemp", mkstemp)
    d = tmp_path / "in"
    d.mkdir()
    (d / "a.svg").write_text(GOOD)
    for args in (["normalize", d, "-o", ro], ["tensorize", d, "-o", ro / "t.npz"], ["render", d / "a.svg", "-o", ro / "a.png"],
                 ["fonts", FONTS, "-o", ro]):
        r = CliRunner().invoke(main, [str(a) for a in args])
        assert r.exit_code == 1 and "Traceback" not in r.output, r.output
        (line,) = [x for x in r.output.splitlines() if x.startswith("error: ")]
        assert line.startswith(f"error: {ro}") and "Permission denied" in line, line
    assert not list(tmp_path.rglob("*.tmp"))


def test_load_text_with_a_byte_order_mark():
    import svgkit

    d = svgkit.load("\ufeff" + GOOD)
    assert len(d.paths) == 1


def test_check_normalized_checks_under_python_O():
    code = ("import numpy as np, svgkit\n"
            "from svgkit.errors import NormalizationError\n"
            "d = svgkit.load('" + GOOD.replace("'", "\\'") + "')\n"
            "d.paths[0].subpaths[0].points[0, 0, 0] = np.nan\n"
            "try:\n    svgkit.check_normalized(d)\nexcept NormalizationError as e:\n    print('refused:', e)\n")
    r = subprocess.run([sys.executable, "-O", "-c", code], capture_output=True, text=True,
                       cwd=Path(__file__).resolve().parents[1])
    assert r.returncode == 0, r.stderr
    assert "refused: path 0: non-finite coordinates" in r.stdout


def test_check_normalized_error_is_an_assertion_and_an_svgkit_error():
    import numpy as np

    import svgkit
    from svgkit.errors import NormalizationError

    d = svgkit.load(GOOD)
    d.paths[0].subpaths[0].points[1, 0] += 1.0  # disconnect the segments
    with pytest.raises(NormalizationError, match="segments not connected") as e:
        svgkit.check_normalized(d)
    assert isinstance(e.value, AssertionError) and isinstance(e.value, svgkit.SvgkitError)
    assert np.isfinite(d.paths[0].subpaths[0].points).all()


def test_messages_escape_non_printables():
    from svgkit.errors import InputError, printable

    assert printable("a\x1b[31mb\x07\u202e") == "a\\x1b[31mb\\x07\\u202e"
    assert printable(printable("\x1b")) == "\\x1b"
    assert printable("café 明朝") == "café 明朝"
    assert str(InputError("x\x1b]0;t\x07\nline two")) == "x\\x1b]0;t\\x07\nline two"


def test_scene_writer_refuses_what_xml_cannot_hold():
    from svgkit.errors import InputError
    from svgkit.xmlwrite import escape_attr, quote_attr

    assert escape_attr('a\tb\nc\r<&>"') == "a&#9;b&#10;c&#13;&lt;&amp;&gt;&quot;"
    for bad in ("a\x00", "\x1b[31m", "\ud800", "\uffff"):
        with pytest.raises(InputError, match="cannot hold"):
            escape_attr(bad, "data-track-id")
        with pytest.raises(InputError):
            quote_attr(bad)
