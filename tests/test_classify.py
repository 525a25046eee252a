"""svgnet classify: the family split, the two classifiers, train -> save -> load -> eval, bad input."""

from __future__ import annotations

import json
import random
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner

from cli.svgnet import main
from svgkit.errors import InputError
from svgnet.cache import CachedSamples
from svgnet.config import PRESETS, ModelConfig, SvgConfig
from svgnet.drawings import DRAWINGS
from svgnet.engine.loop import collate
from svgnet.glyphs.data import CLASS_SETS, load_glyphs, split_families
from svgnet.glyphs.report import confusions
from svgnet.model.classifier import GlyphClassifier, RasterClassifier

GLYPH = ('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 120" data-char="{c}" '
         'data-codepoint="{cp}" data-font-family="{fam}" data-font-style="{style}" '
         'data-font-file="{file}"><path d="{d}"/></svg>')


def _shape(c: str, rng: random.Random) -> str:
    """Very different outlines per class, jittered per font: triangle, box with a hole, circle."""
    s = rng.uniform(0.8, 1.1)
    x0, y0 = 50 + rng.uniform(-5, 5), 60 + rng.uniform(-5, 5)

    def p(x, y):
        return f"{x0 + s * x:.2f} {y0 + s * y:.2f}"

    kind = "ABC".index(c) % 3 if c in "ABC" else ord(c) % 3
    if kind == 0:  # triangle
        return f"M{p(-30, 40)} L{p(0, -40)} L{p(30, 40)} Z"
    if kind == 1:  # a box with a square hole
        return (f"M{p(-30, -40)} L{p(30, -40)} L{p(30, 40)} L{p(-30, 40)} Z "
                f"M{p(-10, -10)} L{p(-10, 10)} L{p(10, 10)} L{p(10, -10)} Z")
    k = 0.5523 * 30  # a circle of four cubics
    return (f"M{p(30, 0)} C{p(30, k)} {p(k, 30)} {p(0, 30)} C{p(-k, 30)} {p(-30, k)} {p(-30, 0)} "
            f"C{p(-30, -k)} {p(-k, -30)} {p(0, -30)} C{p(k, -30)} {p(30, -k)} {p(30, 0)} Z")


def make_glyphs(root: Path, families: int = 6, chars: str = "ABC", styles=("Regular", "Bold"), seed: int = 0,
                first: int = 0) -> Path:
    """svgkit-fonts-like files: root/fake-family-<n>-<style>/<name>.svg with the root data-* attributes
    (families "Fake<first> Sans" .. "Fake<first + families - 1> Sans": one name root each,
    svgnet.glyphs.data.family_root)."""
    rng = random.Random(seed)
    for f in range(first, first + families):
        for style in styles:
            fam = f"Fake{f} Sans"
            folder = root / f"fake-family-{f}-{style.lower()}"
            folder.mkdir(parents=True, exist_ok=True)
            for c in chars:
                name = f"{'upper' if c.isupper() else 'lower' if c.islower() else 'digit'}-{c}.svg"
                (folder / name).write_text(GLYPH.format(c=c, cp=ord(c), fam=fam, style=style, file=f"Fake{f}.ttf",
                                                        d=_shape(c, rng)))
    return root


def run(*args):
    return CliRunner().invoke(main, ["classify", *map(str, args)], catch_exceptions=False)


# -- the split -------------------------------------------------------------------------------

def test_split_by_family_is_disjoint_deterministic_and_complete():
    counts = {f"Family{i} Sans": 62 * (1 + i % 4) for i in range(15)}
    a = split_families(counts, seed=3)
    assert a == split_families(counts, seed=3)
    assert a != split_families(counts, seed=4)
    names = [f for k in ("train", "val", "test") for f in a[k]]
    assert sorted(names) == sorted(counts) and len(set(names)) == len(names)  # each family exactly once
    total = sum(counts.values())
    for k in ("val", "test"):
        held = sum(counts[f] for f in a[k])
        assert held >= 0.15 * total and held - max(counts[f] for f in a[k]) < 0.15 * total  # the greedy rule
    assert all(a[k] for k in ("train", "val", "test"))
    with pytest.raises(InputError, match="at least 3"):
        split_families({"A": 1, "B": 1})


def test_family_root_groups_near_relatives_and_known_clones():
    from svgnet.glyphs.data import family_root

    groups = [("Noto Sans", "Noto Sans Display", "Noto Serif", "Noto Sans Mono"),
              ("Roboto", "Roboto Slab", "Roboto Mono", "Roboto Condensed", "Roboto Flex"),
              ("PT Sans", "PT Serif", "PT Mono"), ("Source Sans 3", "Source Serif 4", "Source Code Pro"),
              ("Open Sans", "Open Sans Condensed"), ("Piazzolla", "Piazzolla Thin Italic"),  # a fontsource name table
              ("Nimbus Roman", "TeX Gyre Termes", "FreeSerif", "URW Bookman", "C059"),
              ("Lato", "Carlito"), ("Liberation Sans", "Arimo", "Tinos"), ("Linux Libertine O", "Linux Biolinum O")]
    for g in groups:
        assert len({family_root(f) for f in g}) == 1, g
    assert len({family_root(g[0]) for g in groups}) == len(groups)  # and the groups stay apart
    assert family_root("Ébène Sans") == family_root("Ebene Serif") == "ebene"


