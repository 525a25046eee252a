"""The base install is svgkit alone: a fresh venv, ``pip install`` of the project without extras,
then svgkit loads an SVG, makes its tensors and writes it back, with the compiled core built by
that install, while torch, pyarrow and fontTools (the svgnet, datasets and fonts extras) are
not there.

The install needs the package index (numpy, lxml, cairosvg... and setuptools for the build);
pip's cache makes repeats fast. Without it the test skips saying so, and fails under CI
(env ``CI`` set), where the index must be reachable.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import _strict

ROOT = Path(__file__).resolve().parent.parent
#: What the build reads: pyproject.toml's packages and metadata, setup.py's extension.
SOURCES = ["pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "svgkit", "svgnet", "cli"]
#: Words in pip's output that mean the package index could not be reached.
OFFLINE = ("NewConnectionError", "Name or service not known", "Temporary failure in name resolution",
           "Network is unreachable", "No matching distribution found", "ConnectTimeout", "ReadTimeout")

CHECK = """
import importlib.util, json, sys
import svgkit
d = svgkit.load('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10">'
                '<rect width="4" height="2"/><circle cx="5" cy="5" r="3"/></svg>')
t = d.to_tensors(max_paths=4, max_commands=16)
back = svgkit.from_tensors(t).to_svg(precision=3)
print(json.dumps({
    "file": svgkit.__file__, "accelerated": svgkit.ACCELERATED, "paths": len(d.paths),
    "commands": list(t.commands.shape), "svg": back.startswith("<svg"),
    "present": [m for m in ("torch", "pyarrow", "fontTools", "brotli", "pytest")
                if importlib.util.find_spec(m) is not None],
}))
"""


def _run(cmd: list, env: dict, cwd: Path, timeout: float) -> subprocess.CompletedProcess:
    return subprocess.run([str(c) for c in cmd], env=env, cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.skipif(bool(os.environ.get("SVGKIT_PURE_PYTHON")),
                    reason="the install test runs in the suite's first pass only (SVGKIT_PURE_PYTHON is set)")
def test_base_install_is_svgkit_without_torch(tmp_path):
    # A copy of the sources without built files: the install compiles the core itself.
    src = tmp_path / "src"
    src.mkdir()
    skip = shutil.ignore_patterns("__pycache__", "*.so", "*.pyd", "*.egg-info", "build")
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name, ignore=skip)
        else:
            shutil.copy2(ROOT / name, src / name)
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "SVGKIT_PURE_PYTHON", "SUMO_HOME")}
    env["PYTHONNOUSERSITE"] = "1"
    venv = tmp_path / "venv"
    bindir = venv / ("Scripts" if sys.platform == "win32" else "bin")
    python = bindir / "python"

    started = time.monotonic()
    # Without system site packages (the venv default), so nothing of the test's own venv leaks in.
    made = _run([sys.executable, "-m", "venv", venv], env, tmp_path, 120)
    assert made.returncode == 0, made.stderr
    pip = _run([python, "-m", "pip", "install", "--quiet", src], env, tmp_path, 600)
    install_s = time.monotonic() - started
    if pip.returncode != 0 and any(word in pip.stdout + pip.stderr for word in OFFLINE):
        last = (pip.stderr.strip().splitlines() or ["(no output)"])[-1]
        message = f"the package index is not reachable, so the base install cannot be tested: {last}"
        if _strict():
            pytest.fail(message + "\nCI (env CI is set) needs it: the index is reachable there")
        pytest.skip(message)
    assert pip.returncode == 0, pip.stdout + pip.stderr

    out = _run([python, "-c", CHECK], env, tmp_path, 120)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    assert Path(got["file"]).resolve().is_relative_to(venv.resolve()), got["file"]  # not the checkout's
    assert got["accelerated"] is True, "the install did not build svgkit._core (setup.py)"
    assert (got["paths"], got["commands"], got["svg"]) == (2, [4, 16], True)
    assert got["present"] == [], f"the base install brought {got['present']}: they belong in extras"

    # The svgkit command is a script of the base install; --help imports its whole group.
    cli = _run([bindir / "svgkit", "--help"], env, tmp_path, 120)
    assert cli.returncode == 0 and "tensorize" in cli.stdout, cli.stdout + cli.stderr
    # A command that needs an extra says which, in one line.
    sumo = _run([bindir / "svgkit", "simulate", "sumo", tmp_path / "sim", "--scenes", "1"], env, tmp_path, 120)
    assert sumo.returncode == 1 and "pip install 'svgnet[sumo]'" in sumo.stderr, sumo.stdout + sumo.stderr
    fixtures = ROOT / "tests" / "fixtures"
    for command, extra in ((["convert", "argoverse", fixtures / "argoverse2", tmp_path / "scenes"], "datasets"),
                           (["fonts", fixtures / "fonts", "-o", tmp_path / "glyphs"], "fonts")):
        got = _run([bindir / "svgkit", *command], env, tmp_path, 120)
        assert got.returncode == 1 and f"pip install 'svgnet[{extra}]'" in got.stderr, got.stdout + got.stderr
        assert "internal error" not in got.stderr, got.stderr  # one clear line, not one per input
    # The svgnet command is installed too; without torch it says which extra brings it.
    got = _run([bindir / "svgnet", "info"], env, tmp_path, 120)
    assert got.returncode == 1 and "pip install 'svgnet[svgnet]'" in got.stderr, got.stdout + got.stderr
    assert "Traceback" not in got.stderr, got.stderr
    print(f"base install into a fresh venv: {install_s:.1f} s")
