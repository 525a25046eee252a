"""Conformance benchmark: does svgkit's normalized output render the same as its input?

For every case this renders the original SVG and ``svgkit.load(path).to_svg()``
with cairosvg at the same pixel size and compares the two images (see
:mod:`benchmarks._compare`). It is a measurement, not a test: it exits 0 whatever
the agreement, unless ``--min-share`` is given and not met (exit 1), or the
script itself fails.

Suites (``--suite``, default ``all``):

``resvg``
    The resvg test cases under ``--data`` (default ``../shared/data/resvg-tests``
    relative to the repository root): ``shapes/**/NAME.svg`` and
    ``structure/**/NAME.svg``, each with a reference rendering ``NAME.png``.
    Cases are rendered at the reference PNG's size (300x300 px for most, for a
    200x200 viewBox), unless ``--size`` is given. As an informative extra, both
    renderings are compared with resvg's reference PNG; cairosvg is a more
    lenient renderer than resvg, so many originals do not match it either.
``icons``
    Every ``**/*.svg`` under each ``--corpus`` folder (default ``.cache/corpora``,
    filled by ``scripts/fetch_corpora.py``), grouped by npm package (the path
    part after ``node_modules``, e.g. ``@mdi/svg``). Rendered at 96x96 px by
    default: icons are mostly drawn on a 24x24 (or 16x16) grid, and 4 px per unit
    keeps 1-unit strokes several pixels wide, so that a misplaced stroke shows
    up well above the anti-aliasing tolerance.

Comparison: both images are composited over white; a pixel differs when any
channel differs by more than ``--channel-tolerance`` (default 32, out of 255);
the renderings agree when at most ``--max-diff-share`` of the pixels differ
(default 0.005, i.e. 0.5 %). Each case ends in exactly one status:

* ``cannot_render``: cairosvg fails on the original (e.g. it needs an external
  resource, which is always refused); excluded from the agreement share.
* ``load_failure``: ``svgkit.load`` or ``Drawing.to_svg`` raised.
* ``agree`` / ``disagree``: the comparison result; a normalized output that
  cairosvg cannot render counts as a disagreement.

Agreement share = agree / (cases - cannot_render). The load success share
counts every case svgkit loaded and wrote, whether cairosvg could render it or not.

Examples::

    .venv/bin/python benchmarks/conformance.py --suite resvg
    .venv/bin/python benchmarks/conformance.py --suite icons --limit 500 --save-diffs /tmp/diffs
    .venv/bin/python benchmarks/conformance.py --identity   # the harness must agree with itself: 100 %
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import random
import re
import signal
import sys
import time
import traceback
from collections import Counter, defaultdict
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any, Literal

# Running as `python benchmarks/conformance.py` puts benchmarks/ (not the
# repository root) on sys.path; svgkit and the benchmarks package live at the root.
REPO_ROOT = Path(__file__).resolve().parents[1]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from benchmarks import _compare  # noqa: E402

DEFAULT_RESVG_DATA = REPO_ROOT / ".." / "shared" / "data" / "resvg-tests"
DEFAULT_CORPUS = REPO_ROOT / ".cache" / "corpora"
RESVG_FOLDERS = ("shapes", "structure")
DEFAULT_ICON_SIZE = (96, 96)
#: Used for a resvg case whose reference PNG is missing: its 200x200 viewBox at 1 px per unit.
FALLBACK_RESVG_SIZE = (200, 200)

Status = Literal["agree", "disagree", "load_failure", "cannot_render"]
Stage = Literal["render-original", "load", "to_svg", "render-normalized"]


# --------------------------------------------------------------------------- cases


@dataclass(frozen=True)
class Case:
    """One SVG file to check. ``name`` is its path relative to the suite's folder, for reports."""

    suite: str
    path: Path
    name: str
    group: str
    reference: Path | None = None


def resvg_cases(data: Path) -> list[Case]:
    """The resvg cases under ``data``, grouped by their folder (``shapes/rect``...)."""
    cases = []
    for folder in RESVG_FOLDERS:
        for path in sorted((data / folder).rglob("*.svg")):
            name = path.relative_to(data).as_posix()
            reference = path.with_suffix(".png")
            cases.append(
                Case(
                    suite="resvg",
                    path=path,
                    name=name,
                    group=path.parent.relative_to(data).as_posix(),
                    reference=reference if reference.is_file() else None,
                )
            )
    return cases


