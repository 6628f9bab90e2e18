"""Hypothesis strategies for the table readers (CSV and whitespace text).

Two properties:

* any text at all (from a grammar of headers, numbers, extremes, garbage cells,
  comments, blank lines and line ends) gives a :class:`Demonstration` that keeps the
  reader's promises, or an :class:`InputError` whose message starts with the path;
* a well-formed table of floats is read exactly as Python's ``float`` reads each cell.
"""
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from keytraj._validation import InputError
from keytraj.io import MIN_SAMPLES, load_demonstration

SETTINGS = settings(max_examples=150, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])

names = st.sampled_from(["t", "x", "y", "z", "roll", "pitch", "yaw", "qw", "qx", "qy", "qz",
                         "a", "TimeStamp", "", "1", "x y", '"x"'])
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
cells = st.one_of(
    finite.map(repr), st.integers(-10 ** 30, 10 ** 30).map(str),
    st.sampled_from(["", "nan", "NaN", "inf", "-inf", "1e308", "-1e308", "1e-320", "0x10",
                     "1,5", "abc", '"1"', "1e", "+", "\u00e9", " 1 ", "9" * 400]),
    st.text(max_size=5))
line_ends = st.sampled_from(["\n", "\r\n", "\r"])


@st.composite
def tables(draw):
    """Text of a table: a header, rows of cells, maybe comments and blank lines."""
    sep = draw(st.sampled_from([",", " ", "\t"]))
    header = draw(st.lists(names, min_size=1, max_size=5))
    width = len(header)
    rows = draw(st.lists(st.lists(cells, min_size=max(0, width - 1), max_size=width + 1),
                         max_size=25))
    lines = [sep.join(header)] + [sep.join(r) for r in rows]
    for _ in range(draw(st.integers(0, 3))):
        k = draw(st.integers(0, len(lines)))
        lines.insert(k, draw(st.sampled_from(["", "# comment", "#", "   "])))
    return draw(line_ends).join(lines) + draw(st.sampled_from(["", "\n"]))


@st.composite
def good_tables(draw):
    """A well-formed table: t strictly increasing, finite values in range."""
    n = draw(st.integers(MIN_SAMPLES, 40))
    d = draw(st.integers(1, 4))
    cols = ["x", "y", "z", "w"][:d]
    steps = draw(st.lists(st.floats(1e-3, 10.0), min_size=n, max_size=n))
    t = np.cumsum(steps)
    values = draw(st.lists(st.lists(st.floats(-1e50, 1e50, allow_nan=False), min_size=d,
                                    max_size=d), min_size=n, max_size=n))
    return ["t"] + cols, [[repr(float(ti))] + [repr(v) for v in row]
                          for ti, row in zip(t, values)]


def _promises(demo, path):
    assert demo.source == str(path)
    assert demo.data.ndim == 2 and demo.time.shape == (demo.data.shape[0],)
    assert demo.data.shape[1] == len(demo.columns) >= 1
    assert not np.isinf(demo.data).any() and np.isfinite(demo.time).all()
    assert (np.diff(demo.time) >= 0).all()
    assert (~np.isnan(demo.data).any(axis=1)).sum() >= MIN_SAMPLES


@SETTINGS
@given(text=tables(), suffix=st.sampled_from([".csv", ".dat"]))
def test_any_table_text_loads_or_is_a_clean_error(tmp_path, text, suffix):
    path = tmp_path / f"h{suffix}"
    path.write_bytes(text.encode("utf-8", "surrogatepass"))
    try:
        demo = load_demonstration(path)
    except InputError as err:
        assert str(err).startswith(f"{path}: ")
        assert "\n" not in str(err)
    else:
        _promises(demo, path)


@SETTINGS
@given(table=good_tables(), end=line_ends)
def test_well_formed_table_is_read_exactly(tmp_path, table, end):
    header, rows = table
    path = tmp_path / "g.csv"
    path.write_text(end.join([",".join(header)] + [",".join(r) for r in rows]) + end,
                    newline="")
    demo = load_demonstration(path)
    assert demo.columns == tuple(header[1:])
    expect = np.array([[float(c) for c in r] for r in rows])
    np.testing.assert_array_equal(demo.time, expect[:, 0])
    np.testing.assert_array_equal(demo.data, expect[:, 1:])
    assert all(math.isfinite(v) for v in demo.data.ravel())