def test_split_by_root_keeps_relatives_on_one_side_and_one_family_from_two_sources_counts_once():
    counts = {"Noto Sans": 62, "Noto Sans Display": 62, "Noto Serif": 62, "Roboto": 62, "Roboto Slab": 62,
              "Roboto Mono": 62, "PT Sans": 62, "PT Serif": 62, "Source Sans 3": 62, "Source Serif 4": 62,
              "Lato": 62, "Carlito": 62, **{f"Solo{i}": 62 for i in range(10)}}
    for seed in range(20):
        split = split_families(counts, seed=seed)
        assert split == split_families(counts, seed=seed)  # deterministic
        side = {f: k for k, fams in split.items() for f in fams}
        assert sorted(side) == sorted(counts)
        for g in (("Noto Sans", "Noto Sans Display", "Noto Serif"), ("Roboto", "Roboto Slab", "Roboto Mono"),
                  ("PT Sans", "PT Serif"), ("Source Sans 3", "Source Serif 4"), ("Lato", "Carlito")):
            assert len({side[f] for f in g}) == 1, (seed, g, split)
    # --split-by family: the names alone (the old rule), so relatives may land apart.
    apart = [s for s in range(20) if len({k for k, fams in split_families(counts, seed=s, by="family").items()
                                          for f in fams if f.startswith("Noto")}) > 1]
    assert apart
    with pytest.raises(InputError, match="2 groups of related names.*--split-by family"):
        split_families({"Noto Sans": 1, "Noto Serif": 1, "Lato": 1})


def test_same_family_from_a_debian_package_and_fontsource_is_one_family(tmp_path):
    """Glyph folders of one family from two sources (other styles): one family, one split."""
    make_glyphs(tmp_path / "debian", families=4, styles=("Regular", "Bold"))
    make_glyphs(tmp_path / "fontsource", families=4, styles=("Italic",))
    g = load_glyphs([tmp_path / "debian", tmp_path / "fontsource"], SvgConfig(), CLASS_SETS["all"])
    assert len(g.family_counts()) == 4
    split = split_families(g.family_counts(), seed=0)
    for k in split:
        styles = {g.styles[i] for i in g.select(split[k])}
        assert styles == {"Regular", "Bold", "Italic"}


def test_eval_of_unseen_families_leaves_out_relatives_of_trained_ones(tmp_path, tiny_run):
    data, ckpt, split = tiny_run
    trained = split["train"][0]  # "Fake<n> Sans": a "Fake<n> Serif Display" is its relative
    relative = trained.replace("Sans", "Serif Display")
    new = make_glyphs(tmp_path / "new", families=2, first=20, seed=2)
    for d in sorted(new.glob("fake-family-20-*")):
        for f in d.iterdir():
            f.write_text(f.read_text().replace('data-font-family="Fake20 Sans"', f'data-font-family="{relative}"'))
    r = run("eval", new, "--checkpoint", ckpt, "--json")
    assert r.exit_code == 0, r.stderr
    res = json.loads(r.stdout)
    assert res["family_names"] == ["Fake21 Sans"] and res["skipped_trained"] == [relative]
    assert "share a name root" in r.stderr


def test_split_keeps_every_style_of_a_family_together(tmp_path):
    make_glyphs(tmp_path, families=7, styles=("Regular", "Bold", "Italic"))
    g = load_glyphs(tmp_path, SvgConfig(), CLASS_SETS["all"])
    split = split_families(g.family_counts(), seed=0)
    fonts = {k: {(g.families[i], g.styles[i]) for i in g.select(split[k])} for k in split}
    for k in split:
        fams = {f for f, _ in fonts[k]}
        assert fams == set(split[k])
        assert all((f, s) in fonts[k] for f in fams for s in ("Regular", "Bold", "Italic"))
    assert sum(len(g.select(split[k])) for k in split) == len(g) == 7 * 3 * 3


# -- the models ------------------------------------------------------------------------------

def test_glyph_classifier_shapes_and_exact_trimming(tmp_path):
    make_glyphs(tmp_path, families=1, styles=("Regular",))
    ds = CachedSamples(tmp_path, DRAWINGS, SvgConfig())
    batch = collate([ds[i] for i in range(len(ds))])
    torch.manual_seed(0)
    net = GlyphClassifier(ModelConfig(**PRESETS["cpu"]), 62).eval()
    with torch.no_grad():
        logits = net(batch)
        assert logits.shape == (3, 62)
        # More padding rows (32 -> 64) and commands (16 -> 32) change nothing: trimming is exact.
        pad = {k: torch.cat([v, torch.zeros_like(v)], 1) for k, v in batch.items()}
        pad = {k: torch.cat([v, torch.zeros_like(v)], 2) if k not in ("path_mask", "path_kind") else v
               for k, v in pad.items()}
        pad["path_cmd"][:, 32:] = 4
        pad["path_cmd"][:, :, 16:] = 4
        assert torch.allclose(net(pad), logits, atol=1e-5)
        # Each sample is classified on its own: the batch's other samples do not matter.
        assert torch.allclose(net({k: v[1:2] for k, v in batch.items()}), logits[1:2], atol=1e-5)


