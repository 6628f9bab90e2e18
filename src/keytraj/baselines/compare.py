"""The eq. (8) comparison of generalized trajectories with the demonstrations (Section VI).

The paper compares its generalized trajectory (Gen1) with those of Calinon and
Billard [11] (Gen2) and Asfour et al. [21] (Gen3) by the differences

    e_{m1,m2} = sum_n || x_{n,m1} - x_{n,m2} ||                       (eq. 8)

between every pair of trajectories, generalized and demonstrated, after scaling
them to one length (Fig. 14), and by the cumulative sum of each trajectory's
differences to the demonstrations (Fig. 15).  Despite the paper calling it an RMS
difference, eq. (8) is a plain sum over the samples of the per-sample Euclidean
norm; :func:`rms_difference` computes exactly that.

Scaling to one length
---------------------
``"linear"``
    Every trajectory is linearly resampled (:func:`scale_linear`) to the average
    demonstration length, ``round(mean(N_m))``.
``"dtw"``
    Every trajectory is warped onto a reference *demonstration* by DTW
    (:func:`scale_dtw`, the eq. (4) city-block cost of :func:`keytraj.dtw.dtw`):
    for each reference frame u, the mean of the samples matched to it.  Never a
    generalized trajectory is the reference, to avoid biasing the result toward it
    (Section VI).  With several references the matrix is the mean of the
    per-reference matrices; :func:`compare_all` instead returns one result per
    reference, as the paper's Fig. 15 shows them.

Default references (:func:`default_references`): the demonstrations at the 25%,
50% and 75% positions of the ranking of their cumulative eq. (8) sums to the other
demonstrations after linear scaling.  The paper used three references (X_4, X_5,
X_12, one of them the most atypical demonstration) without a stated rule; the
quantile rule spreads the three over typical to atypical demonstrations, does not
depend on the order the files were loaded in (which groups subjects), and keeps a
single outlier from being the whole story.  Fewer than four demonstrations: all of
them.  Pass ``references=`` to choose.

Names
-----
A demonstration is named by its source file, shortened to as much of the path as
tells it from the others (:func:`keytraj.io.short_names`: ``a/c_1.csv`` and ``b/c_1.csv`` give
``a/c_1.csv`` and ``b/c_1.csv``, ``a/c_1.csv`` and ``a/c_2.csv`` give ``c_1.csv`` and
``c_2.csv``), when every demonstration has one (a fitted learner's ``sources_``, a
:class:`~keytraj.io.Demonstration`'s ``source``) and the names differ; otherwise
``X1 .. XM`` in their order.  ``demo_names=`` overrides both.

Columns
-------
By default only the position columns ``x``, ``y``, ``z`` (case-insensitive) enter
the norm when the column names are known and contain them: a norm over
millimetres and radians together would let the choice of units decide the result.
Without known names every column is used.  ``columns=`` selects names or indices.

JSON schema of :meth:`ComparisonResult.to_dict`
-----------------------------------------------
::

    {
      "scaling": "linear" | "dtw",
      "label": str,                 # "linear" or "dtw (c_4.csv)" / "dtw (X4, X5, X12)"
      "names": [str, ...],          # n names: generalized trajectories first, then the
                                    # demonstrations' (see "Names" above)
      "n_generalized": int,         # how many of names are generalized trajectories
      "references": [int, ...],     # 0-based demonstration indices ([] for linear)
      "reference_names": [str, ...],
      "lengths": [int, ...],        # common length per scaling case (one per reference)
      "columns": [str | int, ...],  # the columns in the norm
      "matrix": [[float, ...], ...],  # (n, n) eq. (8) differences, symmetric, zero diagonal
      "cumulative": [float, ...]    # (n,) sum over the demonstrations' columns of matrix
    }
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .. import dtw as _dtw
from .._validation import InputError, check_int
from ..io import short_names
from ..dtw import _as_series

__all__ = [
    "rms_difference",
    "scale_linear",
    "scale_dtw",
    "warp_onto_reference",
    "scale_set",
    "default_references",
    "compare",
    "compare_all",
    "ComparisonResult",
    "format_summary",
    "POSITION_COLUMNS",
]

#: Column names used by default in the eq. (8) norm, when present.
POSITION_COLUMNS = ("x", "y", "z")


# ---------------------------------------------------------------------------
# eq. (8) and the two scalings
# ---------------------------------------------------------------------------
def rms_difference(a: ArrayLike, b: ArrayLike) -> float:
    """Eq. (8): ``e = sum_n ||a_n - b_n||``, the summed per-sample Euclidean norm.

    Parameters
    ----------
    a, b : array_like, shape (N, D) or (N,)
        Two trajectories of the same length (scale them first, see
        :func:`scale_linear` and :func:`scale_dtw`).

    Returns
    -------
    float
        Not divided by N, not squared: the paper's eq. (8) as written.

    Raises
    ------
    ValueError
        If the shapes differ (the message names both).

    Examples
    --------
    >>> rms_difference([[0, 0], [1, 1]], [[3, 4], [1, 1]])
    5.0
    """
    a2 = _as_series(a, "a")
    b2 = _as_series(b, "b")
    if a2.shape != b2.shape:
        raise ValueError(f"a and b should have the same shape (scale them to one length "
                         f"first), got a.shape={np.shape(a)} and b.shape={np.shape(b)}.")
    return float(np.sqrt(((a2 - b2) ** 2).sum(axis=1)).sum())


def scale_linear(X: ArrayLike, length: int) -> np.ndarray:
    """Linear resampling of ``X`` to ``length`` samples (Section VI's "linear scaling").

    Sample ``i`` of the result is ``X`` linearly interpolated at the fractional
    index ``i (N - 1) / (length - 1)``, so the first and last samples are kept.

    Parameters
    ----------
    X : array_like, shape (N, D) or (N,)
    length : int
        >= 1.  With ``length == 1`` the result is the first sample.

    Returns
    -------
    ndarray, shape (length, D)
    """
    X2 = _as_series(X, "X")
    length = check_int(length, "length", min_value=1)
    n = X2.shape[0]
    if n == 1:
        return np.repeat(X2, length, axis=0)
    s = np.linspace(0.0, n - 1.0, length)
    grid = np.arange(n, dtype=float)
    return np.column_stack([np.interp(s, grid, X2[:, d]) for d in range(X2.shape[1])])


def warp_onto_reference(X: ArrayLike, path: ArrayLike, n_reference: int) -> np.ndarray:
    """Warp ``X`` onto the reference's frames through a DTW path.

    Parameters
    ----------
    X : array_like, shape (F, D) or (F,)
        The test sequence of the path.
    path : array_like of int, shape (P, 2)
        ``(u, v)`` rows as returned by :func:`keytraj.dtw.dtw` (u: reference
        frame, v: frame of ``X``), covering every u in ``0 .. n_reference - 1``.
    n_reference : int
        R.

    Returns
    -------
    ndarray, shape (R, D)
        Row u is the mean of the samples ``X[v]`` the path matches to u.
    """
    X2 = _as_series(X, "X")
    n_reference = check_int(n_reference, "n_reference", min_value=1)
    p = np.asarray(path)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 1:
        raise ValueError(f"path should have shape (P, 2), got {p.shape}.")
    p = p.astype(np.int64)
    u, v = p[:, 0], p[:, 1]
    if u.min() < 0 or u.max() >= n_reference or v.min() < 0 or v.max() >= X2.shape[0]:
        raise ValueError(f"path indices should lie in [0, {n_reference}) x [0, {X2.shape[0]}), "
                         f"got u in [{u.min()}, {u.max()}] and v in [{v.min()}, {v.max()}].")
    count = np.bincount(u, minlength=n_reference)
    if (count == 0).any():
        raise ValueError(f"path should visit every reference frame 0..{n_reference - 1}; "
                         f"frame {int(np.argmin(count))} is missing.")
    out = np.empty((n_reference, X2.shape[1]))
    for d in range(X2.shape[1]):
        out[:, d] = np.bincount(u, weights=X2[v, d], minlength=n_reference) / count
    return out


def scale_dtw(X: ArrayLike, reference: ArrayLike, band: float | None = None) -> np.ndarray:
    """Warp ``X`` onto ``reference``'s length by DTW (Section VI's "DTW scaling").

    Parameters
    ----------
    X : array_like, shape (F, D) or (F,)
    reference : array_like, shape (R, D) or (R,)
        A demonstration, never a generalized trajectory (Section VI).
    band : float or None, default None
        The DTW band of :func:`keytraj.dtw.dtw`; ``None``: unconstrained.

    Returns
    -------
    ndarray, shape (R, D)
        For each reference frame u, the mean of the samples of ``X`` the DTW path
        (eq. 4 city-block cost) matches to u.
    """
    X2 = _as_series(X, "X")
    ref = _as_series(reference, "reference")
    if ref.shape[1] != X2.shape[1]:
        raise ValueError(f"X and reference should have the same number of columns D, got "
                         f"X.shape={X2.shape} and reference.shape={ref.shape}.")
    _, path = _dtw.dtw(ref, X2, band=band)
    return warp_onto_reference(X2, path, ref.shape[0])


def scale_set(series, *, scaling: str = "linear", length: int | None = None,
              reference: ArrayLike | None = None, band: float | None = None) -> list:
    """Scale several trajectories to one length.

    Parameters
    ----------
    series : list of array_like (N_i, D)
    scaling : {"linear", "dtw"}
    length : int, optional
        Linear scaling only: the common length; default ``round(mean(N_i))``.
    reference : array_like (R, D)
        DTW scaling only, required.
    band : float or None
        DTW band.

    Returns
    -------
    list of ndarray, each (length, D) or (R, D)
    """
    arrays = [_as_series(s, f"series[{i}]") for i, s in enumerate(series)]
    if scaling == "linear":
        if length is None:
            length = int(round(np.mean([a.shape[0] for a in arrays])))
        return [scale_linear(a, length) for a in arrays]
    if scaling == "dtw":
        if reference is None:
            raise ValueError("reference should be given for scaling='dtw', got None.")
        ref = _as_series(reference, "reference")
        return [scale_dtw(a, ref, band=band) for a in arrays]
    raise ValueError(f"scaling should be 'linear' or 'dtw', got {scaling!r}.")


def _difference_matrix(scaled):
    n = len(scaled)
    mat = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1, n):
            mat[i, j] = mat[j, i] = rms_difference(scaled[i], scaled[j])
    return mat


# ---------------------------------------------------------------------------
# Inputs
# ---------------------------------------------------------------------------
def _trajectory_array(value, name):
    arr = getattr(value, "trajectory_", value)
    return _as_series(arr, f"trajectories[{name!r}]")


def _demonstration_arrays(demonstrations):
    """(arrays, column names or None, sources) from a learner, Demonstrations or arrays."""
    sources = None
    if hasattr(demonstrations, "demonstrations_"):
        cols = getattr(demonstrations, "columns_", None)
        sources = list(getattr(demonstrations, "sources_", None) or [])
        demonstrations = demonstrations.demonstrations_
    else:
        cols = None
    if isinstance(demonstrations, np.ndarray) and demonstrations.ndim == 2:
        raise ValueError("demonstrations should be a list of (N_m, D) arrays, got a single "
                         f"array with shape {demonstrations.shape}.")
    arrays, found = [], []
    for m, d in enumerate(demonstrations):
        found.append(getattr(d, "source", None))
        if hasattr(d, "data"):
            if cols is None and hasattr(d, "columns"):
                cols = tuple(d.columns)
            d = d.data
        arr = np.asarray(d, dtype=float)
        if not np.isfinite(arr).all():
            raise InputError(f"demonstrations[{m}] holds {int((~np.isfinite(arr)).sum())} NaN "
                             "or inf values; pass the preprocessed demonstrations (for "
                             "example a fitted learner's demonstrations_).")
        arrays.append(_as_series(arr, f"demonstrations[{m}]"))
    if len(arrays) < 1:
        raise ValueError("demonstrations should hold at least 1 demonstration, got 0.")
    if sources is None:
        sources = found
    return arrays, (None if cols is None else tuple(cols)), sources


def _default_names(sources, n, taken=()):
    """Short file names of ``n`` demonstrations when all known and distinct, else X1..Xn."""
    if len(sources) == n and all(s is not None for s in sources):
        names = short_names([str(s) for s in sources])
        if len(set(names)) == n and not set(names) & {str(t) for t in taken}:
            return names
    return [f"X{m + 1}" for m in range(n)]


def _column_indices(columns, column_names, D):
    """Indices of the columns that enter the norm, and their labels."""
    names = None if column_names is None else [str(c) for c in column_names]
    if names is not None and len(names) != D:
        raise ValueError(f"column_names should name the D={D} columns, got {len(names)}: "
                         f"{names}.")
    if columns is None:
        if names is not None:
            lower = [c.lower() for c in names]
            idx = [lower.index(c) for c in POSITION_COLUMNS if c in lower]
            if idx:
                return idx, [names[i] for i in idx]
        return list(range(D)), (names if names is not None else list(range(D)))
    if isinstance(columns, (str, int, np.integer)):
        columns = [columns]
    idx, labels = [], []
    for c in columns:
        if isinstance(c, str):
            if names is None:
                raise ValueError(f"columns={list(columns)} names columns, but the column names "
                                 "are unknown; pass column_names= or integer indices.")
            lower = [n.lower() for n in names]
            if c.lower() not in lower:
                raise ValueError(f"columns should name columns among {names}, got {c!r}.")
            i = lower.index(c.lower())
        else:
            i = check_int(c, "columns[...]", min_value=-D, max_value=D - 1) % D
        idx.append(i)
        labels.append(names[i] if names is not None else i)
    if not idx:
        raise ValueError("columns should select at least one column, got [].")
    return idx, labels


def _prepare(trajectories, demonstrations, columns, column_names, demo_names):
    if not isinstance(trajectories, dict):
        raise TypeError(f"trajectories should be a dict name -> (L, D) array or fitted "
                        f"estimator, got {type(trajectories).__name__}.")
    demos, demo_cols, sources = _demonstration_arrays(demonstrations)
    D = demos[0].shape[1]
    for m, d in enumerate(demos):
        if d.shape[1] != D:
            raise ValueError(f"demonstrations[{m}] has {d.shape[1]} columns, expected D={D} "
                             "like demonstrations[0].")
    gens = {}
    for name, value in trajectories.items():
        arr = _trajectory_array(value, name)
        if arr.shape[1] != D:
            raise ValueError(f"trajectories[{name!r}] has shape {arr.shape}, expected D={D} "
                             "columns like the demonstrations.")
        gens[str(name)] = arr
        if column_names is None and demo_cols is None and hasattr(value, "columns_"):
            demo_cols = tuple(value.columns_)
    names_in = column_names if column_names is not None else demo_cols
    idx, labels = _column_indices(columns, names_in, D)
    if demo_names is None:
        demo_names = _default_names(sources, len(demos), taken=gens)
    demo_names = [str(n) for n in demo_names]
    if len(demo_names) != len(demos):
        raise ValueError(f"demo_names should have one name per demonstration ({len(demos)}), "
                         f"got {len(demo_names)}.")
    names = list(gens) + demo_names
    if len(set(names)) != len(names):
        raise ValueError(f"trajectory and demonstration names should be distinct, got {names}.")
    series = [g[:, idx] for g in gens.values()] + [d[:, idx] for d in demos]
    return names, len(gens), series, labels


def default_references(demonstrations, n: int = 3, *, columns=None,
                       column_names=None) -> list:
    """The default DTW references: demonstrations at the 25/50/75% ranks of their eq. (8) sums.

    The demonstrations are linearly scaled to their mean length and ranked by the
    sum of their eq. (8) differences to the others; the ``n`` references are the
    ranks nearest ``q (M - 1)`` for ``q = 1/(n+1), ..., n/(n+1)`` (25/50/75% for
    ``n = 3``), each taken once.  With ``M <= n`` every demonstration is returned.

    Parameters
    ----------
    demonstrations : list of array_like (N_m, D), Demonstrations, or a fitted learner
    n : int, default 3
    columns, column_names
        As in :func:`compare`.

    Returns
    -------
    list of int
        0-based demonstration indices, increasing.
    """
    n = check_int(n, "n", min_value=1)
    _, _, series, _ = _prepare({}, demonstrations, columns, column_names, None)
    M = len(series)
    if M <= n:
        return list(range(M))
    sums = _difference_matrix(scale_set(series, scaling="linear")).sum(axis=1)
    order = np.argsort(sums, kind="stable")
    used, picked = set(), []
    for q in np.arange(1, n + 1) / (n + 1):
        target = q * (M - 1)
        free = [r for r in range(M) if r not in used]
        r = min(free, key=lambda k: (abs(k - target), k))
        used.add(r)
        picked.append(int(order[r]))
    return sorted(picked)


# ---------------------------------------------------------------------------
# The result
# ---------------------------------------------------------------------------
def _fmt(v):
    return f"{v:.1f}" if abs(v) < 1e7 else f"{v:.3e}"


@dataclass
class ComparisonResult:
    """The eq. (8) matrix of one scaling case (Fig. 14) and its cumulative sums (Fig. 15).

    Attributes
    ----------
    names : list of str
        The n trajectories: the generalized ones first, then the M demonstrations'
        (their short file names, or X1..XM; see the module docstring).
    matrix : ndarray (n, n)
        e_{m1,m2} of eq. (8): symmetric, zero diagonal.
    cumulative : ndarray (n,)
        Each trajectory's summed differences to the demonstrations (itself excluded:
        the diagonal is zero), ``matrix[:, n_generalized:].sum(axis=1)``.
    scaling : str
        "linear" or "dtw".
    references : list of int
        0-based demonstration indices used as DTW references ([] for linear).
    n_generalized : int
    lengths : list of int
        The common length of each case (one per DTW reference).
    columns : list
        The columns in the norm (names when known, else indices).
    """

    names: list
    matrix: np.ndarray
    cumulative: np.ndarray
    scaling: str
    references: list = field(default_factory=list)
    n_generalized: int = 0
    lengths: list = field(default_factory=list)
    columns: list = field(default_factory=list)

    @property
    def reference_names(self) -> list:
        """Names of the reference demonstrations."""
        return [self.names[self.n_generalized + r] for r in self.references]

    @property
    def label(self) -> str:
        """``"linear"`` or ``"dtw (<reference names>)"``, e.g. ``"dtw (X4)"``."""
        if self.scaling == "linear":
            return "linear"
        return f"dtw ({', '.join(self.reference_names)})"

    def best(self) -> str:
        """The generalized trajectory with the smallest cumulative sum (None if none)."""
        if self.n_generalized == 0:
            return None
        return self.names[int(np.argmin(self.cumulative[:self.n_generalized]))]

    def to_dict(self) -> dict:
        """JSON-ready dict; the schema is in the module docstring."""
        return {
            "scaling": self.scaling,
            "label": self.label,
            "names": list(self.names),
            "n_generalized": int(self.n_generalized),
            "references": [int(r) for r in self.references],
            "reference_names": self.reference_names,
            "lengths": [int(x) for x in self.lengths],
            "columns": [c if isinstance(c, str) else int(c) for c in self.columns],
            "matrix": [[float(v) for v in row] for row in np.asarray(self.matrix)],
            "cumulative": [float(v) for v in np.asarray(self.cumulative)],
        }

    def format_table(self) -> str:
        """The matrix and the cumulative sums as a plain-text table."""
        cells = [[_fmt(v) for v in row] + [_fmt(c)]
                 for row, c in zip(np.asarray(self.matrix), np.asarray(self.cumulative))]
        header = list(self.names) + ["cumulative"]
        width = max(max(len(h) for h in header), max(len(c) for row in cells for c in row))
        first = max(len(n) for n in self.names)
        cols = ", ".join(str(c) for c in self.columns)
        lens = ", ".join(str(x) for x in self.lengths)
        lines = [f"eq. (8) differences, {self.label} scaling to {lens} samples, "
                 f"columns {cols}",
                 " " * first + " " + " ".join(h.rjust(width) for h in header)]
        for i, (name, row) in enumerate(zip(self.names, cells)):
            lines.append(name.ljust(first) + " " + " ".join(c.rjust(width) for c in row))
            if i == self.n_generalized - 1 and self.n_generalized < len(self.names):
                lines.append("-" * len(lines[1]))
        return "\n".join(lines)


# ---------------------------------------------------------------------------
# compare / compare_all
# ---------------------------------------------------------------------------
def _resolve_references(references, M):
    if references is None:
        return None
    if isinstance(references, (int, np.integer)):
        references = [references]
    refs = []
    for r in references:
        r = check_int(r, "references[...]", min_value=0, max_value=M - 1)
        if r not in refs:
            refs.append(r)
    if not refs:
        raise ValueError("references should hold at least one demonstration index, got [].")
    return refs


def compare(trajectories: dict, demonstrations, *, scaling: str = "linear",
            references=None, columns=None, column_names=None, band: float | None = None,
            demo_names=None) -> ComparisonResult:
    """Eq. (8) differences between every pair of [generalized..., X_1..X_M] (Fig. 14).

    Parameters
    ----------
    trajectories : dict
        name -> generalized trajectory: an (L, D) array or a fitted estimator (its
        ``trajectory_`` is used), e.g. ``{"keytraj": learner, "calinon": gen2}``.
    demonstrations : list of array_like (N_m, D), Demonstrations, or a fitted learner
        The demonstrations X_m, without NaN (a fitted learner: its
        ``demonstrations_``, the preprocessed X_m, and ``columns_``).
    scaling : {"linear", "dtw"}, default "linear"
        "linear": to ``round(mean(N_m))`` samples.  "dtw": onto each reference
        demonstration by DTW; with several references, the matrix is the mean of
        the per-reference matrices.
    references : int or sequence of int, optional
        DTW reference demonstrations (0-based).  Default
        :func:`default_references` (three, at the 25/50/75% ranks).
    columns : sequence of str or int, optional
        The columns in the norm; default ``x, y, z`` when named so, else all.
    column_names : sequence of str, optional
        Names of the D columns, when the inputs do not carry them.
    band : float or None, default None
        DTW band (:func:`keytraj.dtw.dtw`); ``None``: unconstrained.
    demo_names : sequence of str, optional
        One per demonstration; default their short file names when known, else
        ``X1 .. XM`` (see the module docstring).

    Returns
    -------
    ComparisonResult
    """
    names, n_gen, series, labels = _prepare(trajectories, demonstrations, columns,
                                            column_names, demo_names)
    M = len(series) - n_gen
    if scaling == "linear":
        length = int(round(np.mean([s.shape[0] for s in series[n_gen:]])))
        mat = _difference_matrix(scale_set(series, scaling="linear", length=length))
        refs, lengths = [], [length]
    elif scaling == "dtw":
        refs = _resolve_references(references, M)
        if refs is None:
            refs = default_references(series[n_gen:])
        mats, lengths = [], []
        for r in refs:
            ref = series[n_gen + r]
            mats.append(_difference_matrix(scale_set(series, scaling="dtw", reference=ref,
                                                     band=band)))
            lengths.append(ref.shape[0])
        mat = np.mean(mats, axis=0)
    else:
        raise ValueError(f"scaling should be 'linear' or 'dtw', got {scaling!r}.")
    cumulative = mat[:, n_gen:].sum(axis=1)
    return ComparisonResult(names=names, matrix=mat, cumulative=cumulative, scaling=scaling,
                            references=list(refs), n_generalized=n_gen, lengths=lengths,
                            columns=labels)


def compare_all(trajectories: dict, demonstrations, *, references=None, columns=None,
                column_names=None, band: float | None = None, demo_names=None) -> list:
    """Linear scaling, then DTW against each reference separately (Fig. 15's cases).

    Parameters are those of :func:`compare`.  The paper shows four cases for
    experiment 1: linear, and DTW against X_4, X_5 and X_12.

    Returns
    -------
    list of ComparisonResult
        ``[linear, dtw(ref_1), dtw(ref_2), ...]``.
    """
    kw = dict(columns=columns, column_names=column_names, demo_names=demo_names)
    results = [compare(trajectories, demonstrations, scaling="linear", **kw)]
    if references is None:
        _, n_gen, series, _ = _prepare(trajectories, demonstrations, columns, column_names,
                                       demo_names)
        references = default_references(series[n_gen:])
    elif isinstance(references, (int, np.integer)):
        references = [references]
    for r in references:
        results.append(compare(trajectories, demonstrations, scaling="dtw", references=[r],
                               band=band, **kw))
    return results


def format_summary(results) -> str:
    """Fig. 15 as text: the cumulative sums of every trajectory (rows) per case (columns).

    Parameters
    ----------
    results : list of ComparisonResult
        Over the same names, e.g. from :func:`compare_all`.

    Returns
    -------
    str
    """
    results = list(results)
    if not results:
        raise ValueError("results should hold at least one ComparisonResult, got [].")
    names = results[0].names
    for i, r in enumerate(results[1:], start=1):
        if r.names != names:
            raise ValueError(f"results[{i}] compares {r.names}, expected {names} like "
                             "results[0].")
    labels = [r.label for r in results]
    cells = [[_fmt(r.cumulative[i]) for r in results] for i in range(len(names))]
    width = max(max(len(s) for s in labels), max(len(c) for row in cells for c in row))
    first = max(max(len(n) for n in names), len("trajectory"))
    lines = ["cumulative eq. (8) differences to the demonstrations (Fig. 15)",
             "trajectory".ljust(first) + " " + " ".join(s.rjust(width) for s in labels)]
    n_gen = results[0].n_generalized
    for i, (name, row) in enumerate(zip(names, cells)):
        lines.append(name.ljust(first) + " " + " ".join(c.rjust(width) for c in row))
        if i == n_gen - 1 and n_gen < len(names):
            lines.append("-" * len(lines[1]))
    if n_gen:
        best = [r.best() for r in results]
        lines.append("best generalized: " + ", ".join(f"{lab}: {b}"
                                                      for lab, b in zip(labels, best)))
    return "\n".join(lines)
