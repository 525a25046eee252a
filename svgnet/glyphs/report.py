"""Glyph classification results as figures: the look-alike confusions, the accuracy by group
of families (text faces against display faces, say) and a Markdown report."""

from __future__ import annotations

import json
import os

import numpy as np

from svgkit import InputError

#: The group of a family that the groups file does not list.
UNLISTED = "other"

#: Groups of look-alike characters whose confusion matrix is reported.
GROUPS = {"o/O/0": "oO0", "l/I/1": "lI1"}
#: Letters whose lower and upper case differ mainly in size (c/C, o/O, ...).
CASE_LETTERS = "cosuvwxz"


def confusions(y: np.ndarray, p: np.ndarray, chars: str) -> dict:
    """The look-alike figures of true labels ``y`` and predictions ``p`` (indices into ``chars``).

    ``GROUPS`` (``"o/O/0"``, ``"l/I/1"``), where all their characters are classes:
    ``{"labels", "matrix"}`` with ``matrix[i][j]`` = glyphs of ``labels[i]`` predicted as
    ``labels[j]`` and a last column ``other`` (predicted as any other class).
    ``"case pairs"``: over the glyphs of the letters ``CASE_LETTERS`` in either case that
    were predicted as that letter in either case, ``accuracy`` = share with the right case
    (``n`` of them); ``case_only_errors`` = errors over all letters that only got the case
    wrong (``a`` for ``A``), and their share of all errors.

    >>> chars = "oO0"
    >>> confusions(np.array([0, 0, 1, 2]), np.array([0, 1, 1, 0]), chars)["o/O/0"]["matrix"]
    [[1, 1, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]]
    """
    out: dict = {}
    idx = {c: i for i, c in enumerate(chars)}
    for name, group in GROUPS.items():
        if not all(c in idx for c in group):
            continue
        m = []
        for a in group:
            ya = y == idx[a]
            row = [int((ya & (p == idx[b])).sum()) for b in group]
            m.append(row + [int(ya.sum()) - sum(row)])
        out[name] = {"labels": list(group) + ["other"], "matrix": m}
    letters = [c for c in CASE_LETTERS if c in idx and c.upper() in idx]
    if letters:
        n = right = 0
        for c in letters:
            for t, o in ((c, c.upper()), (c.upper(), c)):
                yt = y == idx[t]
                right += int((yt & (p == idx[t])).sum())
                n += int((yt & ((p == idx[t]) | (p == idx[o]))).sum())
        cy = np.array([chars[i] for i in y]) if len(y) else np.zeros(0, dtype="<U1")
        cp = np.array([chars[i] for i in p]) if len(p) else np.zeros(0, dtype="<U1")
        case_only = (cy != cp) & (np.char.lower(cy) == np.char.lower(cp))
        errors = int((y != p).sum())
        out["case pairs"] = {"letters": "".join(letters), "accuracy": right / n if n else None, "n": n,
                             "case_only_errors": int(case_only.sum()),
                             "case_only_share_of_errors": int(case_only.sum()) / errors if errors else 0.0}
    return out


def read_groups(path: str | os.PathLike) -> dict[str, str]:
    """A family -> group map from ``path``: one JSON object ``{family: group}``, or JSON lines
    each with ``family`` and ``category`` (``scripts/fontsource.lock``; lines starting with
    ``#`` are comments).

    Raises InputError naming the file and the line when it is neither.
    """
    try:
        text = open(path, encoding="utf-8").read()
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read the groups file ({e})") from None
    try:
        whole = json.loads(text)
    except json.JSONDecodeError:
        whole = None
    if isinstance(whole, dict):
        if not all(isinstance(k, str) and isinstance(v, str) for k, v in whole.items()):
            raise InputError(f"{path}: a groups object maps family names to group names (strings)")
        return whole
    groups = {}
    for n, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        try:
            entry = json.loads(line)
            family, group = entry["family"], entry["category"]
        except (json.JSONDecodeError, TypeError, KeyError):
            raise InputError(f"{path}:{n}: expected a JSON object with \"family\" and \"category\" "
                             "(or the whole file one object {family: group})") from None
        if not (isinstance(family, str) and isinstance(group, str)):
            raise InputError(f"{path}:{n}: \"family\" and \"category\" are strings")
        groups[family] = group
    if not groups:
        raise InputError(f"{path}: no families in the groups file")
    return groups