def icon_package(relative: Path) -> str:
    """The npm package an icon belongs to: the path part(s) after the last ``node_modules``.

    Scoped packages keep their scope (``@mdi/svg``). A file outside any
    ``node_modules`` is grouped by its first folder under the corpus.
    """
    parts = relative.parts[:-1]
    if "node_modules" in parts:
        after = parts[len(parts) - parts[::-1].index("node_modules") :]
        if after and after[0].startswith("@") and len(after) > 1:
            return f"{after[0]}/{after[1]}"
        if after:
            return after[0]
    return parts[0] if parts else "(top level)"


def icon_cases(corpora: Sequence[Path], keep_duplicates: bool = False) -> tuple[list[Case], int]:
    """Every ``*.svg`` file under the corpus folders, grouped by npm package, and how many duplicates were skipped.

    Unless ``keep_duplicates``, a file whose bytes equal another's is checked
    once: packages ship copies (``@tabler/icons`` has every icon under
    ``icons/`` and again under ``categories/``), and counting them twice would
    weigh those icons double. The copy with the shortest path is kept.
    """
    found: list[tuple[Path, Path]] = []
    for corpus in corpora:
        found.extend((corpus, path) for path in corpus.rglob("*.svg") if path.is_file())
    if not keep_duplicates:
        found.sort(key=lambda item: (len(item[1].parts), str(item[1])))
        seen: set[bytes] = set()
        unique = []
        for corpus, path in found:
            digest = hashlib.sha1(path.read_bytes()).digest()
            if digest not in seen:
                seen.add(digest)
                unique.append((corpus, path))
        skipped, found = len(found) - len(unique), unique
    else:
        skipped = 0
    cases = []
    for corpus, path in sorted(found, key=lambda item: str(item[1])):
        relative = path.relative_to(corpus)
        name = relative.as_posix() if len(corpora) == 1 else f"{corpus.name}/{relative.as_posix()}"
        cases.append(Case(suite="icons", path=path, name=name, group=icon_package(relative)))
    return cases, skipped


def sample(cases: list[Case], limit: int | None, seed: int) -> list[Case]:
    """A deterministic random sample of at most ``limit`` cases, kept in path order."""
    if limit is None or limit >= len(cases):
        return cases
    chosen = random.Random(seed).sample(range(len(cases)), limit)
    return [cases[index] for index in sorted(chosen)]


# --------------------------------------------------------------------------- per-case work


@dataclass(frozen=True)
class Settings:
    """What every worker needs to check a case; passed along with each case."""

    icon_size: tuple[int, int]
    resvg_size: tuple[int, int] | None
    tolerance: int
    max_diff_share: float
    identity: bool
    save_diffs: Path | None
    timeout: float


@dataclass
class Result:
    """The outcome of one case; ``diff_share`` and ``ref_*`` shares are fractions (0-1) of pixels."""

    suite: str
    group: str
    name: str
    status: Status
    width: int
    height: int
    title: str | None = None
    loaded: bool = False
    diff_share: float | None = None
    error: str | None = None
    error_stage: Stage | None = None
    #: For an exception that is not an SvgkitError: the innermost svgkit frame, to find the bug.
    error_where: str | None = None
    warnings: list[str] = field(default_factory=list)
    warning_codes: list[str] = field(default_factory=list)
    ref_share_original: float | None = None
    ref_share_normalized: float | None = None
    ref_agree_original: bool | None = None
    ref_agree_normalized: bool | None = None
    diff_image: str | None = None
    load_seconds: float | None = None

    def fail(self, status: Status, error: str, stage: Stage) -> None:
        """Record that ``stage`` raised ``error`` (already described), ending in ``status``."""
        self.status, self.error, self.error_stage = status, error, stage


class CaseTimeout(BaseException):
    """A stage ran past ``--timeout``.

    A BaseException so that broad ``except Exception`` blocks inside svgkit or
    cairosvg cannot swallow it and carry on.
    """


@contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Raise :class:`CaseTimeout` in the block after ``seconds`` (wall clock; Unix, main thread)."""
    if seconds <= 0 or not hasattr(signal, "setitimer"):
        yield
        return

    def expire(signum: int, frame: FrameType | None) -> None:
        raise CaseTimeout(f"timed out after {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def strip_source(message: str, path: Path) -> str:
    """``message`` without a leading ``PATH: ``: svgkit names the source in messages, the report already does."""
    return message.removeprefix(f"{path}: ")


def describe_error(error: BaseException, path: Path) -> str:
    """``Type: message`` on one line, without the file's path, shortened for the report."""
    message = strip_source(" ".join(str(error).split()), path)
    if len(message) > 300:
        message = message[:297] + "..."
    return f"{type(error).__name__}: {message}" if message else type(error).__name__


def innermost_frame(error: BaseException, package: str = "svgkit") -> str | None:
    """``file:line in function`` of the innermost traceback frame inside ``package``."""
    where = None
    for frame in traceback.extract_tb(error.__traceback__):
        parts = Path(frame.filename).parts
        if package in parts:
            relative = Path(*parts[len(parts) - parts[::-1].index(package) - 1 :])
            where = f"{relative.as_posix()}:{frame.lineno} in {frame.name}"
    return where


_WHITESPACE = re.compile(r"\s+")


def svg_title(source: bytes) -> str | None:
    """The text of the document's first ``<title>``, whitespace collapsed; None when absent or unparsable."""
    from lxml import etree

    # recover=True: several resvg cases are deliberately malformed; no entities, no network.
    parser = etree.XMLParser(recover=True, resolve_entities=False, no_network=True, load_dtd=False)
    try:
        root = etree.fromstring(source, parser)
    except (etree.XMLSyntaxError, ValueError):
        return None
    if root is None:
        return None
    for element in root.iter():
        if isinstance(element.tag, str) and etree.QName(element).localname == "title":
            text = _WHITESPACE.sub(" ", "".join(element.itertext())).strip()
            return text or None
    return None


def render_size(case: Case, settings: Settings) -> tuple[int, int]:
    """The pixel size both renderings of ``case`` are compared at."""
    if case.suite == "icons":
        return settings.icon_size
    if settings.resvg_size is not None:
        return settings.resvg_size
    return _compare.png_size(case.reference) if case.reference else FALLBACK_RESVG_SIZE


def run_case(case: Case, settings: Settings) -> Result:
    """Check one case: render the original, normalize it with svgkit, render that, compare."""
    width, height = render_size(case, settings)
    result = Result(suite=case.suite, group=case.group, name=case.name, status="agree", width=width, height=height)
    source = case.path.read_bytes()
    if case.suite == "resvg":
        result.title = svg_title(source)

    original = None
    try:
        with time_limit(settings.timeout):
            original = _compare.render_svg(source, width, height)
    except (Exception, CaseTimeout) as error:
        result.fail("cannot_render", describe_error(error, case.path), "render-original")

    # svgkit runs even when cairosvg cannot render the original, so that the
    # load success share covers every file.
    normalized_svg: str | bytes | None = None
    started = time.perf_counter()
    stage: Stage = "load"
    try:
        with time_limit(settings.timeout):
            if settings.identity:
                # The bytes as they are: decoding would break files in other encodings.
                normalized_svg = source
            else:
                import svgkit

                drawing = svgkit.load(case.path)
                result.warnings = [strip_source(str(warning), case.path) for warning in drawing.warnings]
                result.warning_codes = [str(getattr(warning, "code", "?")) for warning in drawing.warnings]
                stage = "to_svg"
                normalized_svg = drawing.to_svg()
        result.loaded = True
    except (Exception, CaseTimeout) as error:
        if result.status != "cannot_render":
            result.fail("load_failure", describe_error(error, case.path), stage)
            if not _is_svgkit_error(error):
                result.error_where = innermost_frame(error)
    result.load_seconds = round(time.perf_counter() - started, 4)
    if original is None or normalized_svg is None:
        return result

    try:
        with time_limit(settings.timeout):
            normalized = _compare.render_svg(normalized_svg, width, height)
    except (Exception, CaseTimeout) as error:
        # svgkit wrote something cairosvg cannot draw: its output is broken.
        result.fail("disagree", describe_error(error, case.path), "render-normalized")
        return result

    comparison = _compare.compare(original, normalized, settings.tolerance, settings.max_diff_share)
    result.diff_share = comparison.diff_share
    result.status = "agree" if comparison.agree else "disagree"

    reference = None
    if case.reference is not None:
        reference = _compare.load_png(case.reference)
        ref_height, ref_width = reference.shape[:2]
        if (ref_width, ref_height) == (width, height):
            at_ref_size = original, normalized
        else:
            at_ref_size = (
                _compare.render_svg(source, ref_width, ref_height),
                _compare.render_svg(normalized_svg, ref_width, ref_height),
            )
        for label, image in zip(("original", "normalized"), at_ref_size, strict=True):
            against = _compare.compare(image, reference, settings.tolerance, settings.max_diff_share)
            setattr(result, f"ref_share_{label}", against.diff_share)
            setattr(result, f"ref_agree_{label}", against.agree)

    if settings.save_diffs is not None and result.status == "disagree":
        result.diff_image = save_diff(case, settings.save_diffs, original, normalized, comparison.mask, reference)
    return result


