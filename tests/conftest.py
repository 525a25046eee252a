"""Shared test helpers: SVG snippets, pixel comparison of two renderings, the data fixtures.

The real data the tests read ships in ``tests/fixtures`` (``scripts/make_fixtures.py`` makes it
from ``../shared/data``), so the suite runs on a bare clone. Tests over the *full* data sets in
``../shared/data`` are marked ``full_data`` and skip, saying so, when it is not there.

When the environment variable ``CI`` is set (not empty, ``0`` or ``false``; ``.ci/run`` sets it),
a skip whose reason says that data or a fixture is missing fails instead (``full_data`` tests
excepted): only tests that need a GPU or an optional extra may skip there.
"""

from __future__ import annotations

import io
import os
import re
from pathlib import Path

import numpy as np
import pytest

FIXTURES = Path(__file__).parent / "fixtures"
AV1 = FIXTURES / "argoverse1"
AV2 = FIXTURES / "argoverse2"
#: The full data sets, optional: beside the repository when there (``full_data`` tests only).
SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"

#: A skip reason that says something is not there, and names data (or is an empty
#: parametrization, as a glob over absent data gives): "the data is missing". A GPU or an
#: optional extra missing ("no CUDA device", "SUMO is not installed") is not.
_MISSING = re.compile(r"not present|not found|no such file|does not exist|missing|absent|\bno\b|"
                      r"not available|unavailable", re.IGNORECASE)
_DATA = re.compile(r"data|fixture|sample|folder|director|\.(csv|json|parquet|svg|png|ttf)\b",
                   re.IGNORECASE)
_EMPTY = re.compile(r"got empty parameter set")


def missing_data(reason: str) -> bool:
    """Whether a skip reason says that data or a fixture is missing."""
    if "could not import" in reason:  # pytest.importorskip: a module (an optional extra) missing
        return False
    return bool(_EMPTY.search(reason) or (_MISSING.search(reason) and _DATA.search(reason)))


def full_data_params(fixture_paths: list[Path], shared_dir: Path, pattern: str, fixture_dir: Path,
                     name=lambda p: p.stem) -> list:
    """Parameters for a test over files: the fixture files, then the files of the full set in
    ``shared_dir`` that the fixtures do not have (marked ``full_data``, ids ``full-<name(path)>``);
    when ``shared_dir`` is not there, one ``full_data`` parameter that skips saying so."""
    params = [pytest.param(p, id=name(p)) for p in fixture_paths]
    have = {p.relative_to(fixture_dir) for p in fixture_paths}
    if not shared_dir.is_dir():
        return params + [pytest.param(None, id="full-set", marks=[pytest.mark.full_data, pytest.mark.skip(
            reason=f"optional full data set {shared_dir} not present (tests/fixtures covers the suite)")])]
    extra = [p for p in sorted(shared_dir.glob(pattern)) if p.relative_to(shared_dir) not in have]
    return params + [pytest.param(p, id=f"full-{name(p)}", marks=pytest.mark.full_data) for p in extra]


def _strict() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def _skip_reason(rep) -> str:
    lr = rep.longrepr
    if isinstance(lr, tuple) and len(lr) == 3:
        return str(lr[2])
    return str(lr)


def _fail_missing_data_skip(rep, exempt: bool) -> None:
    if not (rep.skipped and _strict()) or exempt or hasattr(rep, "wasxfail"):
        return
    reason = _skip_reason(rep)
    if missing_data(reason):
        rep.outcome = "failed"
        rep.longrepr = (f"{reason}\nCI (env CI is set) does not allow skipping for missing data: the fixtures "
                        f"belong in tests/fixtures (scripts/make_fixtures.py), or mark the test full_data")


def pytest_configure(config):
    config.addinivalue_line("markers", "full_data: reads the full data sets in ../shared/data; "
                                       "may skip when they are not there, also in CI")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    _fail_missing_data_skip(outcome.get_result(), item.get_closest_marker("full_data") is not None)


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    _fail_missing_data_skip(outcome.get_result(), False)


def svg(body: str, viewbox: str = "0 0 100 100", extra: str = "") -> str:
    """A minimal SVG document around ``body``."""
    return (f'<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" '
            f'viewBox="{viewbox}" {extra}>{body}</svg>')


def pixels(svg_text: str | bytes, size: int = 128) -> np.ndarray:
    """Render with cairosvg to [size, size, 3] uint8 RGB over white."""
    import cairocffi

    from svgkit.render import render_png

    png = render_png(svg_text, width=size, height=size, background="white")
    surf = cairocffi.ImageSurface.create_from_png(io.BytesIO(png))
    buf = np.frombuffer(surf.get_data(), dtype=np.uint8).reshape(surf.get_height(), surf.get_stride() // 4, 4)
    return buf[:, : surf.get_width(), 2::-1].copy()  # BGRA (opaque here) -> RGB


def process_stat(pid: int) -> tuple[str, int] | None:
    """``(name, process group)`` of a running process from /proc (Linux), or None once it has
    ended; a zombie waiting for its reaper (state ``Z``) has ended too."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    name, fields = stat[stat.index("(") + 1: stat.rindex(")")], stat[stat.rindex(")") + 2:].split()
    return None if fields[0] == "Z" else (name, int(fields[2]))


def differing_share(a: np.ndarray, b: np.ndarray, tol: int = 32) -> float:
    """Share of pixels where any channel differs by more than ``tol``."""
    return float((np.abs(a.astype(int) - b.astype(int)).max(axis=-1) > tol).mean())


@pytest.fixture
def no_torch(monkeypatch):
    """Make ``import torch`` fail, for checking that svgkit never needs it."""
    import sys

    monkeypatch.setitem(sys.modules, "torch", None)


@pytest.fixture(scope="session")
def converted_av1(tmp_path_factory) -> list[Path]:
    """The fixture's 5 AV1 sample sequences converted into scene SVGs, once per session.
    Shared by the tests that only read them: nothing may be written into their folder."""
    from svgkit.datasets import convert

    out = tmp_path_factory.mktemp("converted-av1")
    report = convert.run(AV1 / "forecasting_sample" / "data", out, maps=AV1 / "derived_city_centerlines")
    assert not report.failed and len(report.done) == 5
    return sorted(out.glob("*.svg"))