def test_glyph_classifier_ignores_the_order_of_rows():
    torch.manual_seed(0)
    cfg = ModelConfig(**PRESETS["cpu"])
    net = GlyphClassifier(cfg, 5).eval()
    B, P, S = 2, 4, 16
    cmd = torch.full((B, P, S), 4)
    cmd[:, :3, 0], cmd[:, :3, 1:5] = 0, 1
    batch = {"path_cmd": cmd, "path_args": torch.randn(B, P, S, 4, 2) * 20,
             "path_arg_mask": (cmd != 4).unsqueeze(-1).expand(B, P, S, 4).clone(),
             "path_cmd_mask": cmd != 4, "path_mask": (cmd != 4).any(-1), "path_kind": torch.zeros(B, P, dtype=torch.long)}
    swapped = {k: v[:, [2, 0, 1, 3]] for k, v in batch.items()}
    with torch.no_grad():
        assert torch.allclose(net(batch), net(swapped), atol=1e-5)
        moved = dict(batch, path_args=batch["path_args"] + 10.0)
        assert not torch.allclose(net(batch), net(moved), atol=1e-3)  # positions matter


def test_raster_classifier_reads_uint8_ink():
    net = RasterClassifier(26).eval()
    x = torch.randint(0, 256, (2, 1, 32, 32), dtype=torch.uint8)
    assert net({"raster": x}).shape == (2, 26)
    # torchvision's 11,689,512 with conv1 on 1 channel instead of 3 and a 26-class fc.
    assert sum(p.numel() for p in net.parameters()) == 11_689_512 - 64 * 2 * 49 - 512 * (1000 - 26) - (1000 - 26)


def test_confusion_figures():
    chars = CLASS_SETS["all"]
    i = {c: chars.index(c) for c in chars}
    y = np.array([i["o"], i["o"], i["O"], i["0"], i["c"], i["C"], i["a"], i["l"]])
    p = np.array([i["o"], i["O"], i["O"], i["o"], i["C"], i["C"], i["A"], i["I"]])
    c = confusions(y, p, chars)
    assert c["o/O/0"]["labels"] == ["o", "O", "0", "other"]
    assert c["o/O/0"]["matrix"] == [[1, 1, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]]
    assert c["l/I/1"]["matrix"][0] == [0, 1, 0, 0]
    cp = c["case pairs"]
    # c/C and o/O glyphs read as the right letter: o, o->O, O, c->C, C: 3 of 5 with the right case.
    assert cp["n"] == 5 and cp["accuracy"] == pytest.approx(3 / 5)
    assert cp["case_only_errors"] == 3  # o->O, c->C, a->A
    assert "o/O/0" not in confusions(y[:0], p[:0], CLASS_SETS["upper"])


# -- train, save, load, evaluate -------------------------------------------------------------

@pytest.mark.parametrize("model", ["svgnet", "resnet18"])
def test_tiny_train_then_eval_json(tmp_path, model):
    data = make_glyphs(tmp_path / "glyphs", families=6)
    out = tmp_path / "run"
    r = run("train", data, "--out", out, "--model", model, "--epochs", 2, "--batch-size", 8, "--raster", 32)
    assert r.exit_code == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["epochs"] == 2 and summary["epoch_s"] > 0
    assert {k: v["families"] for k, v in summary["split"].items()} == {"train": 4, "val": 1, "test": 1}
    assert (out / "best.pt").exists() and (out / "last.pt").exists()
    assert len((out / "log.csv").read_text().splitlines()) == 3
    r = run("eval", data, "--checkpoint", out / "best.pt", "--split", "test", "--json")
    assert r.exit_code == 0, r.stderr
    res = json.loads(r.stdout)
    assert 0.0 <= res["accuracy"] <= 1.0 and res["n"] == 6 and res["model"] == model and res["split"] == "test"
    assert set(res["per_class"]) == {"A", "B", "C"} and res["per_class"]["A"]["n"] == 2
    assert res["family_names"] == json.loads((out / "split.json").read_text())["split"]["test"]
    r = run("eval", data, "--checkpoint", out / "best.pt", "--split", "test")
    assert r.exit_code == 0 and "| accuracy |" in r.stdout and "worst 3 classes" in r.stdout


def test_svgnet_classifier_learns_a_separable_set_of_unseen_families(tmp_path):
    data = make_glyphs(tmp_path / "glyphs", families=6)
    out = tmp_path / "run"
    # The font-independent --resample (default) needs far more epochs for these toy shapes; the
    # file's commands tell them apart, but from the small command table (svgnet.model.embedding)
    # 12 epochs of 3 steps read 4 of the 6 test glyphs, 16 all of them.
    r = run("train", data, "--out", out, "--epochs", 20, "--batch-size", 8, "--lr", 2e-3, "--resample", 0)
    assert r.exit_code == 0, r.stderr
    res = json.loads(run("eval", data, "--checkpoint", out / "best.pt", "--split", "test", "--json").stdout)
    assert res["accuracy"] == 1.0 and res["n"] == 6
    train_families = set(json.loads((out / "split.json").read_text())["split"]["train"])
    assert not train_families & set(res["family_names"])