def _is_svgkit_error(error: BaseException) -> bool:
    """Whether ``error`` is one svgkit raises on purpose (an ``SvgkitError``)."""
    try:
        from svgkit import SvgkitError
    except ImportError:
        return False
    return isinstance(error, SvgkitError)


def save_diff(
    case: Case,
    folder: Path,
    original: _compare.Image,
    normalized: _compare.Image,
    mask: _compare.Mask,
    reference: _compare.Image | None,
) -> str:
    """Write ``original | normalized | differing pixels [| resvg reference]`` as one PNG; returns its path."""
    original_rgb = _compare.composite_over_white(original)
    panels = [
        original_rgb,
        _compare.composite_over_white(normalized),
        _compare.highlight_differences(original_rgb, mask),
    ]
    if reference is not None:
        panels.append(_compare.composite_over_white(reference))
    target = folder / case.suite / (case.name.removesuffix(".svg").replace("/", "__") + ".png")
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_bytes(_compare.encode_png(_compare.side_by_side(panels)))
    return str(target)


def run_all(cases: Sequence[Case], settings: Settings, workers: int, progress: bool, label: str) -> list[Result]:
    """Run every case, in a process pool unless ``workers`` is 1; results come back in case order."""
    from tqdm import tqdm

    results: list[Result | None] = [None] * len(cases)
    with tqdm(total=len(cases), desc=label, unit="case", file=sys.stderr, disable=not progress) as bar:
        if workers <= 1:
            for index, case in enumerate(cases):
                results[index] = run_case(case, settings)
                bar.update()
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                futures = {pool.submit(run_case, case, settings): index for index, case in enumerate(cases)}
                for future in as_completed(futures):
                    results[futures[future]] = future.result()
                    bar.update()
    return [result for result in results if result is not None]


# --------------------------------------------------------------------------- reporting


@dataclass
class Summary:
    """Counts for a group of results; see the module docstring for what each status means."""

    cases: int = 0
    cannot_render: int = 0
    load_failures: int = 0
    agree: int = 0
    disagree: int = 0
    loaded: int = 0

    def add(self, result: Result) -> None:
        self.cases += 1
        self.loaded += result.loaded
        if result.status == "cannot_render":
            self.cannot_render += 1
        elif result.status == "load_failure":
            self.load_failures += 1
        elif result.status == "agree":
            self.agree += 1
        else:
            self.disagree += 1

    @property
    def agreement_share(self) -> float | None:
        """agree / cases cairosvg renders; None when it renders none."""
        rendered = self.cases - self.cannot_render
        return self.agree / rendered if rendered else None

    @property
    def load_share(self) -> float | None:
        """Cases svgkit loaded and wrote / all cases."""
        return self.loaded / self.cases if self.cases else None

    def as_dict(self) -> dict[str, Any]:
        return {**asdict(self), "agreement_share": self.agreement_share, "load_share": self.load_share}


def summarize(results: Iterable[Result]) -> tuple[dict[str, Summary], Summary]:
    """Per-group summaries (sorted by group) and the total."""
    groups: dict[str, Summary] = defaultdict(Summary)
    total = Summary()
    for result in results:
        groups[result.group].add(result)
        total.add(result)
    return dict(sorted(groups.items())), total


def percent(share: float | None) -> str:
    return "-" if share is None else f"{100 * share:.1f}%"


