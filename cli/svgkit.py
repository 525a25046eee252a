"""The ``svgkit`` command: parse, normalize, render and tensorize SVG files."""

from __future__ import annotations

import contextlib
import json
import os
import sys
from pathlib import Path
from typing import Iterator

import click

import svgkit
from svgkit.files import Report, each, find_svgs, tensorize_files
from svgkit.errors import printable
from svgkit.files import write_atomic
from svgkit.write import drawing_to_dict

from ._report import LazyBar, error, finish, library_errors

_PATHS = click.Path(exists=False, dir_okay=True, path_type=str)

#: The exit status after Ctrl-C, as shells report a process that SIGINT stopped.
EXIT_INTERRUPTED = 130


@contextlib.contextmanager
def interruptible(after: str = "finished outputs are kept; run the same command again to resume") -> Iterator[None]:
    """One Ctrl-C: a one-line message (no traceback) and exit status 130.

    The batch functions have stopped their workers and removed temporary files by the time
    the KeyboardInterrupt gets here.
    """
    try:
        yield
    except KeyboardInterrupt:
        click.echo("", err=True)  # end a progress bar's line
        error(f"interrupted: {after}")
        sys.exit(EXIT_INTERRUPTED)


def _check_report(report_path: str | None) -> None:
    """Refuse a --report path that cannot be written before the work starts, not after."""
    if report_path is None:
        return
    from svgkit.errors import OutputError
    from svgkit.files import check_output_folder

    if Path(report_path).is_dir():
        raise OutputError(f"{report_path}: is a folder; name the JSON report file to write")
    check_output_folder(Path(report_path).parent)


def _find_svgs(inputs: tuple[str, ...]) -> list[Path]:
    """:func:`svgkit.find_svgs`, and an error when there is nothing at all to do (a
    folder without SVG files would otherwise be an empty success)."""
    from svgkit.errors import InputError

    paths = find_svgs(inputs)
    if not paths:
        raise InputError(f"{', '.join(printable(i) for i in inputs)}: no SVG files (*.svg)")
    return paths


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(svgkit.__version__, prog_name="svgkit")
def main() -> None:
    """SVG -> normalized Line/Cubic paths and command tensors.

    Batch commands report each bad file, finish the rest, and exit 1 if any failed.
    """


@main.command()
@click.argument("files", nargs=-1, required=True, type=_PATHS, metavar="FILE...")
@click.option("--json", "as_json", is_flag=True, help="Print each drawing as one JSON object per line.")
@click.option("-v", "--verbose", is_flag=True, help="Tracebacks for unexpected errors.")
@click.pass_context
def parse(ctx: click.Context, files: tuple[str, ...], as_json: bool, verbose: bool) -> None:
    """Summarize SVG files (paths, segments, warnings), or print them normalized as JSON.

    FILE may be a folder: every *.svg under it is read.
    """
    with library_errors():
        paths = _find_svgs(files)
    report = Report(verb="parsed")
    for p, d in each(paths, svgkit.load, report, verbose):
        if as_json:
            click.echo(json.dumps(drawing_to_dict(d), separators=(",", ":")))
            continue
        segs = sum(x.n_segments for x in d.paths)
        vb = " ".join(f"{v:g}" for v in d.viewbox)
        click.echo(f"{printable(p)}: {len(d.paths)} paths, {segs} segments, viewBox {vb}, "
                   f"{d.width:g}x{d.height:g} px, {len(d.warnings)} warnings")
        for w in d.warnings:
            click.echo(f"  warning: {printable(w.message)}")  # warnings may quote the file's text
    finish(ctx, report)


@main.command()
@click.argument("files", nargs=-1, required=True, type=_PATHS, metavar="FILE...")
@click.option("-o", "--output", required=True, type=click.Path(path_type=str), metavar="OUT",
              help="Output file (one input) or folder (several inputs, or an existing folder).")
