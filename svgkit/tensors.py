"""Drawing <-> command tensors, the input format of SVG-Net's path encoder (DeepSVG style).

Layout of :class:`CommandTensors` (``P`` rows = paths, ``S`` commands per row):

=================  ==================  ===============================================
field              shape, dtype        meaning
=================  ==================  ===============================================
``commands``       [P, S] uint8        ``M``=0, ``L``=1, ``C``=2, ``Z``=3, ``END``=4
                                       (END pads every row after its last command)
``args``           [P, S, 4, 2]        the slots start, control 1, control 2, end;
                   float32, or int32   each (x, y). M uses end; L and Z use start and
                   when quantized      end (Z: current point -> subpath start); C uses
                                       all four. Unused slots are 0 (float) or -1 (int).
``arg_mask``       [P, S, 4] bool      which slots a command uses
``command_mask``   [P, S] bool         True for real commands (not END)
``path_mask``      [P] bool            True for rows that hold a path
``path_index``     [P] int32           the Drawing path a row comes from (-1 padding)
``continues``      [P] bool            the row continues the previous row's path
``to_source``      [6] float64         affine (a..f) from tensor coordinates to the
                                       source's user space
=================  ==================  ===============================================

Rows follow the drawing's paths in document order; each subpath is ``M`` then its
segments then ``Z`` if closed. A path with more than ``S`` commands is split into
consecutive rows; every continuation row starts with an ``M`` at the current point,
so each row is self-contained geometry. Paths beyond ``P`` rows are dropped and
counted in ``dropped_paths``. With ``quantize=bins`` the drawing is first normalized
into ``[0, bins - 1]`` (aspect kept, viewBox centred) and rounded to integers; points
outside the viewBox (control points often are) are clamped to the box.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from . import accel
from .drawing import Drawing, Path, PathStyle, Subpath
from .errors import InputError
from .pathdata import CUBIC, LINE
from .transform import Affine

CMD_M, CMD_L, CMD_C, CMD_Z, CMD_END = 0, 1, 2, 3, 4
COMMAND_NAMES = ("M", "L", "C", "Z", "END")

#: arg_mask row per command: slots (start, c1, c2, end).
SLOTS = np.array([
    [0, 0, 0, 1],  # M
    [1, 0, 0, 1],  # L
    [1, 1, 1, 1],  # C
    [1, 0, 0, 1],  # Z
    [0, 0, 0, 0],  # END
], dtype=bool)


@dataclass
class CommandTensors:
    """Command tensors of one drawing; see the module docstring for every field."""

    commands: np.ndarray
    args: np.ndarray
    arg_mask: np.ndarray
    command_mask: np.ndarray
    path_mask: np.ndarray
    path_index: np.ndarray
    continues: np.ndarray
    to_source: np.ndarray
    viewbox: np.ndarray
    size: np.ndarray  # (width, height) px
    dropped_paths: int = 0

    def as_dict(self) -> dict[str, np.ndarray]:
        """The fields as arrays, ready for ``np.savez``."""
        return {f.name: np.asarray(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_dict(cls, d) -> "CommandTensors":
        return cls(**{f.name: np.asarray(d[f.name]) for f in fields(cls)})


def _command_stream(paths: list[Path]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every path's commands end to end: cmds [N] uint8, args [N, 4, 2] float64, and
    ``bounds`` [paths + 1] (path i's commands are ``bounds[i]:bounds[i + 1]``).

    Built with a handful of whole-array operations rather than a loop over subpaths:
    a drawing is tensorized in tens of microseconds.
    """
    subs = [sp for p in paths for sp in p.subpaths]
    ns = np.array([len(sp.kinds) for sp in subs], dtype=np.int64)
    closed = np.array([sp.closed for sp in subs], dtype=np.int64)
    pts = np.concatenate([sp.points for sp in subs]) if subs else np.zeros((0, 4, 2))
    kinds = np.concatenate([sp.kinds for sp in subs]) if subs else np.zeros(0, np.uint8)
    # Rows per subpath: M, its segments, then Z when closed.
    sizes = 1 + ns + closed
    m_rows = np.cumsum(sizes) - sizes
    seg_rows = np.arange(len(kinds)) + np.repeat(m_rows + 1 - (np.cumsum(ns) - ns), ns)
    total = int(sizes.sum())
    cmds = np.empty(total, dtype=np.uint8)
    args = np.zeros((total, 4, 2), dtype=np.float64)
    cmds[m_rows] = CMD_M
    args[m_rows, 3] = pts[np.cumsum(ns) - ns, 0]
    cmds[seg_rows] = kinds  # LINE == CMD_L and CUBIC == CMD_C by design
    args[seg_rows] = pts
    line_rows = seg_rows[kinds == LINE]
    args[line_rows, 1:3] = 0.0  # a Line uses only its start and end slots
    is_closed = closed.astype(bool)
    z_rows = (m_rows + sizes - 1)[is_closed]
    cmds[z_rows] = CMD_Z
    args[z_rows, 0] = pts[(np.cumsum(ns) - 1)[is_closed], 3]
    args[z_rows, 3] = args[m_rows[is_closed], 3]
    # Each path's rows are the sum of its subpaths' sizes, already computed above.
    n_subs = np.array([len(p.subpaths) for p in paths], dtype=np.int64)
    bounds = np.concatenate([[0], np.cumsum(sizes)[np.cumsum(n_subs) - 1]]) if len(paths) else np.zeros(1, np.int64)
    return cmds, args, bounds