def print_table(groups: dict[str, Summary], total: Summary, show_load_share: bool) -> None:
    """The summary table: one row per group, then the total."""
    headers = ["group", "cases", "no-render", "load-fail", "agree", "disagree", "agree%"]
    if show_load_share:
        headers.append("load-ok%")
    rows = []
    for name, summary in [*groups.items(), ("TOTAL", total)]:
        row = [
            name,
            str(summary.cases),
            str(summary.cannot_render),
            str(summary.load_failures),
            str(summary.agree),
            str(summary.disagree),
            percent(summary.agreement_share),
        ]
        if show_load_share:
            row.append(percent(summary.load_share))
        rows.append(row)
    widths = [max(len(row[column]) for row in [headers, *rows]) for column in range(len(headers))]

    def format_row(cells: list[str]) -> str:
        # The group name reads best left-aligned, the counts right-aligned.
        return "  ".join(
            cell.ljust(width) if column == 0 else cell.rjust(width)
            for column, (cell, width) in enumerate(zip(cells, widths, strict=True))
        )

    rule = "-" * len(format_row(headers))
    print(format_row(headers))
    print(rule)
    for row in rows[:-1]:
        print(format_row(row))
    print(rule)
    print(format_row(rows[-1]))


def print_reference_summary(results: Sequence[Result]) -> None:
    """How the cairosvg renderings compare with resvg's reference PNGs (informative)."""
    compared = [result for result in results if result.ref_agree_original is not None]
    if not compared:
        return
    original = sum(bool(result.ref_agree_original) for result in compared)
    normalized = sum(bool(result.ref_agree_normalized) for result in compared)
    only_original = sum(bool(result.ref_agree_original and not result.ref_agree_normalized) for result in compared)
    only_normalized = sum(bool(result.ref_agree_normalized and not result.ref_agree_original) for result in compared)
    print()
    print(f"Against resvg's reference PNGs (informative; {len(compared)} cases with both renderings):")
    print(f"  original matches reference:   {original:4d}  ({percent(original / len(compared))})")
    print(f"  normalized matches reference: {normalized:4d}  ({percent(normalized / len(compared))})")
    print(f"  only the original matches:    {only_original:4d}  (svgkit lost something resvg draws)")
    print(f"  only the normalized matches:  {only_normalized:4d}  (svgkit got right what cairosvg does not)")
    # The headline figure: where cairosvg renders the original correctly (it matches resvg's
    # reference), its rendering is a trustworthy oracle; elsewhere disagreeing can be right.
    trusted = [r for r in compared if r.ref_agree_original]
    trusted_agree = sum(r.status == "agree" for r in trusted)
    if trusted:
        print(f"  agreement where cairosvg renders the original correctly: {trusted_agree}/{len(trusted)} "
              f"({percent(trusted_agree / len(trusted))})")
    disagreements = [result for result in compared if result.status == "disagree"]
    blame_cairosvg = sum(bool(r.ref_agree_normalized and not r.ref_agree_original) for r in disagreements)
    if disagreements:
        print(
            f"  of the {len(disagreements)} disagreements, {blame_cairosvg} have only the normalized output "
            "matching the reference: most likely cairosvg misrenders the original"
        )


def print_warning_codes(results: Sequence[Result]) -> None:
    """Warning codes by how many cases carry them, split by outcome: points at the causes of disagreement."""
    by_code: dict[str, Counter[str]] = defaultdict(Counter)
    for result in results:
        for code in set(result.warning_codes):
            by_code[code][result.status] += 1
    if not by_code:
        return
    print()
    print("svgkit warning codes (cases carrying each, by outcome):")
    width = max(len(code) for code in by_code)
    for code, counts in sorted(by_code.items(), key=lambda item: (-sum(item[1].values()), item[0])):
        outcome = ", ".join(f"{status} {count}" for status, count in counts.most_common())
        print(f"  {code.ljust(width)}  {sum(counts.values()):5d}  ({outcome})")


def reference_note(result: Result) -> str:
    """A hint, for a disagreement, about which of the two renderings resvg's reference supports."""
    if result.ref_agree_original is None:
        return ""
    if result.ref_agree_normalized and not result.ref_agree_original:
        return "  [normalized matches resvg reference, original does not]"
    if result.ref_agree_original and not result.ref_agree_normalized:
        return "  [original matches resvg reference]"
    return ""