def test_upper_has_26_classes_and_leaves_the_rest_out(tmp_path):
    data = make_glyphs(tmp_path / "glyphs", families=3, chars="ABCabc1")
    out = tmp_path / "run"
    r = run("train", data, "--out", out, "--classes", "upper", "--epochs", 1)
    assert r.exit_code == 0, r.stderr
    assert "24 glyphs of characters outside the class set 'upper' left out" in r.stderr  # 3 x 2 fonts x "abc1"
    res = json.loads(run("eval", data, "--checkpoint", out / "best.pt", "--split", "test", "--json").stdout)
    assert res["n_classes"] == 26 and set(res["per_class"]) <= set("ABC") and res["n"] == 2 * 3
    assert "o/O/0" not in res["confusions"] and "case pairs" not in res["confusions"]
    from svgnet.glyphs.classify import load_classifier

    net, state = load_classifier(out / "best.pt")
    assert net.head[-1].out_features == 26 and state["extra"]["chars"] == CLASS_SETS["upper"]


def test_resume_continues_the_run(tmp_path):
    data = make_glyphs(tmp_path / "glyphs", families=3)
    out = tmp_path / "run"
    assert run("train", data, "--out", out, "--epochs", 1).exit_code == 0
    r = run("train", data, "--out", out, "--epochs", 2, "--resume")
    assert r.exit_code == 0 and "resumed" in r.stderr
    assert [l.split(",")[0] for l in (out / "log.csv").read_text().splitlines()] == ["epoch", "1", "2"]


def test_model_overrides_win_over_the_preset(tmp_path):
    """A preset's own sizes can be overridden (a wider cpu model), not only the keys it leaves alone."""
    from svgnet.engine import checkpoint
    from svgnet.glyphs.classify import train_classifier

    data = make_glyphs(tmp_path / "glyphs", families=3)
    train_classifier([data], tmp_path / "run", epochs=1, model_overrides={"d_m": 32}, log=lambda m: None)
    assert checkpoint.load(tmp_path / "run" / "best.pt")["model_config"].d_m == 32


@pytest.mark.parametrize("warmup, noted", [(0, True), (500, False)])
def test_the_paper_preset_from_scratch_is_told_to_warm_up(tmp_path, warmup, noted):
    from svgnet.glyphs.classify import train_classifier

    data = make_glyphs(tmp_path / "glyphs", families=3)
    lines = []
    train_classifier([data], tmp_path / "run", epochs=1, preset="paper", warmup=warmup, log=lines.append)
    assert any("--warmup 500" in line for line in lines) == noted


# -- bad input -------------------------------------------------------------------------------

def test_corrupt_and_empty_files_are_reported_and_the_rest_trains(tmp_path):
    data = make_glyphs(tmp_path / "glyphs", families=3)
    (data / "fake-family-0-regular" / "corrupt.svg").write_text("<svg xmlns='http://www.w3.org/2000/svg'><path")
    (data / "fake-family-1-bold" / "nothing.svg").write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10" data-char="A" data-font-family="X"/>')
    (data / "fake-family-2-bold" / "unlabelled.svg").write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10"><rect width="5" height="5"/></svg>')
    r = run("train", data, "--out", tmp_path / "run", "--epochs", 1)
    assert r.exit_code == 0, r.stderr
    assert "corrupt.svg" in r.stderr and "nothing.svg: no geometry" in r.stderr
    assert "unlabelled.svg: no data-char or data-font-family on the root (left out)" in r.stderr
    assert json.loads(r.stdout)["failures"] == 2
    r = run("eval", data, "--checkpoint", tmp_path / "run" / "best.pt", "--json")
    assert r.exit_code == 0 and "corrupt.svg" in r.stderr


def _dots(n: int) -> str:
    """A glyph of n small squares (a dot-matrix letter): n contours of 5 commands."""
    return " ".join(f"M{10 + 4 * (i % 20)} {10 + 4 * (i // 20)} h2 v2 h-2 Z" for i in range(n))


