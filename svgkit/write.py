"""Drawing -> SVG text, and atomic file writes.

The output holds only ``<path>`` elements with absolute ``M``/``L``/``C``/``Z`` data and
the resolved style as presentation attributes, inside a root ``<svg>`` with the
drawing's viewBox, size and preserveAspectRatio. With ``precision=None`` numbers are
written with Python's shortest round-trip repr, so parsing the output gives back the
same float64 coordinates bit for bit.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path as FsPath

from .drawing import Drawing, Path, PathStyle
from .errors import OutputError
from .pathdata import CUBIC
from .xmlsafe import quote_attr as quoteattr  # quoteattr that refuses what XML cannot hold

_DEFAULTS = PathStyle()


def _fmt(v: float, precision: int | None) -> str:
    if precision is not None:
        v = round(v, precision)
    if v == 0:
        return "0"
    s = repr(v)
    return s[:-2] if s.endswith(".0") else s


def path_data(path: Path, precision: int | None = None) -> str:
    """The ``d`` attribute of one path: absolute M, L, C and Z only."""
    parts: list[str] = []
    f = _fmt
    for sp in path.subpaths:
        pts = sp.points.tolist()
        kinds = sp.kinds.tolist()
        x, y = pts[0][0]
        parts.append(f"M{f(x, precision)} {f(y, precision)}")
        for k, p in zip(kinds, pts):
            (ex, ey) = p[3]
            if k == CUBIC:
                (ax, ay), (bx, by) = p[1], p[2]
                parts.append(f"C{f(ax, precision)} {f(ay, precision)} {f(bx, precision)} {f(by, precision)} "
                             f"{f(ex, precision)} {f(ey, precision)}")
            else:
                parts.append(f"L{f(ex, precision)} {f(ey, precision)}")
        if sp.closed:
            parts.append("Z")
    return "".join(parts)


def _style_attrs(st: PathStyle, precision: int | None) -> list[str]:
    a = [f"fill={quoteattr(st.fill)}"]
    if st.fill_opacity != 1.0:
        a.append(f'fill-opacity="{_fmt(st.fill_opacity, None)}"')
    if st.fill_rule != "nonzero":
        a.append(f'fill-rule="{st.fill_rule}"')
    if st.stroke != "none":
        a.append(f"stroke={quoteattr(st.stroke)}")
        a.append(f'stroke-width="{_fmt(st.stroke_width, precision)}"')
        if st.stroke_opacity != 1.0:
            a.append(f'stroke-opacity="{_fmt(st.stroke_opacity, None)}"')
        for name, default in (("stroke_linecap", "butt"), ("stroke_linejoin", "miter")):
            v = getattr(st, name)
            if v != default:
                a.append(f"{name.replace('_', '-')}={quoteattr(v)}")
        if st.stroke_miterlimit != 4.0:
            a.append(f'stroke-miterlimit="{_fmt(st.stroke_miterlimit, None)}"')
        if st.stroke_dasharray:
            a.append('stroke-dasharray="' + " ".join(_fmt(v, precision) for v in st.stroke_dasharray) + '"')
            if st.stroke_dashoffset:
                a.append(f'stroke-dashoffset="{_fmt(st.stroke_dashoffset, precision)}"')
    if st.opacity != 1.0:
        a.append(f'opacity="{_fmt(st.opacity, None)}"')
    if st.paint_order != "normal":
        a.append(f"paint-order={quoteattr(st.paint_order)}")
    return a


def drawing_to_svg(drawing: Drawing, precision: int | None = None) -> str:
    """Serialize a drawing; see the module docstring."""
    vb = " ".join(_fmt(v, precision) for v in drawing.viewbox)
    head = (f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{vb}" '
            f'width="{_fmt(drawing.width, None)}" height="{_fmt(drawing.height, None)}"')
    if drawing.preserve_aspect_ratio:
        head += f" preserveAspectRatio={quoteattr(drawing.preserve_aspect_ratio)}"
    for k, v in drawing.data.items():
        head += f" data-{k}={quoteattr(v)}"
    lines = [head + ">"]
    for p in drawing.paths:
        attrs = []
        if p.id is not None:
            attrs.append(f"id={quoteattr(p.id)}")
        if p.classes:
            attrs.append(f"class={quoteattr(' '.join(p.classes))}")
        for k, v in p.data.items():
            attrs.append(f"data-{k}={quoteattr(v)}")
        attrs.append(f'd="{path_data(p, precision)}"')
        attrs.extend(_style_attrs(p.style, precision))
        lines.append("<path " + " ".join(attrs) + "/>")
    lines.append("</svg>\n")
    return "\n".join(lines)


def _blocking_file(folder: FsPath) -> FsPath | None:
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
    folder = FsPath(folder)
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
    target = FsPath(path)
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


def drawing_to_dict(drawing: Drawing) -> dict:
    """The drawing as plain JSON-ready data (the schema of ``svgkit parse --json``).

    ``{"source", "viewbox": [x, y, w, h], "width", "height", "warnings": [{"code", "message"}],
    "paths": [{"tag", "id", "classes", "data", "clip_path", "style": {...},
    "subpaths": [{"closed", "start": [x, y], "commands": [["L", x, y] | ["C", x1, y1, x2, y2, x, y]]}]}]}``,
    coordinates in the drawing's user space (SVG y-down).
    """
    from dataclasses import asdict

    paths = []
    for p in drawing.paths:
        subs = []
        for sp in p.subpaths:
            cmds = []
            for k, pts in zip(sp.kinds.tolist(), sp.points.tolist()):
                if k == CUBIC:
                    cmds.append(["C", *pts[1], *pts[2], *pts[3]])
                else:
                    cmds.append(["L", *pts[3]])
            subs.append({"closed": sp.closed, "start": sp.points[0, 0].tolist(), "commands": cmds})
        st = asdict(p.style)
        if st["stroke_dasharray"] is not None:
            st["stroke_dasharray"] = list(st["stroke_dasharray"])
        paths.append({"tag": p.tag, "id": p.id, "classes": list(p.classes), "data": p.data,
                      "clip_path": p.clip_path, "style": st, "subpaths": subs})
    return {
        "source": drawing.source,
        "viewbox": list(drawing.viewbox),
        "width": drawing.width,
        "height": drawing.height,
        "warnings": [{"code": w.code, "message": w.message} for w in drawing.warnings],
        "paths": paths,
    }