def _split_rows(cmds: np.ndarray, bounds: np.ndarray, P: int, S: int):
    """Place paths longer than S commands (or more than P paths) row by row.

    Returns destination flat indices, source indices into the stream extended by one M per
    continuation row (``len(cmds) + k`` for the k-th), each row's path, its continues flag,
    the stream index whose end slot each continuation M copies, and the dropped path count.
    """
    dst: list[int] = []
    src: list[int] = []
    row_path: list[int] = []
    row_cont: list[bool] = []
    cont_from: list[int] = []
    n_stream = len(cmds)
    row = 0
    dropped = 0
    for pi in range(len(bounds) - 1):
        i, end = int(bounds[pi]), int(bounds[pi + 1])
        if row >= P:
            dropped += 1
            continue
        first = True
        while i < end and row < P:
            col = 0
            if not first:
                dst.append(row * S)
                src.append(n_stream + len(cont_from))
                cont_from.append(i - 1)
                col = 1
            take = min(S - col, end - i)
            # Never end a row on an M when more follows: it moves to the next row with its subpath.
            if take > 1 and i + take < end and cmds[i + take - 1] == CMD_M:
                take -= 1
            dst.extend(range(row * S + col, row * S + col + take))
            src.extend(range(i, i + take))
            row_path.append(pi)
            row_cont.append(not first)
            i += take
            row += 1
            first = False
        if i < end:
            dropped += 1
    return (np.array(dst, dtype=np.int64), np.array(src, dtype=np.int64), np.array(row_path, dtype=np.int64),
            np.array(row_cont, dtype=bool), np.array(cont_from, dtype=np.int64), dropped)


def _too_big(drawing: Drawing) -> InputError:
    return InputError(f"{drawing.source}: coordinates beyond the float32 range; use quantize "
                      "or normalize the drawing first")


def _pack(drawing: Drawing, P: int, S: int, quantize: int | None):
    """The reference: the command stream and its rows with whole-array numpy operations.

    Returns commands [P, S], args [P, S, 4, 2] (float32; float64 when quantizing),
    arg_mask [P, S, 4], path_index [P], continues [P] and the dropped path count.
    """
    cmds, a, bounds = _command_stream(drawing.paths)
    if quantize is None and np.abs(a).max(initial=0.0) > np.finfo(np.float32).max:
        raise _too_big(drawing)
    lengths = np.diff(bounds)
    if len(lengths) <= P and (lengths <= S).all():
        # Common case: every path fits in one row. Scatter the stream straight into place.
        dst = np.repeat(np.arange(len(lengths)) * S - bounds[:-1], lengths) + np.arange(len(cmds))
        src = np.arange(len(cmds))
        row_path = np.arange(len(lengths))
        row_cont = np.zeros(len(lengths), dtype=bool)
        dropped = 0
    else:
        dst, src, row_path, row_cont, cont_from, dropped = _split_rows(cmds, bounds, P, S)
        # Continuation rows start with an M at the current point: the end slot of the
        # command before; those Ms are appended to the stream so one gather serves all.
        cmds = np.concatenate([cmds, np.full(len(cont_from), CMD_M, dtype=np.uint8)])
        extra = np.zeros((len(cont_from), 4, 2))
        extra[:, 3] = a[cont_from, 3]
        a = np.concatenate([a, extra])
    commands = np.full(P * S, CMD_END, dtype=np.uint8)
    commands[dst] = cmds[src]
    args = np.zeros((P * S, 4, 2), dtype=np.float64 if quantize is not None else np.float32)
    args[dst] = a[src]
    arg_mask = np.zeros((P * S, 4), dtype=bool)
    arg_mask[dst] = SLOTS[cmds[src]]
    path_index = np.full(P, -1, dtype=np.int32)
    path_index[: len(row_path)] = row_path
    continues = np.zeros(P, dtype=bool)
    continues[: len(row_cont)] = row_cont
    return (commands.reshape(P, S), args.reshape(P, S, 4, 2), arg_mask.reshape(P, S, 4),
            path_index, continues, dropped)


