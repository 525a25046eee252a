"""Finding SUMO and running its tools: the ``eclipse-sumo`` wheel or ``$SUMO_HOME``, sumolib,
tool runs whose failures carry the end of their error output, and derived seeds."""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import os
import re
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import SvgkitError, UnsupportedError

MIN_SUMO = (1, 24)          # the first release that writes its outputs as CSV (--output.format)
INSTALL_HINT = "install the sumo extra: pip install 'svgnet[sumo]' (the eclipse-sumo wheel) or set SUMO_HOME"


class SumoNotInstalledError(UnsupportedError):
    """SUMO (its binaries and tools) cannot be found."""


class SimulationError(SvgkitError):
    """A SUMO tool failed; the message holds the end of its error output."""


@dataclass(frozen=True)
class Sumo:
    home: Path
    version: str

    def bin(self, name: str) -> str:
        return str(self.home / "bin" / name)

    @property
    def tools(self) -> Path:
        return self.home / "tools"

    def env(self) -> dict[str, str]:
        env = dict(os.environ)
        env["SUMO_HOME"] = str(self.home)
        return env


def find_sumo() -> Sumo:
    """The ``eclipse-sumo`` wheel, else ``$SUMO_HOME``. Raises :class:`SumoNotInstalledError`."""
    home: Path | None = None
    version = ""
    try:
        import sumo  # the eclipse-sumo wheel: binaries in sumo/bin, tools in sumo/tools

        home = Path(sumo.SUMO_HOME)
        version = str(getattr(sumo, "__version__", ""))
    except ImportError:
        if os.environ.get("SUMO_HOME"):
            home = Path(os.environ["SUMO_HOME"])
    if home is None or not (home / "bin" / "sumo").exists() or not (home / "tools" / "randomTrips.py").exists():
        where = f" (looked in {home})" if home is not None else ""
        raise SumoNotInstalledError(f"SUMO is not installed{where}: {INSTALL_HINT}")
    if not version or version == "0.0.0":
        out = subprocess.run([str(home / "bin" / "sumo"), "--version"], capture_output=True, text=True)
        m = re.search(r"sumo (?:Version )?v?(\S+)", out.stdout)
        version = m.group(1) if m else "unknown"
    parts = re.match(r"(\d+)\.(\d+)", version)
    if parts and (int(parts.group(1)), int(parts.group(2))) < MIN_SUMO:
        raise SumoNotInstalledError(f"SUMO {version} in {home} is too old: this needs {MIN_SUMO[0]}.{MIN_SUMO[1]} "
                                    f"or newer (CSV outputs); {INSTALL_HINT}")
    return Sumo(home, version)


def sumolib_of(sumo: Sumo):
    """Import sumolib: an installed one, else the copy in SUMO's tools folder."""
    try:
        import sumolib  # noqa: F401
        import sumolib.net
    except ImportError:
        sys.path.append(str(sumo.tools))
        try:
            import sumolib  # noqa: F401
            import sumolib.net
        except ImportError as e:
            raise SumoNotInstalledError(f"sumolib not found in {sumo.tools}: {INSTALL_HINT}") from e
        finally:
            sys.path.remove(str(sumo.tools))
    return sumolib


#: Linux's prctl option that sends a process a signal when the thread that started it ends.
_PR_SET_PDEATHSIG = 1


@functools.cache
def _prctl():
    """libc's prctl, looked up once in the parent (the child between fork and exec only calls
    it); None off Linux."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


def _die_with(parent: int, prctl) -> None:
    """In a tool's process before exec: SIGKILL it when ``parent`` ends. A simulate worker that
    the pool had to SIGKILL (svgkit.files.worker_pool, its grace period over) cannot stop its SUMO
    itself, which would otherwise simulate on for minutes, orphaned, holding a core."""
    prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # it ended before the prctl took effect
        os._exit(1)


def run_tool(cmd: list[str], sumo: Sumo, cwd: Path, what: str) -> subprocess.CompletedProcess:
    """Run one SUMO tool in ``cwd``; its failure raises SimulationError with the end of its error
    output. The tool never outlives this process (Linux)."""
    prctl = _prctl()
    pre = functools.partial(_die_with, os.getpid(), prctl) if prctl is not None else None
    out = subprocess.run(cmd, cwd=cwd, env=sumo.env(), capture_output=True, text=True, preexec_fn=pre)
    if out.returncode != 0:
        tail = "\n".join((out.stderr or out.stdout).strip().splitlines()[-8:])
        raise SimulationError(f"{what} failed (exit {out.returncode}): {tail}")
    return out


def seeds(seed: int, *key: int, n: int = 1) -> list[int]:
    """Independent non-negative 31-bit seeds derived from ``seed`` and ``key``."""
    state = np.random.SeedSequence([seed % 2**32, *key]).generate_state(n)
    return [int(s) % 2**31 for s in state]