@click.option("--precision", type=int, default=None, help="Digits after the point (default: exact).")
@click.option("-v", "--verbose", is_flag=True, help="Tracebacks for unexpected errors.")
@click.pass_context
def normalize(ctx: click.Context, files: tuple[str, ...], output: str, precision: int | None, verbose: bool) -> None:
    """Write each SVG as normalized SVG: only <path> elements, absolute M/L/C/Z, resolved style.

    Files under a FILE that is a folder keep their place below it: DIR/sub/x.svg is written
    to OUT/sub/x.svg. Two inputs that would be written to the same file are an error for the
    second (nothing is overwritten).
    """
    from svgkit.files import check_output_folder

    with library_errors():
        targets = _normalize_targets(files, Path(output))
    report = Report(verb="normalized")
    taken: dict[Path, Path] = {}
    todo: list[Path] = []
    for p, target in targets.items():
        first = taken.setdefault(target, p)
        if first != p:
            report.failed.append((str(p), f"{p}: would overwrite {target}, the output of {first}; "
                                          "normalize them into separate folders"))
        else:
            todo.append(p)
    if any(t != Path(output) for t in targets.values()):
        with library_errors():
            check_output_folder(output)

    def one(p: Path) -> None:
        write_atomic(targets[p], svgkit.load(p).to_svg(precision))

    with interruptible():
        for _ in each(todo, one, report, verbose):
            pass
    report.failed.sort()
    finish(ctx, report)


def _normalize_targets(files: tuple[str, ...], out: Path) -> dict[Path, Path]:
    """Input -> output file: OUT itself for one input file (unless OUT is a folder), else
    OUT/<path below the named folder> for files found in folders and OUT/<name> for files named."""
    items = [Path(f) for f in files]
    paths = _find_svgs(files)  # raises for inputs that do not exist, and when there are none
    if len(items) == 1 and len(paths) == 1 and not items[0].is_dir() and not out.is_dir():
        return {paths[0]: out}
    targets: dict[Path, Path] = {}
    for item in items:
        for p in find_svgs([item]):
            if p not in targets:
                targets[p] = out / (p.relative_to(item) if item.is_dir() else p.name)
    return {p: targets[p] for p in paths}


@main.command()
@click.argument("file", type=_PATHS, metavar="FILE")
@click.option("-o", "--output", required=True, type=click.Path(path_type=str), metavar="OUT.png", help="PNG to write.")
@click.option("--size", type=click.IntRange(min=1), default=None, help="Longer side in pixels (default: the SVG's own size).")
@click.option("--background", default=None, help="Background color (default: transparent; scene figures: white).")
@click.option("--raw", is_flag=True, help="Scene files: render the file as it is, not as a figure.")
def render(file: str, output: str, size: int | None, background: str | None, raw: bool) -> None:
    """Render an SVG to PNG with cairosvg; external resources are never fetched.

    A scene file becomes a paper figure: map, focal history, other agents, ground truth,
    predictions with probabilities, attention as opacity, legend and scale bar.
    """
    from svgkit.render import render_file
    from svgkit.scenes.scene import is_scene_file

    with library_errors():
        if Path(output).is_dir():
            from svgkit.errors import OutputError

            raise OutputError(f"{output}: is a folder; name the PNG file to write")
        if is_scene_file(file) and not raw:
            from svgkit.scenes.figure import render_scene

            render_scene(file, output, size=size or 800)
        else:
            render_file(file, output, size=size, background=background)
    click.echo(f"wrote {output}", err=True)


@main.command()
@click.argument("inputs", nargs=-1, required=True, type=_PATHS, metavar="DIR...")
@click.option("-o", "--output", required=True, type=click.Path(path_type=str), metavar="OUT.npz", help="Tensor file.")
@click.option("--max-paths", type=click.IntRange(min=1), default=64, show_default=True, help="Rows per drawing (P).")
@click.option("--max-commands", type=click.IntRange(min=2), default=64, show_default=True,
              help="Commands per row (S); longer paths are split.")
@click.option("--quantize", type=click.IntRange(min=2), default=None, help="Normalize into [0, BINS-1] and round (default: float user units).")
@click.option("--report", "report_path", type=click.Path(path_type=str), default=None, help="Write a JSON report.")
@click.option("-v", "--verbose", is_flag=True, help="Tracebacks for unexpected errors.")
@click.pass_context
def tensorize(ctx: click.Context, inputs: tuple[str, ...], output: str, max_paths: int, max_commands: int,
              quantize: int | None, report_path: str | None, verbose: bool) -> None:
    """Turn folders of SVGs into one .npz of command tensors (layout: svgkit.tensors)."""
    with library_errors(), interruptible(f"nothing written ({output} is written when every file is read)"):
        _check_report(report_path)
        paths = _find_svgs(inputs)
        with click.progressbar(length=len(paths), label="tensorizing", file=sys.stderr) as bar:
            report = tensorize_files(paths, output, max_paths, max_commands, quantize,
                                           progress=bar.update, verbose=verbose)
    with library_errors():
        finish(ctx, report, report_path)