def by_group(per_family: dict, groups: dict[str, str]) -> dict:
    """``{group: {"accuracy", "n", "families"}}`` from ``per_family`` ({family: {"accuracy",
    "n"}}): each group's accuracy over its glyphs; families ``groups`` does not list are
    :data:`UNLISTED`.

    >>> by_group({"A": {"accuracy": 1.0, "n": 3}, "B": {"accuracy": 0.0, "n": 1}, "C": {"accuracy": 0.5, "n": 2}},
    ...          {"A": "text", "B": "text"})
    {'other': {'accuracy': 0.5, 'n': 2, 'families': 1}, 'text': {'accuracy': 0.75, 'n': 4, 'families': 2}}
    """
    right: dict[str, float] = {}
    out: dict[str, dict] = {}
    for family, v in per_family.items():
        g = groups.get(family, UNLISTED)
        o = out.setdefault(g, {"accuracy": 0.0, "n": 0, "families": 0})
        right[g] = right.get(g, 0.0) + v["accuracy"] * v["n"]
        o["n"] += v["n"]
        o["families"] += 1
    for g, o in out.items():
        o["accuracy"] = right[g] / o["n"] if o["n"] else 0.0
    return dict(sorted(out.items()))


def markdown(r: dict, worst: int = 10) -> str:
    """An evaluation result as Markdown: accuracy, by group (when grouped), the look-alike
    confusions, the worst classes."""
    views = r.get("views", 1)
    acc = f"accuracy ({views} views)" if views > 1 else "accuracy"
    lines = [f"| model | classes | split | families | fonts | glyphs | {acc} |",
             "|---|---:|---|---:|---:|---:|---:|",
             f"| {r['model']} | {r['n_classes']} | {r['split']} | {r['families']} | {r['fonts']} | {r['n']:,} "
             f"| {r['accuracy']:.1%} |", ""]
    if "per_group" in r:
        lines += ["| group | families | glyphs | accuracy |", "|---|---:|---:|---:|"]
        lines += [f"| {g} | {v['families']} | {v['n']:,} | {v['accuracy']:.1%} |" for g, v in r["per_group"].items()]
        lines.append("")
    for name in GROUPS:
        if name not in r["confusions"]:
            continue
        c = r["confusions"][name]
        lines += [f"**{name}** (rows: true, columns: predicted)", "",
                  "| | " + " | ".join(c["labels"]) + " |", "|---|" + "---:|" * len(c["labels"])]
        lines += [f"| {a} | " + " | ".join(str(v) for v in row) + " |" for a, row in zip(c["labels"], c["matrix"])]
        lines.append("")
    cp = r["confusions"].get("case pairs")
    if cp:
        acc = "n/a" if cp["accuracy"] is None else f"{cp['accuracy']:.1%}"
        lines += [f"**case pairs** ({cp['letters']}): right case {acc} of {cp['n']} glyphs read as the right "
                  f"letter; {cp['case_only_errors']} case-only errors over all letters "
                  f"({cp['case_only_share_of_errors']:.0%} of all errors)", ""]
    rows = sorted(r["per_class"].items(), key=lambda kv: (kv[1]["accuracy"], kv[0]))[:worst]
    lines += [f"**worst {len(rows)} classes**", "", "| class | accuracy | n | most often read as |",
              "|---|---:|---:|---|"]
    lines += [f"| {c} | {v['accuracy']:.1%} | {v['n']} | {v['top_confusion'] or ''} |" for c, v in rows]
    return "\n".join(lines)
