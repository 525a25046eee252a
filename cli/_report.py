"""Output helpers shared by the commands: error lines, summaries, exit codes.

Exit codes: 0 everything worked, 1 some inputs failed, 2 usage error (click's own).
Library errors become one ``error: ...`` line here, never a traceback (``-v`` adds them
for unexpected errors only).
"""

from __future__ import annotations

import contextlib
import importlib
import json
import sys
from typing import Iterator

import click

from svgkit import Report, SvgkitError, write_atomic


def error(message: str) -> None:
    click.echo(f"error: {message}", err=True)


def finish(ctx: click.Context, report: Report, report_path: str | None = None) -> None:
    """Print failures and the summary line, write the JSON report, exit with its code."""
    for _, reason in report.failed:
        error(reason)
    if report_path:
        write_atomic(report_path, json.dumps(report.as_dict(), indent=2))
    click.echo(report.summary(), err=True)
    ctx.exit(report.exit_code)


@contextlib.contextmanager
def library_errors() -> Iterator[None]:
    """Turn svgkit errors into a clean message and exit status 1."""
    try:
        yield
    except SvgkitError as e:
        error(str(e))
        sys.exit(1)


class RegistryChoice(click.Choice):
    """A ``click.Choice`` of a library registry's names (``RegistryChoice("svgnet.model", "MODELS")``),
    read when click first needs them: the choices are never written twice, and the module (and
    torch) is imported only by the command that uses it or its ``--help``."""

    def __init__(self, module: str, name: str, case_sensitive: bool = True) -> None:
        self._registry = (module, name)
        super().__init__((), case_sensitive)

    @property
    def choices(self) -> tuple[str, ...]:
        module, name = self._registry
        return tuple(getattr(importlib.import_module(module), name))

    @choices.setter
    def choices(self, value) -> None:  # click.Choice.__init__ sets it; the registry is the source
        pass


class LazyBar:
    """A click progress bar created once the job knows how many inputs it has."""

    def __init__(self, label: str) -> None:
        self.label, self.bar = label, None

    def total(self, n: int) -> None:
        self.bar = click.progressbar(length=n, label=self.label, file=sys.stderr, show_pos=True, show_eta=True)
        self.bar.__enter__()

    def update(self, k: int) -> None:
        if self.bar is not None:
            self.bar.update(k)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.__exit__(None, None, None)
