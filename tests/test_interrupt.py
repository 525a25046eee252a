"""One Ctrl-C stops an svgkit batch job cleanly (issue 10).

A real ``svgkit convert argoverse`` (Argoverse 1 sequences from the conftest ``AV1`` data, many
copies) runs in its own process group, as under a terminal; SIGINT goes to the whole group, as
Ctrl-C does. It must exit promptly with status 130 and one message, no traceback, leave no
worker behind and no temporary or partial file, and the same command run again must convert
exactly what is missing.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from lxml import etree

from conftest import AV1, process_stat

ROOT = Path(__file__).resolve().parents[1]
#: Jobs per conversion: long enough (~2 s) that an interrupt lands mid-job on a fast, quiet
#: machine, whether the CSVs are the full sample's 48 or the fixtures' 9 (a clone alone, where
#: 80 copies of 9 ended before a loaded machine's test noticed the first output).
JOBS = 3840

pytestmark = [
    pytest.mark.skipif(not (AV1 / "forecasting_sample").is_dir(), reason="Argoverse 1 sample data not present"),
    pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals and process groups"),
]


def _sources(tmp: Path) -> tuple[Path, int]:
    src = tmp / "src"
    (src / "data").mkdir(parents=True)
    csvs = sorted(AV1.glob("forecasting_sample/data/*.csv")) + sorted(AV1.glob("extra_sequences/*.csv"))
    copies = -(-JOBS // len(csvs))
    for k in range(copies):
        for p in csvs:
            shutil.copy(p, src / "data" / f"{k}_{p.name}")
    shutil.copytree(AV1 / "derived_city_centerlines", src / "map_files")
    return src, copies * len(csvs)


def _default_sigint() -> None:
    """Run in the child before exec: SIGINT back to its default, as in a terminal. A suite started
    as a background job by a shell without job control runs with SIGINT ignored, which every child
    inherits (and Python keeps), so the Ctrl-C these tests send would never arrive."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _group_alive(pgid: int) -> list[str]:
    """``pid (name)`` of each running process of the group."""
    stats = ((int(d.name), process_stat(int(d.name))) for d in Path("/proc").iterdir() if d.name.isdigit())
    return [f"{pid} ({stat[0]})" for pid, stat in stats if stat is not None and stat[1] == pgid]


def _ctrl_c(cmd: list[str], log: Path, ready, settle: float, what: str) -> tuple[int, float, str]:
    """Run ``cmd`` in its own process group (as under a terminal), wait until ``ready()``
    (then ``settle`` seconds more), send the group SIGINT as Ctrl-C does; (status, seconds it
    took to stop, its output). Failed if it outlives the signal by 30 s or leaves a process of
    its group running."""
    with open(log, "wb") as fh:
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True,
                                preexec_fn=_default_sigint)
        try:
            deadline = time.monotonic() + 120
            while not ready(proc):
                assert proc.poll() is None, log.read_text()
                assert time.monotonic() < deadline, f"no {what} within 120 s"
                time.sleep(0.01)
            time.sleep(settle)
            os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
            t0 = time.monotonic()
            try:
                rc = proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                pytest.fail(f"still running 30 s after SIGINT: {log.read_text()[-2000:]}")
            elapsed = time.monotonic() - t0
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    if Path("/proc/self/stat").exists():  # no worker (nor SUMO) outlives the command
        deadline = time.monotonic() + 5
        while _group_alive(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _group_alive(proc.pid), f"left running: {_group_alive(proc.pid)}"
    return rc, elapsed, log.read_text()


@pytest.mark.parametrize("workers", [2, 1])
def test_ctrl_c_stops_convert_and_a_rerun_resumes(tmp_path, workers):
    src, total = _sources(tmp_path)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "cli.svgkit", "convert", "argoverse", str(src), str(out), "--workers", str(workers)]
    rc, elapsed, text = _ctrl_c(cmd, tmp_path / "log.txt", lambda proc: any(out.rglob("*.svg")), 0.1, "output")
    assert elapsed < 5, f"took {elapsed:.1f} s to stop (status {rc}): {text[-2000:]}"
    assert rc == 130, text
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
    assert "error: interrupted" in text
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")], "temporary files left"
    done = sorted(out.rglob("*.svg"))
    assert 0 < len(done) < total, f"{len(done)} of {total}: the interrupt came too late to test anything"
    for p in done:  # every file that is there is whole
        etree.parse(str(p))

    again = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    m = re.search(r"([\d,]+) converted, ([\d,]+) skipped, 0 failed", again.stderr)
    assert m, again.stderr
    converted, skipped = (int(g.replace(",", "")) for g in m.groups())
    assert skipped == len(done) and converted + skipped == total
    assert len(list(out.rglob("*.svg"))) == total


@pytest.mark.skipif(shutil.which("true") is None, reason="needs a POSIX userland")
def test_ctrl_c_stops_simulate_with_workers(tmp_path):
    """Parallel SUMO runs: the workers and their SUMO processes stop too, the rerun resumes."""
    from svgkit.datasets import sumo

    try:
        sumo.find_sumo()
    except sumo.SumoNotInstalledError:
        pytest.skip("SUMO is not installed")
    out = tmp_path / "sim"
    cmd = [sys.executable, "-m", "cli.svgkit", "simulate", "sumo", str(out), "--scenes", "2000", "--workers", "2"]
    def simulating(proc) -> bool:
        # Interrupt once the workers are simulating: a SUMO process runs in the group (a fixed
        # wait could fall into the pool's start-up). simulation.json is written just before.
        return (out / "simulation.json").exists() and (not Path("/proc/self/stat").exists() or any(
            "sumo" in p.split("(", 1)[1].split(")", 1)[0] for p in _group_alive(proc.pid)))

    rc, elapsed, text = _ctrl_c(cmd, tmp_path / "log.txt", simulating, 0.5, "SUMO process")
    assert elapsed < 5 and rc == 130, (elapsed, rc, text)
    assert "Traceback" not in text and "error: interrupted" in text, text
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")], "temporary files left"