def print_case(result: Result) -> None:
    """One listed case: path, share or error, title, warnings."""
    if result.diff_share is not None:
        detail = f"differs {100 * result.diff_share:.2f}%"
    else:
        detail = f"{result.error_stage}: {result.error}"
    print(f"  {result.name}  {detail}{reference_note(result)}")
    if result.title:
        print(f"      title: {result.title}")
    if result.error_where:
        print(f"      raised at: {result.error_where}")
    for warning in result.warnings:
        print(f"      warning: {warning}")
    if result.diff_image:
        print(f"      diff: {result.diff_image}")


def print_report(suite: str, location: str, results: Sequence[Result], settings: Settings) -> Summary:
    """Print a suite's summary and its listed cases; returns the suite total."""
    groups, total = summarize(results)
    sizes = Counter(f"{result.width}x{result.height}" for result in results)
    print(f"== {suite}: {total.cases} cases from {location}")
    print(
        f"   rendered at {', '.join(f'{size} px ({count})' for size, count in sizes.most_common())}; "
        f"a pixel differs above {settings.tolerance}/255 in a channel; "
        f"agree at <= {100 * settings.max_diff_share:g}% differing"
        + ("; IDENTITY MODE (harness self-check)" if settings.identity else "")
    )
    print()
    print_table(groups, total, show_load_share=suite == "icons")
    if suite == "resvg":
        print_reference_summary(results)
    print_warning_codes(results)

    sections: list[tuple[str, list[Result]]] = [
        ("Disagreements", [result for result in results if result.status == "disagree"]),
        ("Load failures", [result for result in results if result.status == "load_failure"]),
        (
            "cairosvg cannot render the original (excluded from the share)",
            [r for r in results if r.status == "cannot_render"],
        ),
    ]
    for title, listed in sections:
        print()
        print(f"{title} ({len(listed)}):")
        for result in listed:
            print_case(result)
        if title.startswith("cairosvg"):
            also_failed = [result for result in listed if not result.loaded]
            if also_failed:
                print(f"  ({len(also_failed)} of these also failed to load in svgkit)")

    slowest = sorted((r for r in results if r.load_seconds is not None), key=lambda r: -(r.load_seconds or 0))[:5]
    if slowest and not settings.identity:
        print()
        print("Slowest svgkit load + to_svg: " + ", ".join(f"{r.name} {r.load_seconds:.2f}s" for r in slowest))
    print()
    return total


# --------------------------------------------------------------------------- command line


def parse_size(text: str) -> tuple[int, int]:
    """``96`` or ``96x96`` -> (width, height) in pixels."""
    match = re.fullmatch(r"(\d+)(?:[xX](\d+))?", text.strip())
    if not match or int(match.group(1)) == 0 or (match.group(2) is not None and int(match.group(2)) == 0):
        raise argparse.ArgumentTypeError(f"expected N or WxH in pixels, got {text!r}")
    width = int(match.group(1))
    return width, int(match.group(2) or width)