def test_a_glyph_with_more_contours_than_rows_is_counted_named_and_kept_with_more_rows(tmp_path):
    data = make_glyphs(tmp_path / "glyphs", families=3, styles=("Regular",))
    dense, dotted = (data / "fake-family-0-regular" / f"upper-{c}.svg" for c in "AB")
    dense.write_text(GLYPH.format(c="A", cp=65, fam="Fake0 Sans", style="Regular", file="F.ttf", d=_dots(120)))
    dotted.write_text(GLYPH.format(c="B", cp=66, fam="Fake0 Sans", style="Regular", file="F.ttf", d=_dots(40)))
    g = load_glyphs(data, SvgConfig(max_paths=32), CLASS_SETS["all"])
    files = g.dataset.index.files
    # 600 commands do not fit 32 rows of 16; 40 contours of 5 fit 13 rows, but not 32 rows of one contour each.
    assert g.cut(resampled=False) == [str(dense.resolve())]
    assert sorted(g.cut(resampled=True)) == sorted(str(f.resolve()) for f in (dense, dotted))
    assert int(g.dataset[files.index(str(dense.resolve()))]["path_mask"].sum()) == 32
    r = run("train", data, "--out", tmp_path / "run", "--epochs", 1)
    assert r.exit_code == 0, r.stderr
    assert "warning: 2 of 9 glyphs have more contours than 32 rows hold" in r.stderr and "upper-A.svg" in r.stderr
    assert "--max-paths 64 keeps more" in r.stderr
    split = json.loads((tmp_path / "run" / "split.json").read_text())["split"]
    assert ["Fake0 Sans"] in split.values()
    for name, families in split.items():  # counted among the glyphs evaluated: Fake0 Sans's split only
        r = run("eval", data, "--checkpoint", tmp_path / "run" / "best.pt", "--split", name)
        assert r.exit_code == 0, r.stderr
        assert ("2 of 3 glyphs have more contours than 32 rows hold" in r.stderr) == (families == ["Fake0 Sans"])
        assert ("rows hold" in r.stderr) == (families == ["Fake0 Sans"])
    r = run("train", data, "--out", tmp_path / "own", "--epochs", 1, "--resample", 0)
    assert r.exit_code == 0 and "warning: 1 of 9 glyphs have more contours" in r.stderr
    r = run("train", data, "--out", tmp_path / "run128", "--epochs", 1, "--max-paths", 128)
    assert r.exit_code == 0 and "rows hold" not in r.stderr
    g = load_glyphs(data, SvgConfig(max_paths=128), CLASS_SETS["all"])
    assert g.cut(resampled=True) == []
    assert int(g.dataset[g.dataset.index.files.index(str(dense.resolve()))]["path_mask"].sum()) > 32
    r = run("train", data, "--out", tmp_path / "raster", "--epochs", 1, "--model", "resnet18", "--raster", 16)
    assert r.exit_code == 0 and "rows hold" not in r.stderr  # the raster is drawn from the whole outline
    r = run("train", data, "--out", tmp_path / "bad", "--max-paths", 0)
    assert r.exit_code != 0 and "max paths 0: between 1 and 256 rows" in r.output


