"""svgkit stands alone: no torch, no click; every CLI command answers --help."""

from __future__ import annotations

import subprocess
import sys

import pytest
from click.testing import CliRunner


def test_svgkit_imports_and_works_without_torch():
    code = ("import sys; sys.modules['torch'] = None; sys.modules['click'] = None\n"
            "import svgkit, svgkit.files, svgkit.render, svgkit.write\n"
            "d = svgkit.load('<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 1 1\"><rect width=\"1\" height=\"1\"/></svg>')\n"
            "d.to_tensors(); print(len(d.paths))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "1"


def _commands(group, prefix=()):
    import click

    for name, cmd in group.commands.items():
        yield prefix + (name,)
        if isinstance(cmd, click.Group):
            yield from _commands(cmd, prefix + (name,))


@pytest.mark.parametrize("tool", ["svgkit", "svgnet"])
def test_every_command_has_help(tool):
    import importlib

    main = importlib.import_module(f"cli.{tool}").main
    runner = CliRunner()
    assert runner.invoke(main, ["--help"]).exit_code == 0
    for path in _commands(main):
        result = runner.invoke(main, [*path, "--help"])
        assert result.exit_code == 0, (path, result.output)
