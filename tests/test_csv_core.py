"""The compiled CSV reader (svgkit/_csv.c) against pyarrow's, the reference: the same columns
bit for bit where it answers, and pyarrow (with its messages) wherever it does not."""

from __future__ import annotations

import decimal
import random
from pathlib import Path

import numpy as np
import pytest

from svgkit import InputError, accel
from svgkit.datasets import argoverse1 as av1

pytestmark = pytest.mark.skipif(accel.core is None, reason=f"svgkit runs {accel.DESCRIPTION}")

FIXTURES = Path(__file__).parent / "fixtures" / "argoverse1"
SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "argoverse1"
HEADER = "TIMESTAMP,TRACK_ID,OBJECT_TYPE,X,Y,CITY_NAME\n"


def _same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        if k.endswith("_values"):
            assert a[k] == b[k], k
        else:
            assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k]), k
            assert (a[k].view(np.uint64) == b[k].view(np.uint64)).all() if a[k].dtype == np.float64 else True


def _csvs() -> list[Path]:
    found = sorted(FIXTURES.rglob("*.csv"))
    if SHARED.is_dir():
        found += sorted(p for p in SHARED.rglob("*.csv") if "centerline" not in p.name)
    return found


def test_real_sequences_read_the_same_as_pyarrow():
    files = _csvs()
    assert len(files) >= 9
    for f in files:
        plain = av1._read_plain(f)
        assert plain is not None, f
        _same(plain, av1._read_arrow(f))


def test_numbers_are_correctly_rounded(tmp_path):
    """Random decimals of 1 to 19 digits, doubles' reprs and points next to the halfway
    between two doubles (the case of the extended-precision route): float() of each."""
    rng = random.Random(7)
    vals = []
    for _ in range(20000):
        k = rng.random()
        if k < 0.3:
            vals.append(repr(rng.uniform(-1e4, 1e4)))
        elif k < 0.6:
            nd = rng.randint(1, 19)
            s = "".join(rng.choice("0123456789") for _ in range(nd))
            dp = rng.randint(0, nd)
            body = s[:dp] + ("." + s[dp:] if dp < nd else "")
            vals.append(("-" if rng.random() < 0.5 else "") + body + rng.choice(["", f"e{rng.randint(-30, 30)}"]))
        else:
            x = rng.uniform(1, 1e4) * 10.0 ** rng.randint(-20, 20)
            mid = (decimal.Decimal(x) + decimal.Decimal(float(np.nextafter(x, np.inf)))) / 2
            with decimal.localcontext() as c:
                c.prec = rng.randint(16, 19)
                vals.append(str(+mid))
    f = tmp_path / "n.csv"
    f.write_text(HEADER + "".join(f"{v},t{i % 7},AGENT,{v},0.5,PIT\n" for i, v in enumerate(vals)))
    plain = av1._read_plain(f)
    assert plain is not None
    want = np.array([float(v) for v in vals])
    assert (plain["TIMESTAMP"].view(np.uint64) == want.view(np.uint64)).all()
    _same(plain, av1._read_arrow(f))
    assert plain["TRACK_ID_values"] == [f"t{i}" for i in range(7)]  # first appearance, as pyarrow's dictionary


def _outcome(f: Path):
    try:
        return av1.read_sequence(f)
    except InputError as e:
        return str(e)


@pytest.mark.parametrize("text", [
    HEADER + '1,"a",AGENT,1,2,PIT\n',            # quotes
    HEADER + "1,a,AGENT,,2,PIT\n",               # an empty number
    HEADER + "1,a,AGENT,nan,2,PIT\n",            # not a plain decimal
    HEADER + "1,a,AGENT,1,2\n",                  # a short row
    HEADER + "1,a,AGENT,1,2,PIT,extra\n",        # a long row
    HEADER + "1,a,AGENT,1,2,PIT\n\n2,a,AGENT,1,2,PIT\n",  # a blank line
    "TIMESTAMP,TRACK_ID,OBJECT_TYPE,X,CITY_NAME\n1,a,AGENT,1,PIT\n",  # a missing column
    HEADER,                                      # no rows
    HEADER + "1,\xff,AGENT,1,2,PIT\n",           # invalid UTF-8 (latin-1 bytes)
])
def test_what_it_does_not_read_goes_to_pyarrow(tmp_path, text):
    f = tmp_path / "x.csv"
    f.write_bytes(text.encode("latin-1"))
    assert av1._read_plain(f) is None
    got = _outcome(f)
    with accel.reference():
        want = _outcome(f)
    if isinstance(want, str):
        assert got == want
    else:
        _same(got, want)


def test_crlf_bom_and_no_final_newline_read_the_same(tmp_path):
    rows = ["1.5,a,AGENT,10.25,-3,PIT", "1.6,b,AV,11,-3.5,PIT"]
    for text in (HEADER.replace("\n", "\r\n") + "\r\n".join(rows) + "\r\n", "\ufeff" + HEADER + "\n".join(rows),
                 HEADER + "\n".join(rows) + "\n"):
        f = tmp_path / "x.csv"
        f.write_text(text, encoding="utf-8", newline="")
        plain = av1._read_plain(f)
        assert plain is not None
        _same(plain, av1._read_arrow(f))


def test_an_infinite_number_is_refused_the_same_way(tmp_path):
    f = tmp_path / "x.csv"
    f.write_text(HEADER + "1,a,AGENT,1e999,2,PIT\n")
    assert av1._read_plain(f) is not None
    with pytest.raises(InputError, match=r"x\.csv: 1 rows with a missing, NaN or infinite X"):
        av1.read_sequence(f)