def test_empty_folder_no_glyphs_and_too_few_families_are_clear_errors(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    r = run("train", empty, "--out", tmp_path / "a")
    assert r.exit_code == 1 and "no SVG files" in r.stderr
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "a.svg").write_text("not xml")
    (junk / "b.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 1 1"><rect width="1" height="1"/></svg>')
    r = run("train", junk, "--out", tmp_path / "b")
    assert r.exit_code == 1 and "no usable glyphs" in r.stderr and "a.svg" in r.stderr
    two = make_glyphs(tmp_path / "two", families=2)
    r = run("train", two, "--out", tmp_path / "c")
    assert r.exit_code == 1 and "at least 3" in r.stderr
    assert not (tmp_path / "c" / "best.pt").exists()


def test_eval_on_glyphs_without_a_test_family_is_an_error(tmp_path):
    data = make_glyphs(tmp_path / "glyphs", families=3)
    out = tmp_path / "run"
    assert run("train", data, "--out", out, "--epochs", 1).exit_code == 0
    test_family = json.loads((out / "split.json").read_text())["split"]["test"][0]
    other = tmp_path / "other"
    other.mkdir()
    for d in sorted(data.glob("fake-family-*")):
        if f'data-font-family="{test_family}"' not in (d / "upper-A.svg").read_text():
            d.rename(other / d.name)
    assert len(list(other.iterdir())) == 4
    r = run("eval", other, "--checkpoint", out / "best.pt", "--split", "test", "--json")
    assert r.exit_code == 1 and "none of the checkpoint's test families" in r.stderr and test_family in r.stderr
    r = run("eval", other, "--checkpoint", out / "best.pt", "--split", "train", "--json")
    assert r.exit_code == 0
    r = run("eval", data, "--checkpoint", data / "fake-family-0-regular" / "upper-A.svg")
    assert r.exit_code == 1 and "not a readable checkpoint" in r.stderr


# -- eval on any glyph folder: the families the checkpoint never saw ---------------------------

def _copy_families(src: Path, dst: Path, families) -> Path:
    """Copy the font folders of these families from make_glyphs' ``src`` into ``dst``."""
    for d in sorted(src.glob("fake-family-*")):
        if any(f'data-font-family="{f}"' in (d / "upper-A.svg").read_text() for f in families):
            shutil.copytree(d, dst / d.name)
    return dst


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A one-epoch svgnet classifier trained on Fake0-5 Sans (4 train, 1 val, 1 test)."""
    root = tmp_path_factory.mktemp("tiny")
    data = make_glyphs(root / "glyphs", families=6)
    out = root / "run"
    r = run("train", data, "--out", out, "--epochs", 1, "--batch-size", 8)
    assert r.exit_code == 0, r.stderr
    return data, out / "best.pt", json.loads((out / "split.json").read_text())["split"]


def test_a_given_split_keeps_the_benchmark_while_the_training_corpus_grows(tmp_path, tiny_run):
    """--split-file: another run's val and test families stay where they were; new families train,
    a near relative of a held-out family is left out; eval then skips the new training families."""
    data, ckpt, split = tiny_run
    more = make_glyphs(tmp_path / "more", families=2, first=20, seed=2)  # Fake20, Fake21 Sans: new
    held = split["test"][0]  # "FakeN Sans" -> a "FakeN Serif" relative, which must not train
    relative = make_glyphs(tmp_path / "rel", families=1, first=int(held[4:].split()[0]), seed=3)
    for p in relative.rglob("*.svg"):
        p.write_text(p.read_text().replace(f'data-font-family="{held}"', f'data-font-family="{held[:-4]}Serif"'))
    out = tmp_path / "grown"
    r = run("train", data, more, relative, "--out", out, "--epochs", 1, "--batch-size", 8,
            "--split-file", ckpt.parent / "split.json")
    assert r.exit_code == 0, r.stderr
    got = json.loads((out / "split.json").read_text())["split"]
    assert got["val"] == split["val"] and got["test"] == split["test"]
    assert got["train"] == sorted(split["train"] + ["Fake20 Sans", "Fake21 Sans"])
    assert "2 families that" in r.stderr and "1 family left out, near relatives" in r.stderr and f"{held[:-4]}Serif" in r.stderr
    r = run("eval", data, more, "--checkpoint", out / "best.pt", "--json")  # unseen: the old val and test
    assert r.exit_code == 0, r.stderr
    assert json.loads(r.stdout)["family_names"] == sorted(split["val"] + split["test"])
    bare = tmp_path / "bare.json"
    bare.write_text(json.dumps({"train": split["train"], "val": split["val"], "test": split["test"]}))
    r = run("train", data, "--out", tmp_path / "bare", "--epochs", 1, "--batch-size", 8, "--split-file", bare)
    assert r.exit_code == 0, r.stderr
    assert json.loads((tmp_path / "bare" / "split.json").read_text())["split"] == split
    for text, why in [("[1, 2]", "not a split"), ("{", "Expecting"),
                      (json.dumps({"train": [], "val": split["val"], "test": ["Nobody Sans"]}), "no family")]:
        bad = tmp_path / "bad.json"
        bad.write_text(text)
        r = run("train", data, "--out", tmp_path / "refused", "--epochs", 1, "--split-file", bad)
        assert r.exit_code == 1 and str(bad) in r.stderr and why in r.stderr, r.stderr
        assert not (tmp_path / "refused" / "best.pt").exists()


def test_eval_scores_new_families_and_skips_trained_ones_with_a_warning(tmp_path, tiny_run):
    data, ckpt, split = tiny_run
    new = make_glyphs(tmp_path / "new", families=3, first=10, seed=1)  # Fake10-12 Sans: never seen
    trained = split["train"][0]
    _copy_families(data, new, [trained])
    r = run("eval", new, "--checkpoint", ckpt, "--json")
    assert r.exit_code == 0, r.stderr
    res = json.loads(r.stdout)
    assert res["split"] == "unseen" and res["family_names"] == [f"Fake{i} Sans" for i in (10, 11, 12)]
    assert res["n"] == 3 * 2 * 3 and res["families"] == 3 and res["fonts"] == 6
    assert {f: v["n"] for f, v in res["per_family"].items()} == {f"Fake{i} Sans": 6 for i in (10, 11, 12)}
    assert res["skipped_trained"] == [trained]
    assert f"1 families in GLYPHS were trained on (or share a name root with one), left out: {trained}" in r.stderr
    r = run("eval", new, "--checkpoint", ckpt)
    assert r.exit_code == 0 and "| svgnet | 62 | unseen | 3 | 6 | 18 |" in r.stdout and trained in r.stderr
    # --split still scores the stored split (and names what the folder lacks).
    r = run("eval", new, "--checkpoint", ckpt, "--split", "train", "--json")
    assert r.exit_code == 0 and json.loads(r.stdout)["family_names"] == [trained]


def _add_synthetic(root: Path, kind: str = "outline") -> int:
    """A synthetic face beside every real one of make_glyphs' ``root`` (the files with
    data-synthetic, as svgkit fonts --decorate writes them); returns the glyphs added."""
    n = 0
    for d in sorted(root.glob("fake-family-*")):
        if d.name.endswith("-synthetic"):
            continue
        fake = root / f"{d.name}-{kind}-synthetic"
        fake.mkdir()
        for f in d.glob("*.svg"):
            text = f.read_text().replace('data-font-style="', f'data-synthetic="{kind}" data-font-style="Synthetic ')
            (fake / f.name).write_text(text)
            n += 1
    return n


def test_synthetic_faces_train_but_never_count_validate_or_test(tmp_path):
    data = make_glyphs(tmp_path / "glyphs", families=6)
    real = make_glyphs(tmp_path / "real", families=6)
    assert _add_synthetic(data) == 6 * 2 * 3
    cfg = SvgConfig(max_paths=8, max_commands=16)
    g = load_glyphs(data, cfg, "ABC", cache_dir=tmp_path / "cache")
    assert len(g) == 72 and int(g.synthetic.sum()) == 36
    # The split is of real glyphs: the same as the folder without the synthetic faces.
    assert g.family_counts() == load_glyphs(real, cfg, "ABC", cache_dir=tmp_path / "cache2").family_counts()
    out = tmp_path / "run"
    r = run("train", data, "--out", out, "--epochs", 1, "--batch-size", 8)
    assert r.exit_code == 0, r.stderr
    sizes = json.loads((out / "split.json").read_text())["sizes"]
    assert sizes["train"]["synthetic_fonts"] == 4 * 2 and sizes["train"]["glyphs"] == 4 * 2 * 3 * 2
    assert sizes["val"] == {"families": 1, "fonts": 2, "glyphs": 6, "synthetic_fonts": 0}
    assert sizes["test"]["synthetic_fonts"] == 0 and sizes["test"]["glyphs"] == 6
    assert "train: 4 families, 16 fonts (8 of them synthetic)" in r.stderr
    assert "note: 12 glyphs of synthetic faces in the val and test families left out" in r.stderr
    r = run("eval", data, "--checkpoint", out / "best.pt", "--split", "test", "--json")
    assert r.exit_code == 0 and json.loads(r.stdout)["n"] == 6 and json.loads(r.stdout)["fonts"] == 2
    assert "note: 6 glyphs of synthetic faces (svgkit fonts --decorate) left out" in r.stderr
    # A folder whose unseen families have synthetic faces only has nothing to evaluate.
    only = tmp_path / "only"
    new = make_glyphs(tmp_path / "new", families=2, first=10)
    _add_synthetic(new)
    for d in new.glob("*-synthetic"):
        shutil.copytree(d, only / d.name)
    r = run("eval", only, "--checkpoint", out / "best.pt")
    assert r.exit_code == 1 and "synthetic faces only" in r.stderr


def test_eval_groups_families_by_a_groups_file(tmp_path, tiny_run):
    """--groups: the accuracy by group, from a fontsource.lock-style file or a JSON object;
    unlisted families are 'other'; a bad file is an error naming it and the line."""
    data, ckpt, split = tiny_run
    new = make_glyphs(tmp_path / "new", families=3, first=10, seed=1)
    lock = tmp_path / "fonts.lock"
    lock.write_text("# a comment\n" + "\n".join(json.dumps({"family": f"Fake{i} Sans", "category": c, "id": "x"})
                                                 for i, c in ((10, "display"), (11, "serif"))) + "\n")
    r = run("eval", new, "--checkpoint", ckpt, "--json", "--groups", lock)
    assert r.exit_code == 0, r.stderr
    res = json.loads(r.stdout)
    assert list(res["per_group"]) == ["display", "other", "serif"]
    for g, fam in (("display", "Fake10 Sans"), ("serif", "Fake11 Sans"), ("other", "Fake12 Sans")):
        assert res["per_group"][g] == {"accuracy": res["per_family"][fam]["accuracy"], "n": 6, "families": 1}
    whole = tmp_path / "groups.json"
    whole.write_text(json.dumps({"Fake10 Sans": "a", "Fake11 Sans": "a", "Fake12 Sans": "b"}))
    r = run("eval", new, "--checkpoint", ckpt, "--groups", whole)
    assert r.exit_code == 0, r.stderr
    a = [res["per_family"][f"Fake{i} Sans"]["accuracy"] for i in (10, 11)]
    assert f"| a | 2 | 12 | {sum(a) / 2:.1%} |" in r.stdout and "| b | 1 | 6 |" in r.stdout
    assert "per_group" not in json.loads(run("eval", new, "--checkpoint", ckpt, "--json").stdout)
    bad = tmp_path / "bad.lock"
    bad.write_text(json.dumps({"family": "Fake10 Sans", "category": "serif"}) + "\n{not json\n")
    r = run("eval", new, "--checkpoint", ckpt, "--groups", bad)
    assert r.exit_code == 1 and f"{bad}:2: expected a JSON object" in r.stderr and "Traceback" not in r.stderr


def test_eval_of_the_training_folder_scores_its_val_and_test_families(tiny_run):
    data, ckpt, split = tiny_run
    r = run("eval", data, "--checkpoint", ckpt, "--json")
    assert r.exit_code == 0, r.stderr
    res = json.loads(r.stdout)
    assert res["family_names"] == sorted(split["val"] + split["test"]) and res["n"] == 2 * 2 * 3
    assert res["skipped_trained"] == split["train"]
    assert "validation families" in r.stderr and split["val"][0] in r.stderr


def test_eval_of_a_folder_of_trained_families_only_is_an_error(tmp_path, tiny_run):
    data, ckpt, split = tiny_run
    only = _copy_families(data, tmp_path / "only", split["train"])
    for as_json in ([], ["--json"]):
        r = run("eval", only, "--checkpoint", ckpt, *as_json)
        assert r.exit_code == 1 and "only families the checkpoint trained on" in r.stderr
        assert all(f in r.stderr for f in split["train"]) and "--split train" in r.stderr
    empty = tmp_path / "empty"
    empty.mkdir()
    r = run("eval", empty, "--checkpoint", ckpt)
    assert r.exit_code == 1 and "no SVG files" in r.stderr


def _a_model_setting_is_stored_and_kept(tmp_path, option: str, value: str, field: str, expected, bad: str):
    """classify train OPTION VALUE: the checkpoint's model config holds ``expected``, a resume
    without the option keeps it (not the default), and OPTION BAD is a usage error. Returns the
    glyph folder, the run folder and best.pt's (model, state) after the first run."""
    from svgnet.glyphs.classify import load_classifier

    data = make_glyphs(tmp_path / "glyphs", families=3)
    out = tmp_path / "run"
    r = run("train", data, "--out", out, option, value, "--epochs", 1)
    assert r.exit_code == 0, r.stderr
    net, state = load_classifier(out / "best.pt")
    assert getattr(state["model_config"], field) == expected
    r = run("train", data, "--out", out, "--epochs", 2, "--resume")  # its own setting, not the default
    assert r.exit_code == 0, r.stderr
    assert getattr(load_classifier(out / "last.pt")[1]["model_config"], field) == expected
    r = run("train", data, "--out", tmp_path / "bad", option, bad, "--epochs", 1)
    assert r.exit_code == 2 and bad in r.stderr and option in r.stderr
    return data, out, (net, state)


