"""svgnet classify train --init-encoder: the glyph classifier starts from an icon-pretrained scene encoder."""

from __future__ import annotations

import torch

from svgnet.engine import checkpoint
from svgnet.icons.pretrain import pretrain
from test_classify import make_glyphs, run
from test_pretrain import write_icons


def test_the_classifier_starts_from_the_pretrained_encoder(tmp_path):
    pretrain(write_icons(tmp_path / "icons"), tmp_path / "icons-run", epochs=1, batch_size=8, reconstructions=1,
             log=lambda m: None)
    enc = tmp_path / "icons-run" / "best.pt"
    data = make_glyphs(tmp_path / "glyphs", families=3)
    # lr 1e-12: one epoch leaves the weights where they started (to float precision).
    r = run("train", data, "--out", tmp_path / "run", "--init-encoder", enc, "--epochs", 1, "--lr", 1e-12)
    assert r.exit_code == 0, r.stderr
    assert f"scene encoder initialized from {enc}" in r.stderr
    theirs = checkpoint.load(enc)["model"]
    ours = checkpoint.load(tmp_path / "run" / "best.pt")
    assert ours["extra"]["init_encoder"] == str(enc)
    keys = [k for k in theirs if k.startswith("path_encoder.")]
    assert keys and all(torch.allclose(ours["model"][k], theirs[k], atol=1e-6) for k in keys)
    r = run("train", data, "--out", tmp_path / "other", "--init-encoder", enc, "--preset", "paper", "--epochs", 1)
    assert r.exit_code == 1 and "does not fit" in r.stderr and "cpu preset" in r.stderr
    r = run("train", data, "--out", tmp_path / "raster", "--model", "resnet18", "--init-encoder", enc, "--epochs", 1)
    assert r.exit_code == 1 and "no scene encoder" in r.stderr
