"""The real-data fixtures in tests/fixtures/argoverse{1,2} are whole: every file their MANIFEST.md
lists is there with its SHA-256 (no line-ending or LFS rewriting on the way), and nothing else."""

from __future__ import annotations

import hashlib
import re

import pytest

from conftest import AV1, AV2


@pytest.mark.parametrize("folder", [AV1, AV2], ids=["argoverse1", "argoverse2"])
def test_fixture_files_match_their_manifest(folder):
    rows = re.findall(r"^\| `([^`]+)` \| [\d,]+ \| `([0-9a-f]{64})` \|$", (folder / "MANIFEST.md").read_text(), re.M)
    assert len(rows) >= 3
    listed = dict(rows)
    present = {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()} - {"MANIFEST.md", "LICENSE"}
    assert present == set(listed)
    for name, digest in listed.items():
        assert hashlib.sha256((folder / name).read_bytes()).hexdigest() == digest, name
    assert "CC BY-NC-SA 4.0" in (folder / "LICENSE").read_text()