def parse_share(text: str) -> float:
    """A fraction 0-1 (``0.005``) or a percentage (``0.5%``)."""
    try:
        value = float(text[:-1]) / 100 if text.endswith("%") else float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a fraction or a percentage, got {text!r}") from None
    if not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(f"share must be between 0 and 1, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description="Does svgkit's normalized output render the same as its input (with cairosvg)?",
        epilog="See the module docstring of benchmarks/conformance.py for the method.",
    )
    parser.add_argument(
        "--suite",
        choices=("resvg", "icons", "all"),
        default="all",
        help="which cases to run (default: all; icons are skipped when no corpus folder exists)",
    )
    parser.add_argument(
        "--data",
        type=Path,
        default=DEFAULT_RESVG_DATA,
        help="resvg test folder (default: ../shared/data/resvg-tests from the repository root)",
    )
    parser.add_argument(
        "--corpus",
        type=Path,
        action="append",
        help="icon folder, searched for **/*.svg; repeatable (default: .cache/corpora)",
    )
    parser.add_argument(
        "--keep-duplicates",
        action="store_true",
        help="check icon files with identical bytes once each, not once in all",
    )
    parser.add_argument("--limit", type=int, help="check a deterministic random sample of at most N cases per suite")
    parser.add_argument("--seed", type=int, default=0, help="seed of the --limit sample (default: 0)")
    parser.add_argument(
        "--size",
        type=parse_size,
        help="render size, N or WxH px (default: 96x96 for icons; the reference PNG's size for resvg)",
    )
    parser.add_argument(
        "--channel-tolerance",
        type=int,
        default=_compare.DEFAULT_CHANNEL_TOLERANCE,
        metavar="T",
        help="a pixel differs when a channel differs by more than T/255 (default: %(default)s)",
    )
    parser.add_argument(
        "--max-diff-share",
        type=parse_share,
        default=_compare.DEFAULT_MAX_DIFF_SHARE,
        metavar="S",
        help="agree when at most this share of pixels differs, fraction or N%% (default: %(default)s)",
    )
    parser.add_argument(
        "--min-share",
        type=parse_share,
        metavar="X",
        help="exit 1 when a suite's agreement share is below X (fraction or N%%)",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="worker processes; 1 runs in-process (default: %(default)s)",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=60.0,
        help="seconds allowed per stage of a case; 0 for none (default: %(default)s)",
    )
    parser.add_argument(
        "--json", type=Path, metavar="FILE", help="write settings, summaries and every case's result as JSON"
    )
    parser.add_argument(
        "--save-diffs",
        type=Path,
        metavar="DIR",
        help="write 'original | normalized | differing pixels [| reference]' PNGs of disagreements",
    )
    parser.add_argument(
        "--identity",
        action="store_true",
        help="debug: use each original as its own 'normalized' output; must agree 100%%",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if not args.identity:
        try:
            import svgkit
        except ImportError as error:
            print(
                f"conformance: cannot import svgkit ({error}); use --identity to check the harness alone",
                file=sys.stderr,
            )
            return 2
        if not hasattr(svgkit, "load"):
            print("conformance: svgkit has no load() yet; use --identity to check the harness alone", file=sys.stderr)
            return 2

    settings = Settings(
        icon_size=args.size or DEFAULT_ICON_SIZE,
        resvg_size=args.size,
        tolerance=args.channel_tolerance,
        max_diff_share=args.max_diff_share,
        identity=args.identity,
        save_diffs=args.save_diffs.resolve() if args.save_diffs else None,
        timeout=args.timeout,
    )
    suites: list[tuple[str, str, list[Case]]] = []
    if args.suite in ("resvg", "all"):
        data = args.data.resolve()
        if not data.is_dir():
            print(f"conformance: no resvg test folder at {data}", file=sys.stderr)
            return 2
        suites.append(("resvg", str(data), sample(resvg_cases(data), args.limit, args.seed)))
    if args.suite in ("icons", "all"):
        corpora = [corpus.resolve() for corpus in (args.corpus or [DEFAULT_CORPUS])]
        existing = [corpus for corpus in corpora if corpus.is_dir()]
        missing = [corpus for corpus in corpora if not corpus.is_dir()]
        for corpus in missing:
            print(
                f"conformance: no icon corpus at {corpus}"
                + (" (run scripts/fetch_corpora.py)" if corpus == DEFAULT_CORPUS.resolve() else ""),
                file=sys.stderr,
            )
        if missing and args.suite == "icons":
            return 2
        if existing:
            cases, skipped = icon_cases(existing, args.keep_duplicates)
            location = ", ".join(map(str, existing)) + (f" ({skipped} duplicate files skipped)" if skipped else "")
            suites.append(("icons", location, sample(cases, args.limit, args.seed)))

    report: dict[str, Any] = {
        "settings": {**asdict(settings), "save_diffs": str(settings.save_diffs) if settings.save_diffs else None},
        "suites": {},
    }
    below: list[str] = []
    for suite, location, cases in suites:
        started = time.perf_counter()
        results = run_all(cases, settings, args.workers, not args.no_progress, suite)
        elapsed = time.perf_counter() - started
        total = print_report(suite, location, results, settings)
        print(f"   ({elapsed:.1f} s with {args.workers} workers)")
        print()
        groups, _ = summarize(results)
        report["suites"][suite] = {
            "location": location,
            "seconds": round(elapsed, 2),
            "summary": total.as_dict(),
            "groups": {name: summary.as_dict() for name, summary in groups.items()},
            "cases": [asdict(result) for result in results],
        }
        share = total.agreement_share
        if args.min_share is not None and (share is None or share < args.min_share):
            below.append(f"{suite} {percent(share)} < {percent(args.min_share)}")

    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    if below:
        print("agreement share below --min-share: " + "; ".join(below))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