def _shard(value: str) -> tuple[int, int]:
    try:
        i, n = (int(v) for v in value.split("/"))
    except ValueError:
        raise click.BadParameter(f"{value!r}: expected i/n, e.g. 0/4") from None
    if not (n >= 1 and 0 <= i < n):
        raise click.BadParameter(f"{value!r}: need 0 <= i < n")
    return i, n


@main.group()
def convert() -> None:
    """Convert datasets into scene SVGs (one file per sequence)."""


@convert.command("argoverse")
@click.argument("src", type=click.Path(exists=True, path_type=str), metavar="SRC")
@click.argument("out", type=click.Path(path_type=str), metavar="OUT")
@click.option("--maps", type=click.Path(exists=True, file_okay=False, path_type=str), default=None, metavar="DIR",
              help="Argoverse 1 city maps: vector-map XMLs or lane centerline JSONs (also looked for in map_files/).")
@click.option("--radius", type=float, default=150.0, show_default=True,
              help="Keep map elements within this many metres of the focal agent.")
@click.option("--workers", type=click.IntRange(min=1), default=os.cpu_count() or 1, show_default=True,
              help="Worker processes.")
@click.option("--shard", type=str, default="0/1", show_default=True, metavar="i/n",
              help="Convert only every n-th input starting at the i-th (0-based), for job arrays.")
@click.option("--force", is_flag=True, help="Convert even the inputs whose outputs are up to date.")
@click.option("--report", "report_path", type=click.Path(path_type=str), default=None, metavar="FILE",
              help="JSON report (default: OUT/convert-report.json).")
@click.pass_context
def convert_argoverse(ctx: click.Context, src: str, out: str, maps: str | None, radius: float, workers: int,
                      shard: str, force: bool, report_path: str | None) -> None:
    """Argoverse 1 CSVs or Argoverse 2 scenarios (auto-detected) -> scene SVGs in OUT."""
    from svgkit.datasets.convert import run

    bar = LazyBar("converting")
    with interruptible():
        try:
            with library_errors():
                report = run(src, out, maps=maps, radius=radius, workers=workers, shard=_shard(shard), force=force,
                             report_path=report_path, progress=bar.update, on_total=bar.total)
        finally:
            bar.close()
    finish(ctx, report)


@main.command()
@click.argument("files", nargs=-1, required=True, type=_PATHS, metavar="SCENE.svg...")
@click.option("--json", "as_json", is_flag=True, help="One JSON object per scene per line (city frame, metres).")
@click.option("--observed-only", is_flag=True, help="Leave out the ground-truth future.")
@click.option("-v", "--verbose", is_flag=True, help="Tracebacks for unexpected errors.")
@click.pass_context
def inspect(ctx: click.Context, files: tuple[str, ...], as_json: bool, observed_only: bool, verbose: bool) -> None:
    """Describe scene SVGs: tracks (every frame, city frame) and lanes."""
    from svgkit.scenes import scene

    with library_errors():
        paths = _find_svgs(files)
    report = Report(verb="inspected")

    def read_one(q):
        sc = scene.read(q, future=not observed_only)
        info = scene.inspect_dict(sc)
        text = None
        if as_json:  # strict JSON: a NaN would print as a bare NaN, which no JSON parser reads
            try:
                text = json.dumps(info, separators=(",", ":"), allow_nan=False)
            except ValueError:
                from svgkit.errors import InputError

                raise InputError(f"{q}: holds NaN or infinite numbers, which JSON cannot represent") from None
        return sc, info, text

    for p, (sc, info, text) in each(paths, read_one, report, verbose):
        if as_json:
            click.echo(text)
            continue
        roles = {r: sum(a["role"] == r for a in info["agents"]) for r in ("focal", "av", "other")}
        click.echo(printable(  # names come from the file
            f"{p}: {info['dataset']} {info['city']} scene {info['scene_id']}: "
            f"{len(info['agents'])} tracks ({roles['focal']} focal, {roles['av']} AV, {roles['other']} other), "
            f"{len(info['lanes'])} lanes, {info['observed_frames']} observed frames, "
            f"future {'yes' if sc.has_future else 'no'}"))
    finish(ctx, report)


@main.group()
def simulate() -> None:
    """Generate datasets with a simulator."""


