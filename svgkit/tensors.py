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
into ``[0, bins - 1]`` (aspect kept, viewBox centred) and rounded to integers.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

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


def _path_commands(p: Path) -> tuple[np.ndarray, np.ndarray]:
    """All commands of one path: ([n] uint8, [n, 4, 2] float64)."""
    cmd_parts, arg_parts = [], []
    for sp in p.subpaths:
        n = len(sp.kinds)
        cmds = np.empty(n + 1 + sp.closed, dtype=np.uint8)
        args = np.zeros((n + 1 + sp.closed, 4, 2), dtype=np.float64)
        cmds[0] = CMD_M
        args[0, 3] = sp.points[0, 0]
        cmds[1:n + 1] = sp.kinds  # LINE == CMD_L and CUBIC == CMD_C by design
        args[1:n + 1] = sp.points
        args[1:n + 1][sp.kinds == LINE, 1:3] = 0.0  # a Line uses only its start and end slots
        if sp.closed:
            cmds[-1] = CMD_Z
            args[-1, 0] = sp.points[-1, 3]
            args[-1, 3] = sp.points[0, 0]
        cmd_parts.append(cmds)
        arg_parts.append(args)
    return np.concatenate(cmd_parts), np.concatenate(arg_parts)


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
    commands = np.full((P, S), CMD_END, dtype=np.uint8)
    # float64 while filling so quantization rounds exact values; unused slots stay 0.
    args = np.zeros((P, S, 4, 2), dtype=np.float64 if quantize is not None else np.float32)
    path_index = np.full(P, -1, dtype=np.int32)
    continues = np.zeros(P, dtype=bool)
    row = 0
    dropped = 0
    for pi, p in enumerate(drawing.paths):
        if row >= P:
            dropped += 1
            continue
        cmds, a = _path_commands(p)
        first_row = row
        i, n = 0, len(cmds)
        while i < n and row < P:
            if row == first_row:
                take = min(S, n - i)
                commands[row, :take] = cmds[i:i + take]
                args[row, :take] = a[i:i + take]
            else:
                # Continuation: an M at the current point, then up to S - 1 commands.
                continues[row] = True
                commands[row, 0] = CMD_M
                args[row, 0, 3] = a[i - 1, 3]  # every command's end slot is the current point
                take = min(S - 1, n - i)
                commands[row, 1:1 + take] = cmds[i:i + take]
                args[row, 1:1 + take] = a[i:i + take]
            # Never leave a row ending in an M: it moves to the next row with its subpath.
            last = (1 if row != first_row else 0) + take - 1
            if take > 1 and i + take < n and commands[row, last] == CMD_M:
                commands[row, last] = CMD_END
                args[row, last] = 0
                take -= 1
            path_index[row] = pi
            i += take
            row += 1
        if i < n:
            dropped += 1
    arg_mask = SLOTS[commands]
    if quantize is not None:
        out_args = np.where(arg_mask[..., None], np.rint(args), -1).astype(np.int32)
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