def test_the_argument_embedding_is_chosen_stored_and_used_by_eval(tmp_path):
    data, out, (net, _) = _a_model_setting_is_stored_and_kept(tmp_path, "--arg-embedding", "quantized",
                                                              "arg_embedding", "quantized", "cubic")
    assert net.path_encoder.embed.arg_features is not None
    assert run("eval", data, "--checkpoint", out / "best.pt", "--split", "test", "--json").exit_code == 0


def test_dropout_is_chosen_stored_and_kept_by_a_resume(tmp_path):
    import torch

    from svgnet.glyphs.classify import load_classifier

    data, out, (net, _) = _a_model_setting_is_stored_and_kept(tmp_path, "--dropout", "0.25", "dropout", 0.25, "1")
    assert {m.p for m in net.modules() if isinstance(m, torch.nn.Dropout)} == {0.25}
    r = run("train", data, "--out", out, "--epochs", 3, "--resume", "--dropout", "0.1")
    assert r.exit_code == 1 and "other settings" in r.stderr
    assert load_classifier(out / "best.pt")[1]["model_config"].dropout == 0.25  # the refused resume left it
    r = run("train", data, "--out", tmp_path / "cnn", "--model", "resnet18", "--dropout", "0.1", "--epochs", 1)
    assert r.exit_code == 1 and "resnet18 model has none" in r.stderr and not (tmp_path / "cnn" / "best.pt").exists()