@simulate.command("sumo")
@click.argument("out", type=click.Path(path_type=str), metavar="OUT")
@click.option("--scenes", type=click.IntRange(min=1), required=True, help="Number of sequences to write.")
@click.option("--network", type=click.Choice(["grid", "spider", "random"]), default="grid", show_default=True)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Same seed, same bytes.")
@click.option("--workers", type=click.IntRange(min=1), default=1, show_default=True, help="Parallel simulations.")
@click.pass_context
def simulate_sumo(ctx: click.Context, out: str, scenes: int, network: str, seed: int, workers: int) -> None:
    """Simulate traffic with Eclipse SUMO into an Argoverse-1-format dataset (CSVs + vector map).

    Convert it like real data: svgkit convert argoverse OUT/data SCENES --maps OUT/map_files
    """
    from svgkit.datasets.sumo import simulate as run

    bar = LazyBar("simulating")
    bar.total(scenes)
    with interruptible():
        try:
            with library_errors():
                report = run(out, scenes, network=network, seed=seed, workers=workers, progress=bar.update)
        finally:
            bar.close()
    finish(ctx, report)


def _chars(ctx: click.Context, param: click.Parameter, value: str) -> str:
    from svgkit.errors import InputError
    from svgkit.datasets.fonts import DEFAULT_CHARS, check_chars

    try:
        return check_chars(DEFAULT_CHARS if value is None else value)
    except InputError as e:
        raise click.BadParameter(str(e)) from None


def _decorations(ctx, param, value: str) -> tuple[str, ...]:
    from svgkit.datasets.decorate import check_decorations

    try:
        return check_decorations(value)
    except ValueError as e:
        raise click.BadParameter(str(e)) from None


@main.command()
@click.argument("inputs", nargs=-1, required=True, type=_PATHS, metavar="FONT...")
@click.option("-o", "--output", required=True, type=click.Path(file_okay=False, path_type=str), metavar="OUT",
              help="Folder for OUT/<family-style>/<char>.svg.")
@click.option("--chars", default=None, show_default="0-9a-zA-Z, 62 characters", callback=_chars, metavar="TEXT",
              help="Characters to extract.")
@click.option("--force", is_flag=True, help="Rewrite glyph files that are up to date.")
@click.option("--keep-overlaps", is_flag=True,
              help="Write each glyph's contours as the font draws them, not their union (the default).")
@click.option("--decorate", default="", metavar="KINDS", callback=_decorations,
              help="Also write every face as these synthetic faces, comma-separated: outline, inline, shadow "
                   "(training data for display faces; svgnet classify never evaluates on them).")
@click.option("--workers", type=click.IntRange(min=1), default=os.cpu_count() or 1, show_default=True,
              help="Worker processes (the same files and report for any number).")
@click.option("--report", "report_path", type=click.Path(path_type=str), default=None, metavar="FILE.json",
              help="Write a JSON report (every face, written or skipped and why).")
@click.option("-v", "--verbose", is_flag=True, help="Tracebacks for unexpected errors.")
@click.pass_context
def fonts(ctx: click.Context, inputs: tuple[str, ...], output: str, chars: str, force: bool, keep_overlaps: bool,
          decorate: tuple[str, ...], workers: int, report_path: str | None, verbose: bool) -> None:
    """Extract glyphs from fonts into one SVG per glyph (TrueType, OpenType/CFF, WOFF, WOFF2, collections).

    FONT may be a folder: every .ttf .otf .ttc .otc .woff .woff2 under it. A face that lacks a
    character, draws one empty, or is a symbol font is reported and skipped; an unreadable file
    is an error (exit 1). Overlapping contours are merged into their union (the same ink, one
    outline). Glyph files newer than their font are kept (layout: svgkit.datasets.fonts).
    """
    from svgkit.datasets.fonts import extract_fonts

    bar = LazyBar("extracting")
    with interruptible():
        try:
            with library_errors():
                _check_report(report_path)
                report = extract_fonts(inputs, output, chars, force=force, progress=bar.update, on_total=bar.total,
                                       verbose=verbose, remove_overlaps=not keep_overlaps, decorate=decorate,
                                       workers=workers)
        finally:
            bar.close()
    for _, reason in report.skipped:
        click.echo(f"skipped: {reason}", err=True)
    with library_errors():
        finish(ctx, report, report_path)


if __name__ == "__main__":  # pragma: no cover
    main()