def _pack_compiled(drawing: Drawing, P: int, S: int, quantize: int | None):
    """:func:`_pack` by the compiled core, straight into the output arrays; None when the
    core cannot take this drawing (subpaths that are not uint8 kinds and float64 points)."""
    commands = np.full((P, S), CMD_END, dtype=np.uint8)
    args = np.zeros((P, S, 4, 2), dtype=np.float64 if quantize is not None else np.float32)
    arg_mask = np.zeros((P, S, 4), dtype=bool)
    path_index = np.full(P, -1, dtype=np.int32)
    continues = np.zeros(P, dtype=bool)
    r = accel.core.pack(drawing.paths, P, S, commands, args, arg_mask, path_index, continues, quantize is None)
    if r is None:
        return None
    dropped, too_big = r
    if too_big:
        raise _too_big(drawing)
    return commands, args, arg_mask, path_index, continues, dropped


def to_tensors(drawing: Drawing, max_paths: int = 64, max_commands: int = 64,
               quantize: int | None = None) -> CommandTensors:
    """Tensorize a drawing; see the module docstring for the layout and the order.

    >>> from svgkit import load
    >>> t = load('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10"><path d="M1 1L9 1L9 9Z"/></svg>').to_tensors(2, 6)
    >>> t.commands.tolist()
    [[0, 1, 1, 3, 4, 4], [4, 4, 4, 4, 4, 4]]
    """
    if max_commands < 2 or max_paths < 1:
        raise InputError("max_commands must be at least 2 and max_paths at least 1")
    if quantize is not None:
        if quantize < 2:
            raise InputError("quantize needs at least 2 bins")
        drawing = drawing.normalized(box=float(quantize - 1))
    P, S = max_paths, max_commands
    placed = _pack_compiled(drawing, P, S, quantize) if accel.core is not None else None
    commands, args, arg_mask, path_index, continues, dropped = placed or _pack(drawing, P, S, quantize)
    if quantize is not None:
        # Control points may lie outside the viewBox; they are clamped into the vocabulary.
        q = np.clip(np.rint(args), 0, quantize - 1)
        out_args = np.where(arg_mask[..., None], q, -1).astype(np.int32)
    else:
        out_args = args
    return CommandTensors(
        commands=commands,
        args=out_args,
        arg_mask=arg_mask,
        command_mask=commands != CMD_END,
        path_mask=path_index >= 0,
        path_index=path_index,
        continues=continues,
        to_source=np.array(drawing.to_source, dtype=np.float64),
        viewbox=np.array(drawing.viewbox, dtype=np.float64),
        size=np.array([drawing.width, drawing.height], dtype=np.float64),
        dropped_paths=dropped,
    )


def from_tensors(t: CommandTensors | dict, style: PathStyle | None = None) -> Drawing:
    """Rebuild a Drawing (in tensor coordinates, ``to_source`` kept) from command tensors.

    Rows of one path (``continues``) are merged back into one path. Style is not part of
    the tensors: every path gets ``style`` (default: black fill).
    """
    if isinstance(t, dict):
        t = CommandTensors.from_dict(t)
    style = style or PathStyle()
    paths: list[Path] = []
    cur_subs: list[Subpath] | None = None
    for r in range(t.commands.shape[0]):
        if not t.path_mask[r]:
            continue
        if not t.continues[r] or cur_subs is None:
            cur_subs = []
            paths.append(Path(cur_subs, style))
            seg_k: list[int] = []
            seg_p: list = []
        cmds = t.commands[r].tolist()
        args = t.args[r].astype(np.float64)
        for s, c in enumerate(cmds):
            if c == CMD_END:
                continue
            if c == CMD_M:
                if s == 0 and t.continues[r]:
                    continue  # the continuation's M repeats the current point
                if seg_k:
                    cur_subs.append(Subpath(np.array(seg_k, np.uint8), np.array(seg_p).reshape(-1, 4, 2), False))
                seg_k, seg_p = [], []
            elif c == CMD_L:
                seg_k.append(LINE)
                seg_p.append([args[s, 0], args[s, 0], args[s, 3], args[s, 3]])
            elif c == CMD_C:
                seg_k.append(CUBIC)
                seg_p.append(list(args[s]))
            elif c == CMD_Z:
                if seg_k:
                    cur_subs.append(Subpath(np.array(seg_k, np.uint8), np.array(seg_p).reshape(-1, 4, 2), True))
                seg_k, seg_p = [], []
        # Flush an open subpath at the end of the path (the next row may continue it).
        last_row_of_path = r + 1 >= len(t.path_mask) or not t.continues[r + 1] or not t.path_mask[r + 1]
        if last_row_of_path and seg_k:
            cur_subs.append(Subpath(np.array(seg_k, np.uint8), np.array(seg_p).reshape(-1, 4, 2), False))
            seg_k, seg_p = [], []
    paths = [p for p in paths if p.subpaths]
    vb = tuple(float(v) for v in t.viewbox)
    w, h = (float(v) for v in t.size)
    return Drawing(paths, vb, w, h, to_source=Affine(*(float(v) for v in t.to_source)))
