"""conftest's CI rule: with env CI set, a skip for missing data or a fixture fails; a skip for
a GPU or an optional extra, an xfail and a ``full_data`` test's skip stay as they are."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from conftest import missing_data

INNER = '''
import pytest

def test_passes():
    pass

@pytest.mark.skipif(True, reason="shared Argoverse 1 data not present")
def test_data_skip():
    pass

def test_fixture_skip_in_body():
    pytest.skip("/somewhere/tests/fixtures/x.csv does not exist")

@pytest.mark.parametrize("path", [])
def test_empty_glob(path):
    pass

@pytest.mark.skipif(True, reason="needs a CUDA device")
def test_gpu_skip():
    pass

@pytest.mark.skip(reason="SUMO is not installed (pip install 'svgnet[sumo]')")
def test_extra_skip():
    pass

@pytest.mark.full_data
@pytest.mark.skip(reason="optional full data set ../shared/data/argoverse1 not present")
def test_full_data_skip():
    pass

@pytest.mark.xfail(reason="data not present here either, but an xfail is not a skip")
def test_xfail():
    assert False
'''

MODULE_SKIP = '''
import pytest
pytest.skip("the fixture folder is missing", allow_module_level=True)

def test_never_collected():
    pass
'''

IMPORT_SKIP = '''
import pytest
pytest.importorskip("svgnet_no_such_module_for_this_test")

def test_never_collected():
    pass
'''


def run_inner(tmp_path: Path, ci: str | None) -> dict[str, str]:
    """Run the inner suite with this conftest; test name -> outcome from its JUnit XML: passed,
    skipped, xfail or fails (a failure, or an error: a skip in setup, as skipif's, fails there)."""
    d = tmp_path / ("ci" if ci else "local")
    d.mkdir()
    shutil.copy(Path(__file__).with_name("conftest.py"), d / "conftest.py")
    (d / "test_inner.py").write_text(INNER)
    (d / "test_module_skip.py").write_text(MODULE_SKIP)
    (d / "test_import_skip.py").write_text(IMPORT_SKIP)
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    if ci is not None:
        env["CI"] = ci
    xml = d / "report.xml"
    subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rfEs", "--continue-on-collection-errors",
                    f"--junitxml={xml}",
                    str(d)], cwd=d, env=env, capture_output=True, text=True, timeout=300)
    out = {}
    for case in ET.parse(xml).getroot().iter("testcase"):
        name = case.get("name") or case.get("classname")
        kinds = ["fails" if c.tag in ("failure", "error") else c.tag for c in case
                 if c.tag in ("failure", "error", "skipped")]
        if case.find("skipped") is not None and case.find("skipped").get("type") == "pytest.xfail":
            kinds = ["xfail"]
        out[name if case.get("name") else case.get("classname")] = kinds[0] if kinds else "passed"
    return out


WANT_LOCAL = {
    "test_passes": "passed", "test_data_skip": "skipped", "test_fixture_skip_in_body": "skipped",
    "test_gpu_skip": "skipped", "test_extra_skip": "skipped", "test_full_data_skip": "skipped",
    "test_xfail": "xfail",
}


def test_without_ci_every_skip_stays_a_skip(tmp_path):
    got = run_inner(tmp_path, None)
    assert {k: got[k] for k in WANT_LOCAL} == WANT_LOCAL
    assert got[next(k for k in got if k.startswith("test_empty_glob"))] == "skipped"
    assert "fails" not in got.values(), got


@pytest.mark.parametrize("ci", ["1", "true"])
def test_in_ci_a_skip_for_missing_data_fails(tmp_path, ci):
    got = run_inner(tmp_path, ci)
    want = dict(WANT_LOCAL, test_data_skip="fails", test_fixture_skip_in_body="fails")
    assert {k: got[k] for k in want} == want
    assert got[next(k for k in got if k.startswith("test_empty_glob"))] == "fails"
    # Module level: a skip for a missing fixture fails collection, a missing optional module skips.
    assert [v for k, v in got.items() if "module_skip" in k] == ["fails"]
    assert [v for k, v in got.items() if "import_skip" in k] == ["skipped"]


@pytest.mark.parametrize("reason, missing", [
    ("shared Argoverse 1 data not present", True),
    ("/tmp/x/shared/data/argoverse2 not present", True),
    ("no fixture for this case", True),
    ("got empty parameter set ['path'], function test_x at t.py:3", True),
    ("needs a CUDA device", False),
    ("no CUDA device found", False),
    ("SUMO is not installed (pip install 'svgnet[sumo]')", False),
    ("could not import 'svgnet_datasets': No module named 'svgnet_datasets'", False),
    ("torch.distributed unavailable or already in use", False),
    ("svgkit runs the pure-Python reference (SVGKIT_PURE_PYTHON is set)", False),
    ("svgkit runs the pure-Python reference (no compiled core: libx.so: cannot open shared object file)", False),
    ("/repo/tests/fixtures/argoverse1/x.csv: no such file", True),
])
def test_missing_data_reasons(reason, missing):
    assert missing_data(reason) is missing