def test_ctrl_c_stops_fonts_with_workers_and_a_rerun_resumes(tmp_path):
    """svgkit fonts --workers 2 --decorate: the workers stop, no temporary file stays, and the rerun
    writes exactly what is missing (files newer than their font are kept)."""
    pytest.importorskip("fontTools")
    from test_fonts import build_font

    fonts = tmp_path / "fonts"
    fonts.mkdir()
    for k in range(60):
        build_font(fonts / f"f{k:03d}.ttf", family=f"Family {k:03d}", style="Regular")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "cli.svgkit", "fonts", str(fonts), "-o", str(out), "--workers", "2",
           "--decorate", "outline"]
    rc, elapsed, text = _ctrl_c(cmd, tmp_path / "log.txt", lambda proc: any(out.rglob("*.svg")), 0.3, "glyph file")
    assert elapsed < 5 and rc == 130, (elapsed, rc, text)
    assert "Traceback" not in text and "error: interrupted" in text, text
    assert not [p for p in out.rglob("*") if ".tmp" in p.name], "temporary files left"
    done = sorted(out.rglob("*.svg"))
    assert 0 < len(done) < 60 * 2 * 62, f"{len(done)} files: the interrupt came too late to test anything"
    for p in done:  # every file that is there is whole
        etree.parse(str(p))
    again = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    m = re.search(r"120 fonts extracted \(60 families; 60 of the fonts synthetic\), 7,440 glyph files "
                  r"\(([\d,]+) written, ([\d,]+) up to date\)", again.stderr)
    assert m, again.stderr
    assert int(m.group(2).replace(",", "")) == len(done)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_convert_killed_at_a_random_point_leaves_only_whole_files_and_a_rerun_completes(tmp_path, seed):
    """Fault injection: SIGKILL (no clean-up possible) at a seeded random moment of a 2-worker
    conversion. Whatever stands under its final name must be a complete scene, and the rerun
    converts exactly the rest and clears the killed run's temporary files."""
    import random

    from svgkit.scenes import scene as svgscene

    src, total = _sources(tmp_path)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "cli.svgkit", "convert", "argoverse", str(src), str(out), "--workers", "2"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not any(out.rglob("*.svg")) and proc.poll() is None:
            assert time.monotonic() < deadline, "no output within 120 s"
            time.sleep(0.005)
        time.sleep(random.Random(seed).uniform(0.0, 0.3))
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    done = sorted(out.rglob("*.svg"))
    for p in done:
        svgscene.read(p, future=True)  # complete and valid: parses as a scene, with its future
    again = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    m = re.search(r"([\d,]+) converted, ([\d,]+) skipped, 0 failed", again.stderr)
    assert m, again.stderr
    converted, skipped = (int(g.replace(",", "")) for g in m.groups())
    assert skipped == len(done) and converted + skipped == total
    assert len(list(out.rglob("*.svg"))) == total
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")], "temporary files left"


_SIGNALS_DURING_READS = r"""
import os, signal, sys, threading, time
from svgkit.datasets.argoverse1 import _read_arrow
from svgkit.errors import InputError

got, errors, sent = [], [], [0]
signal.signal(signal.SIGINT, lambda signum, frame: got.append(signum))
stop = threading.Event()

def send():
    while not stop.wait(0.004):
        os.kill(os.getpid(), signal.SIGINT)
        sent[0] += 1

threading.Thread(target=send, daemon=True).start()
t0 = time.monotonic()
while time.monotonic() - t0 < 1.5:
    try:
        _read_arrow(sys.argv[1])
    except InputError as e:
        errors.append(str(e))
stop.set()
time.sleep(0.05)
print(sent[0], len(got), len(errors), errors[:1])
"""


def test_ctrl_c_during_pyarrow_reads_is_never_lost_nor_blamed_on_the_file(tmp_path):
    """pyarrow's own SIGINT handling (a handler swapped in around each read) lost about 1 in 8
    interrupts of a loop of small reads, which let a batch run on to its end (the flake of the
    test above in the pure-Python pass, where every CSV goes through pyarrow), and turned others
    into ArrowCancelled, which the reader reported as a damaged file. svgkit turns it off."""
    csv = next(iter(sorted(AV1.glob("forecasting_sample/data/*.csv"))))
    run = subprocess.run([sys.executable, "-c", _SIGNALS_DURING_READS, str(csv)], cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    sent, got, errors, first = run.stdout.split(maxsplit=3)
    # With pyarrow's handler about 60 % of these signals failed a read (ArrowCancelled); without
    # it none can. How many arrive is not asserted: on a busy machine several signals land
    # within one read and coalesce into one delivery.
    assert int(errors) == 0, f"{errors} good reads failed by an interrupt, e.g. {first}"
    assert int(sent) > 50 and int(got) > 0, (sent, got)