@pytest.mark.parametrize("model", ["svgnet", "resnet18"])
def test_view_loaders_share_one_read_and_give_each_views_glyphs(tiny_run, monkeypatch, model):
    """The views' loaders give what a loader through each view gives, batch for batch, and
    resample each outline once for all the views."""
    import svgnet.glyphs.resample as resample_module
    import svgnet.glyphs.stored as stored
    from svgnet.glyphs.data import loader, model_keys, view_loaders, views
    from svgnet.glyphs.resample import Resampling

    data, _, _ = tiny_run
    g = load_glyphs(data, SvgConfig(raster=32), CLASS_SETS["all"])
    pos = np.arange(len(g))
    rule = Resampling(32, "top-left", 5.0) if model == "svgnet" else None
    chosen = views(3)
    alone = [list(loader(g, pos, model_keys(model), 8, shuffle=False, augment=v, resample=rule, frame="em"))
             for v in chosen]
    shutil.rmtree(g.dataset.index.folder / "resampled", ignore_errors=True)  # what the loaders above kept on disk
    stored._OPEN.clear()
    calls = []
    for name in ("resample", "resample_levels"):
        real = getattr(resample_module, name)
        monkeypatch.setattr(resample_module, name, lambda *a, real=real, **k: calls.append(1) or real(*a, **k))
    shared = [list(dl) for dl in view_loaders(g, pos, model_keys(model), 8, chosen, rule, frame="em")]
    for a, b in zip(alone, shared, strict=True):
        for x, y in zip(a, b, strict=True):
            assert x.keys() == y.keys() and all(torch.equal(x[k], y[k]) for k in x)
    moved = "path_args" if model == "svgnet" else "raster"
    assert not torch.equal(shared[0][0][moved], shared[1][0][moved])
    if model == "svgnet":
        assert len(calls) == len(pos)  # once per glyph, not once per glyph and view


def test_eval_averages_test_time_views(tiny_run):
    data, ckpt, split = tiny_run
    one = json.loads(run("eval", data, "--checkpoint", ckpt, "--split", "test", "--json").stdout)
    r = run("eval", data, "--checkpoint", ckpt, "--split", "test", "--json", "--views", 5)
    assert r.exit_code == 0, r.stderr
    five = json.loads(r.stdout)
    assert (one["views"], five["views"]) == (1, 5) and five["n"] == one["n"]
    assert five["loss"] != one["loss"]  # the probabilities were averaged over other inputs
    r = run("eval", data, "--checkpoint", ckpt, "--split", "test", "--views", 5)
    assert r.exit_code == 0 and "| accuracy (5 views) |" in r.stdout
    r = run("eval", data, "--checkpoint", ckpt, "--views", 8)
    assert r.exit_code == 1 and "views: 8; 1 to 7" in r.stderr
