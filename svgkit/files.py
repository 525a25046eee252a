"""Jobs over many files: finding them, writing each atomically, a worker pool that stops on
Ctrl-C, and the :class:`Report` of a job that never stops on one bad file.

Each input either succeeds, is skipped (with a reason, e.g. up to date) or fails with a
message that names the file and the problem; the job finishes the rest.
Exit codes: 0 all good, 1 some inputs failed (2 is left to the CLI for usage errors).

Interrupts: one Ctrl-C (SIGINT) stops a job at once. Worker processes (:func:`worker_pool`)
ignore SIGINT, the parent gets the KeyboardInterrupt and terminates them; a worker that is
terminated mid-write removes its temporary file (see :func:`write_atomic`); one that has to be
killed cannot, and the job removes it (:func:`remove_temporaries`). So no partial output is left
and a rerun resumes with what is missing.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import sys
import tempfile
import threading
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Iterator

import numpy as np

from .errors import InputError, OutputError, SvgkitError, printable
from .tensors import CommandTensors


def _blocking_file(folder: Path) -> Path | None:
    """The first ancestor of ``folder`` (itself included) that exists but is not a folder."""
    for p in (folder, *folder.parents):
        if p.exists() or p.is_symlink():
            return None if p.is_dir() else p
    return None


def check_output_folder(folder: str | os.PathLike) -> None:
    """Make sure files can be written in ``folder`` (created if missing), before a batch starts.

    Raises :class:`~svgkit.errors.OutputError` naming the folder: a file stands where it or a
    parent should be, or creating a file in it fails (read-only, no permission).
    """
    folder = Path(folder)
    blocker = _blocking_file(folder)
    if blocker is not None:
        raise OutputError(f"{folder}: cannot write there: {blocker} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".svgkit-write-check.", suffix=".tmp", dir=folder)
        os.close(fd)
        os.unlink(tmp)
    except OSError as e:
        raise OutputError(f"{folder}: cannot write there: {e.strerror or e}") from None


def write_atomic(path: str | os.PathLike, data: str | bytes) -> None:
    """Write a file through a temporary file in the same folder and ``os.replace``.

    Readers see the old file or the new one, never half of one; a crash or an interrupt
    leaves no partial file (the temporary one is removed on any exception).

    Raises :class:`~svgkit.errors.OutputError` (an OSError too) naming ``path`` when it cannot
    be written: it is a folder, a file stands where a parent folder should be, the folder is
    read-only, the disk is full.
    """
    target = Path(path)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    if target.is_dir():
        raise OutputError(f"{target}: is a folder; name a file to write")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        blocker = _blocking_file(target.parent)
        why = f"{blocker} is a file, not a folder" if blocker is not None else (e.strerror or str(e))
        raise OutputError(f"{target}: cannot write: {why}") from None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as e:
        raise OutputError(f"{target}: cannot write: {e.strerror or e}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
        # mkstemp makes the file 0600; give it the mode an ordinary open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException as e:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(e, OSError) and not isinstance(e, OutputError):
            raise OutputError(f"{target}: cannot write: {e.strerror or e}") from None
        raise


def remove_temporaries(targets: Iterable[str | os.PathLike]) -> None:
    """Remove the temporary files :func:`write_atomic` left of these outputs.

    A worker that is SIGKILLed mid-write (by :func:`worker_pool` after its grace period, by
    the OOM killer, by power loss) cannot remove its ``.<name>.<random>.tmp``; a job calls this
    before it writes and after an interrupt. Only the temporary files of the outputs named, so
    a concurrent job writing other files into the same folders is not disturbed.
    """
    by_folder: dict[Path, set[str]] = {}
    for t in targets:
        t = Path(t)
        by_folder.setdefault(t.parent, set()).add(t.name)
    for folder, names in by_folder.items():
        try:
            entries = list(os.scandir(folder))
        except OSError:  # not made yet, or unreadable: nothing of ours in it
            continue
        for entry in entries:
            n = entry.name
            # mkstemp's random part has no dot, so the output's name is all before the last one.
            if n.startswith(".") and n.endswith(".tmp") and n[1:-4].rpartition(".")[0] in names:
                try:
                    os.unlink(entry.path)
                except OSError:
                    pass



@dataclass
class Report:
    """What a batch job did. ``failed`` and ``skipped`` hold ``(input, reason)`` pairs."""

    done: list[str] = field(default_factory=list)
    skipped: list[tuple[str, str]] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)
    verb: str = "done"

    @property
    def exit_code(self) -> int:
        return 1 if self.failed else 0

    def summary(self) -> str:
        parts = [f"{len(self.done):,} {self.verb}"]
        if self.skipped:
            parts.append(f"{len(self.skipped):,} skipped")
        parts.append(f"{len(self.failed):,} failed")
        return ", ".join(parts)

    def as_dict(self) -> dict:
        return {"done": self.done, "skipped": [list(s) for s in self.skipped],
                "failed": [list(f) for f in self.failed], "summary": self.summary()}


def describe_error(name: str, exc: BaseException, verbose: bool = False) -> str:
    """A one-line message for a failed input; library errors already name the file.

    An :class:`~svgkit.errors.OutputError` names the output it could not write, so it is
    not put under the input's name. Non-printable characters are escaped
    (:func:`~svgkit.errors.printable`): messages may quote hostile input.
    """
    name = printable(name)
    if isinstance(exc, OutputError):
        return str(exc)
    if isinstance(exc, SvgkitError):
        msg = str(exc)
        return msg if name in msg else f"{name}: {msg}"
    if isinstance(exc, OSError):
        return f"{name}: {printable(exc.strerror or exc)}"
    text = f"{name}: internal error: {type(exc).__name__}: {printable(exc, limit=500)}"
    if verbose:
        text += "\n" + traceback.format_exc()
    return text


# -- worker processes that one Ctrl-C stops ------------------------------------------------------

#: Seconds a terminated worker has to clean up and exit before it is killed.
_TERMINATE_GRACE_S = 2.0


def _on_sigterm(signum, frame) -> None:
    # Raised where the worker is: write_atomic removes its temporary file, subprocess.run
    # kills its child, temporary folders are deleted.
    raise SystemExit(128 + signum)


def _worker_start(initializer: Callable | None, initargs: tuple) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole process group: the parent handles it
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # born blocked (worker_pool): now ignored
    signal.signal(signal.SIGTERM, _on_sigterm)
    if initializer is not None:
        initializer(*initargs)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def start_method() -> str:
    """``fork`` where it is available and safe (Linux), else ``spawn``."""
    return "fork" if "fork" in mp.get_all_start_methods() and sys.platform != "darwin" else "spawn"


@contextlib.contextmanager
def worker_pool(workers: int, initializer: Callable | None = None, initargs: tuple = (),
                method: str | None = None) -> Iterator[mp.pool.Pool]:
    """A :class:`multiprocessing.pool.Pool` whose workers ignore SIGINT.

    Leaving the block normally closes and joins the pool; leaving it by an exception (a
    KeyboardInterrupt from Ctrl-C above all) terminates the workers at once (SIGTERM, which
    they turn into SystemExit to clean up) and re-raises. A second Ctrl-C during that
    clean-up is ignored; a Ctrl-C while the workers start is raised on entering the block.
    """
    ctx = mp.get_context(method or start_method())
    # While the workers start, a Ctrl-C is recorded, not acted on, and raised on entering the
    # block below (where the pool is terminated): ignored, as before, it was lost and the job ran
    # on. The handler is process-wide (another thread may take the signal); SIGINT is also
    # blocked in this thread, which the workers inherit (a fork, a spawn's exec), so none of them
    # can die of it before it ignores it (_worker_start). Without pthread_sigmask: only recorded.
    main = _main_thread()
    caught: list[int] = []
    handler = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum)) if main else None
    if main and handler is None:  # installed by no Python code: Python's own is the one to go back to
        handler = signal.default_int_handler
    masks = main and hasattr(signal, "pthread_sigmask")
    if masks:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        pool = ctx.Pool(workers, initializer=_worker_start, initargs=(initializer, initargs))
    finally:
        if masks:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # a pending one is recorded now
        if main:
            signal.signal(signal.SIGINT, handler)  # (signal.signal runs pending handlers first)
    try:
        if caught:
            raise KeyboardInterrupt
        yield pool
    except BaseException:
        if main:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            # Pool.terminate() SIGTERMs the workers and joins them; a worker that does not
            # leave within the grace period (seen rarely: stuck in its SystemExit clean-up, or
            # slow under load) is SIGKILLed, so one Ctrl-C always ends the job; its temporary file
            # stays, and the caller removes it (remove_temporaries).
            stopper = threading.Thread(target=pool.terminate, daemon=True)
            stopper.start()
            stopper.join(_TERMINATE_GRACE_S)
            if stopper.is_alive():
                for proc in list(getattr(pool, "_pool", ())):
                    if proc.is_alive():
                        proc.kill()
                stopper.join(_TERMINATE_GRACE_S)
        finally:
            if main:
                signal.signal(signal.SIGINT, handler)
        raise
    pool.close()
    pool.join()


def find_svgs(inputs: Iterable[str | os.PathLike]) -> list[Path]:
    """Files named directly plus every ``*.svg`` under named folders, sorted, no duplicates.

    Raises InputError for an input that does not exist.
    """
    out: list[Path] = []
    seen: set[Path] = set()
    for item in inputs:
        p = Path(item)
        if p.is_dir():
            found = sorted(q for q in p.rglob("*") if q.suffix.lower() == ".svg" and q.is_file())
        elif p.exists():
            found = [p]
        else:
            raise InputError(f"{p}: no such file or folder")
        for q in found:
            if q not in seen:
                seen.add(q)
                out.append(q)
    return out


def each(paths: Iterable[Path], fn: Callable[[Path], object], report: Report,
         verbose: bool = False) -> Iterator[tuple[Path, object]]:
    """Apply ``fn`` to each path, recording failures in ``report``; yields the successes."""
    for p in paths:
        try:
            result = fn(p)
        except Exception as e:  # one bad file never stops the batch
            report.failed.append((str(p), describe_error(str(p), e, verbose)))
            continue
        report.done.append(str(p))
        yield p, result


def tensorize_files(paths: list[Path], out: str | os.PathLike, max_paths: int = 64, max_commands: int = 64,
                    quantize: int | None = None, progress: Callable[[int], None] | None = None,
                    verbose: bool = False) -> Report:
    """Tensorize many SVG files into one ``.npz`` (written atomically).

    The file holds every :class:`~svgkit.tensors.CommandTensors` field stacked on a new first
    axis ``N`` (one entry per file that loaded), plus ``files`` ([N] str, the sources) and
    ``max_paths``/``max_commands``/``quantize`` as 0-d arrays (quantize -1 when off).
    """
    from .ingest import tensorize

    if Path(out).is_dir():
        raise OutputError(f"{out}: is a folder; name the .npz file to write")
    check_output_folder(Path(out).parent)
    report = Report(verb="tensorized")
    stacks: dict[str, list[np.ndarray]] = {}
    names: list[str] = []

    def one(p: Path) -> CommandTensors:
        try:
            return tensorize(p, max_paths=max_paths, max_commands=max_commands, quantize=quantize)
        finally:
            if progress is not None:
                progress(1)

    for p, t in each(paths, one, report, verbose):
        names.append(str(p))
        for k, v in t.as_dict().items():
            stacks.setdefault(k, []).append(v)
    arrays = {k: np.stack(v) for k, v in stacks.items()}
    arrays["files"] = np.array(names, dtype=str)
    arrays["max_paths"] = np.array(max_paths)
    arrays["max_commands"] = np.array(max_commands)
    arrays["quantize"] = np.array(-1 if quantize is None else quantize)
    import io

    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    write_atomic(out, buf.getvalue())
    return report
