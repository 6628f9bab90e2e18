"""Saving and loading fitted models: the ``keytraj-model`` file format, version 1.

A model file is a NumPy ``.npz`` archive (a zip of ``.npy`` arrays) read with
``allow_pickle=False``, so a model file from someone else cannot run code. It holds:

``__meta__``
    A 0-d unicode array with a JSON object: ``{"format": "keytraj-model",
    "format_version": 1, "keytraj_version": ..., "params": {...}, "scalars": {...}}``.
    ``params`` are the :class:`~keytraj.learner.TrajectoryLearner` constructor
    arguments; ``scalars`` the fitted scalar and string attributes (``delta_``,
    ``reference_``, ``columns_``, ``timings_``, ...).
``<name>``
    One array per fitted array attribute (``trajectory_``, ``transmat_``, ...).
``<name>.data`` and ``<name>.offsets``
    A per-demonstration list attribute (``state_paths_``, ``dtw_paths_``, ...):
    the arrays concatenated along axis 0, and the M + 1 row offsets.
``feature_stats.<field>``
    The fields of the feature normalisation statistics.
``rests.<field>``
    The stops ``rests_`` (:class:`keytraj.rests.Rest`), one row per stop: ``time``,
    ``duration``, ``n_demonstrations`` (G,), ``position``, ``held`` (G, D),
    ``reference_frames`` (G, 2), and ``durations.data``/``durations.offsets`` (each
    stop's demonstrations' rest durations).  A file without them (written before
    rests were kept) loads with ``rests_ = []``.

A reader refuses a file whose ``format`` is not ``keytraj-model`` or whose
``format_version`` is newer than it knows.
"""
from __future__ import annotations

import dataclasses
import json
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ._runtime.files import atomic_write
from ._validation import InputError

__all__ = ["save_model", "load_model", "model_file_errors", "FORMAT_NAME", "FORMAT_VERSION"]

FORMAT_NAME = "keytraj-model"
FORMAT_VERSION = 1

_ARRAYS = (
    "angle_columns_", "lengths_", "position_mean_", "position_scale_", "candidate_centroids_",
    "codebook_", "distortions_", "delta_key_points_", "startprob_", "transmat_",
    "emissionprob_", "key_point_frames_", "null_mask_", "key_points_", "state_durations_",
    "mean_durations_", "log_likelihoods_", "reference_key_times_", "reference_time_warped_",
    "reference_warped_", "dtw_costs_", "aligned_key_times_", "cluster_rmse_", "eq7_weights_",
    "weights_", "time_", "trajectory_",
)
_RAGGED = (
    "demonstrations_", "features_", "candidate_labels_", "candidate_key_points_",
    "observations_", "state_paths_", "dtw_paths_",
)
_SCALARS = (
    "rate_", "learning_rate_", "dt_", "delay_", "delta_", "n_states_", "n_symbols_", "reference_",
    "reference_length_", "epsilon_min_", "epsilon_max_", "smoothing_p_", "lbg_stride_",
)
_JSON = ("columns_", "sources_", "timings_", "adaptations_")
#: Saved when the fit has them: the paper's HMM key points (both presets) and the
#: default preset's correspondence results (:mod:`keytraj.correspondence`).
_OPTIONAL_ARRAYS = (
    "state_key_frames_", "state_null_mask_", "state_key_points_", "state_key_times_",
    "reference_refined_", "reference_key_frames_", "turn_frames_", "cluster_centers_",
    "corner_clusters_",
)
_OPTIONAL_JSON = ("params_", "alignment_stride_", "refine_updates_", "rest_threshold_")
#: The tube and the frame model (:mod:`keytraj.adaptation`); files written before
#: them load without, and ``adapt`` recomputes the default frames.
_ADAPTATION_ARRAYS = (
    "covariance_", "std_", "frame_poses_", "frame_means_", "frame_covariances_",
    "frame_rotations_", "frame_rotation_covariances_", "frame_relevance_", "frame_key_times_",
    "frame_key_weights_", "frame_key_lengths_",
)
_ADAPTATION_JSON = ("frame_names_", "position_floor_", "rotation_floor_", "frame_dense_",
                    "frame_speed_exponent_",
                    "adaptation_")


def _version():
    from ._version import __version__
    return __version__


def _to_builtin(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple):
        return [_to_builtin(v) for v in value]
    if isinstance(value, list):
        return [_to_builtin(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _to_builtin(v) for k, v in value.items()}
    return value


def _rest_arrays(rests, D):
    """The ``rests.*`` arrays of ``rests_`` (see the module notes)."""
    G = len(rests)
    durations = [np.asarray(r.durations, dtype=float) for r in rests]
    return {
        "rests.time": np.array([r.time for r in rests], dtype=float),
        "rests.duration": np.array([r.duration for r in rests], dtype=float),
        "rests.n_demonstrations": np.array([r.n_demonstrations for r in rests],
                                           dtype=np.int64),
        "rests.position": np.array([r.position for r in rests], dtype=float).reshape(G, D),
        "rests.held": np.array([r.held for r in rests], dtype=bool).reshape(G, D),
        "rests.reference_frames": np.array([r.reference_frames for r in rests],
                                           dtype=float).reshape(G, 2),
        "rests.durations.data": (np.concatenate(durations) if durations
                                 else np.zeros(0)),
        "rests.durations.offsets": np.concatenate(
            [[0], np.cumsum([d.size for d in durations])]).astype(np.int64),
    }


def _read_rests(npz, path, D):
    """``rests_`` from the ``rests.*`` arrays; ``[]`` for a file without them."""
    from .rests import Rest

    if "rests.time" not in npz:
        return []
    names = ("time", "duration", "n_demonstrations", "position", "held",
             "reference_frames", "durations.data", "durations.offsets")
    a = {n: npz["rests." + n] for n in names if "rests." + n in npz}
    missing = [n for n in names if n not in a]
    if missing:
        raise _bad(path, f"array 'rests.{missing[0]}' is missing")
    G = a["time"].shape[0] if a["time"].ndim == 1 else -1
    shapes = {"time": (G,), "duration": (G,), "n_demonstrations": (G,),
              "position": (G, D), "held": (G, D), "reference_frames": (G, 2),
              "durations.offsets": (G + 1,)}
    for n, shape in shapes.items():
        if G < 0 or a[n].shape != shape or a[n].dtype.kind not in "biuf":
            raise _bad(path, f"'rests.{n}' should be numeric with shape {shape}, got "
                             f"{a[n].dtype} {a[n].shape}")
    off = a["durations.offsets"]
    if off.dtype.kind not in "iu" or off[0] != 0 or (np.diff(off) < 0).any() \
            or off[-1] != a["durations.data"].shape[0]:
        raise _bad(path, "'rests.durations.offsets' should be non-decreasing row offsets "
                         f"from 0 to {a['durations.data'].shape[0]}")
    return [Rest(float(a["time"][g]), float(a["duration"][g]), a["position"][g].copy(),
                 int(a["n_demonstrations"][g]), a["held"][g].astype(bool),
                 tuple(float(v) for v in a["reference_frames"][g]),
                 a["durations.data"][off[g]:off[g + 1]].copy()) for g in range(G)]


def save_model(model, path):
    """Write a fitted :class:`~keytraj.learner.TrajectoryLearner` to ``path``.

    The file is written to a temporary name beside ``path`` and renamed, so an
    existing file is never left half-written.

    Parameters
    ----------
    model : TrajectoryLearner
        A fitted model.
    path : str or Path
        Destination; ``.npz`` is the customary suffix.

    Returns
    -------
    Path
    """
    model._check_fitted()
    path = Path(path)
    arrays = {}
    for name in _ARRAYS:
        arrays[name] = np.asarray(getattr(model, name))
    for name in _OPTIONAL_ARRAYS + _ADAPTATION_ARRAYS:
        if hasattr(model, name):
            arrays[name] = np.asarray(getattr(model, name))
    for name in _RAGGED:
        items = [np.asarray(a) for a in getattr(model, name)]
        arrays[name + ".data"] = np.concatenate(items, axis=0)
        arrays[name + ".offsets"] = np.concatenate([[0], np.cumsum([a.shape[0] for a in items])])
    arrays.update(_rest_arrays(getattr(model, "rests_", []), len(model.columns_)))
    stats = getattr(model, "feature_stats_", None)
    stats_fields = []
    if stats is not None and dataclasses.is_dataclass(stats):
        for f in dataclasses.fields(stats):
            arrays["feature_stats." + f.name] = np.asarray(getattr(stats, f.name))
            stats_fields.append(f.name)
    hmm = model.hmm_
    meta = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "keytraj_version": _version(),
        "params": _to_builtin(model.get_params()),
        "scalars": {name: _to_builtin(getattr(model, name)) for name in _SCALARS + _JSON},
        "optional": {name: _to_builtin(getattr(model, name))
                     for name in _OPTIONAL_JSON + _ADAPTATION_JSON if hasattr(model, name)},
        "hmm": {"n_iter_": int(hmm.n_iter_), "converged_": bool(hmm.converged_),
                "log_likelihood_history_": [float(v) for v in hmm.log_likelihood_history_],
                "n_iter": int(hmm.n_iter), "tol": float(hmm.tol)},
        "feature_stats_fields": stats_fields,
    }
    arrays["__meta__"] = np.array(json.dumps(meta))
    return atomic_write(path, lambda fh: np.savez_compressed(fh, **arrays))


def load_model(path, cls):
    """Read a model written by :func:`save_model`.

    Parameters
    ----------
    path : str or Path
    cls : type
        The class to build, called with the saved constructor arguments:
        :class:`~keytraj.learner.TrajectoryLearner`, whose ``load`` passes itself
        (so that this module never imports the learner; ``keytraj.load_model(path)``
        is ``TrajectoryLearner.load(path)``).

    Returns
    -------
    cls
        A TrajectoryLearner with every fitted attribute restored; ``hmm_`` is a fitted
        :class:`~keytraj.hmm.BakisHMM`.

    Raises
    ------
    InputError
        If the file is missing, not a regular file, not a keytraj model, of a newer
        format version, declares arrays larger than it holds or than memory allows,
        or holds arrays whose types and shapes disagree (see ``_check_arrays``).
    """
    from ._runtime.files import check_input_path
    from .io._npzsafe import read_npz_arrays

    path = Path(path)
    if not path.exists():
        raise InputError("no such model file", path=str(path))
    st = check_input_path(path)
    if st.st_size == 0:
        raise InputError("not a keytraj model file (the file is empty)", path=str(path))
    arrays = read_npz_arrays(path, what="keytraj model file")
    try:
        return _read(arrays, path, cls)
    except InputError:
        raise
    except MemoryError:
        raise InputError("out of memory reading the model file", path=str(path)) from None
    except (KeyError, ValueError, TypeError, AttributeError, IndexError,
            OverflowError) as exc:
        text = " ".join(str(exc).split())[:200]
        raise InputError(f"not a readable keytraj model file ({type(exc).__name__}: {text})",
                         path=str(path)) from None


def _bad(path, message):
    return InputError(f"not a valid keytraj model file: {message}", path=str(path))


def _current_params(params, cls, path):
    """The saved constructor parameters under today's names (older files are read too)."""
    params = dict(params)
    for old, new in getattr(cls, "_renamed_params", {}).items():
        if old in params:
            params.setdefault(new, params.pop(old))
    unknown = sorted(set(params) - set(cls._get_param_names()))
    if unknown:
        raise _bad(path, f"unknown parameter(s) {', '.join(map(repr, unknown))} in "
                         "__meta__ 'params'")
    return params


def _check_arrays(npz, meta, path, max_frames):
    """Check types, shapes and bounds of a model's arrays before any is used.

    Every array must be numeric; the per-demonstration lists must have offsets that
    start at 0, never decrease and end at the length of their data; the plotted
    arrays must agree with each other and with ``columns_``; no frame count may
    exceed ``max_frames``.
    """
    from ._validation import check_frames

    for name in _ARRAYS + tuple(n + s for n in _RAGGED for s in (".data", ".offsets")):
        if name not in npz:
            raise _bad(path, f"array {name!r} is missing")
        if npz[name].dtype.kind not in "biuf":
            raise _bad(path, f"array {name!r} should be numeric, got dtype {npz[name].dtype}")
    scalars = meta.get("scalars")
    if not isinstance(scalars, dict):
        raise _bad(path, "__meta__ 'scalars' should be a JSON object")
    missing = [n for n in _SCALARS + _JSON if n not in scalars]
    if missing:
        raise _bad(path, f"__meta__ 'scalars' has no {missing[0]!r}")
    columns = scalars["columns_"]
    if not isinstance(columns, list) or not columns or \
            not all(isinstance(c, str) for c in columns):
        raise _bad(path, "'columns_' should be a list of column names")
    if not isinstance(scalars["timings_"], dict) or not all(
            isinstance(v, list) and len(v) == 2 and all(_is_number(x) for x in v)
            for v in scalars["timings_"].values()):
        raise _bad(path, "'timings_' should map step names to [cpu, wall] seconds")
    for name in _SCALARS:
        if not _is_number(scalars[name]):
            raise _bad(path, f"{name!r} should be a number, got {scalars[name]!r}")
    D = len(columns)
    lengths = npz["lengths_"]
    if lengths.ndim != 1 or lengths.size < 1 or lengths.dtype.kind not in "iu" \
            or (lengths < 1).any():
        raise _bad(path, f"'lengths_' should be positive frame counts, got {lengths!r:.80}")
    M = lengths.size
    check_frames(int(lengths.sum()), max_frames, str(path), "frames (lengths_)")
    for name in _RAGGED:
        data, off = npz[name + ".data"], npz[name + ".offsets"]
        rows = data.shape[0] if data.ndim else -1
        if off.ndim != 1 or off.size != M + 1 or off.dtype.kind not in "iu" or off[0] != 0 \
                or (np.diff(off) < 0).any() or off[-1] != rows:
            raise _bad(path, f"'{name}' offsets should be {M + 1} non-decreasing row "
                             f"offsets from 0 to {max(rows, 0)}")
        check_frames(int(data.shape[0]), 100 * max_frames, str(path), f"rows of {name!r}")
    for name in ("demonstrations_",):
        data, off = npz[name + ".data"], npz[name + ".offsets"]
        if data.ndim != 2 or data.shape[1] != D or not np.array_equal(np.diff(off), lengths):
            raise _bad(path, f"'{name}' should be {M} arrays of lengths_ rows and {D} columns, "
                             f"got shape {data.shape}")
    n = npz["trajectory_"].shape[0] if npz["trajectory_"].ndim else 0
    check_frames(n, max_frames, str(path), "frames (trajectory_)")
    shapes = {"trajectory_": (n, D), "time_": (n,), "position_mean_": None,
              "position_scale_": None}
    for name, shape in shapes.items():
        if shape is not None and npz[name].shape != shape:
            raise _bad(path, f"{name!r} should have shape {shape} (columns_ has {D} names), "
                             f"got {npz[name].shape}")
    if n < 2:
        raise _bad(path, f"'trajectory_' should have at least 2 rows, got {n}")
    kp, akt = npz["key_points_"], npz["aligned_key_times_"]
    if kp.ndim != 3 or kp.shape[0] != M or kp.shape[2] != D:
        raise _bad(path, f"'key_points_' should have shape ({M}, K, {D}), got {kp.shape}")
    for name in ("aligned_key_times_", "null_mask_", "key_point_frames_"):
        if npz[name].shape != kp.shape[:2]:
            raise _bad(path, f"{name!r} should have shape {kp.shape[:2]}, got "
                             f"{npz[name].shape}")
    try:
        np.broadcast_to(npz["weights_"], akt.shape)
    except ValueError:
        raise _bad(path, f"'weights_' of shape {npz['weights_'].shape} does not match "
                         f"'aligned_key_times_' {akt.shape}") from None
    for name in ("angle_columns_",):
        a = npz[name]
        if a.ndim != 1 or a.dtype.kind not in "iu" or ((a < 0) | (a >= D)).any():
            raise _bad(path, f"{name!r} should be column indices below {D}")
    delta = scalars["delta_"]
    if not isinstance(delta, int) or not 0 <= delta < M:
        raise _bad(path, f"'delta_' should be a demonstration index below {M}, got {delta!r}")
    frames = [("delta_key_points_", npz["delta_key_points_"], int(lengths[delta]))]
    data, off = npz["candidate_key_points_.data"], npz["candidate_key_points_.offsets"]
    frames += [("candidate_key_points_", data[off[m]:off[m + 1]], int(lengths[m]))
               for m in range(M)]
    for name, a, limit in frames:
        if a.ndim != 1 or a.dtype.kind not in "iu" or ((a < 0) | (a >= limit)).any():
            raise _bad(path, f"{name!r} should be frame indices below {limit}")
    for name in ("trajectory_", "time_", "dt_"):
        if not np.isfinite(np.asarray(npz[name] if name in npz else scalars[name],
                                      dtype=float)).all():
            raise _bad(path, f"{name!r} should be finite")
    if not scalars["dt_"] > 0:
        raise _bad(path, f"'dt_' should be > 0, got {scalars['dt_']!r}")


def _check_frame_model(model, path):
    """The frame model's arrays agree with each other and with the trajectory."""
    names = model.frame_names_
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise _bad(path, "'frame_names_' should be a list of frame names")
    model.frame_names_ = tuple(names)
    need = ("frame_poses_", "frame_means_", "frame_covariances_", "frame_relevance_",
            "frame_key_times_", "frame_key_weights_")
    missing = [n for n in need if not hasattr(model, n)]
    if missing:
        raise _bad(path, f"the frame model has no {missing[0]!r}")
    F, (M, D) = len(names), (len(model.lengths_), len(model.columns_))
    mean = model.frame_means_
    if mean.ndim != 3 or mean.shape[0] != F:
        raise _bad(path, f"'frame_means_' should have shape ({F}, K, d), got {mean.shape}")
    K, d = mean.shape[1:]
    shapes = {"frame_poses_": (M, F, d + 1, d + 1), "frame_covariances_": (F, K, d, d),
              "frame_relevance_": (K, F), "frame_key_times_": (K,),
              "frame_key_weights_": (K,)}
    if hasattr(model, "frame_rotations_"):
        shapes.update(frame_rotations_=(F, K, 3, 3), frame_rotation_covariances_=(F, K, 3, 3))
    if hasattr(model, "frame_key_lengths_"):
        shapes.update(frame_key_lengths_=(max(K - 1, 0),))
    n = model.trajectory_.shape[0]
    if hasattr(model, "covariance_"):
        shapes.update(covariance_=(n, D, D), std_=(n, D))
    for name, shape in shapes.items():
        if getattr(model, name).shape != shape:
            raise _bad(path, f"{name!r} should have shape {shape}, got "
                             f"{getattr(model, name).shape}")
    if not _is_number(getattr(model, "position_floor_", None)):
        raise _bad(path, "'position_floor_' should be a number")


def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _read(npz, path, cls):
    from .hmm import BakisHMM

    from ._validation import resolve_max_frames

    if "__meta__" not in npz:
        raise InputError("not a keytraj model file (no __meta__ entry)", path=str(path))
    if npz["__meta__"].dtype.kind != "U" or npz["__meta__"].ndim != 0:
        raise _bad(path, "__meta__ should be a JSON string")
    try:
        meta = json.loads(str(npz["__meta__"]))
    except ValueError as exc:
        raise _bad(path, f"__meta__ is not valid JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise _bad(path, f"__meta__ should be a JSON object, got a {type(meta).__name__}")
    if meta.get("format") != FORMAT_NAME:
        raise InputError(f"format is {meta.get('format')!r}, expected {FORMAT_NAME!r}",
                         path=str(path))
    if int(meta.get("format_version", 0)) > FORMAT_VERSION:
        raise InputError(f"format_version {meta['format_version']} is newer than this "
                         f"keytraj reads ({FORMAT_VERSION}); upgrade keytraj",
                         path=str(path))
    if not isinstance(meta.get("params"), dict) or not isinstance(meta.get("hmm"), dict):
        raise _bad(path, "__meta__ 'params' and 'hmm' should be JSON objects")
    _check_arrays(npz, meta, path, resolve_max_frames())
    model = cls(**_current_params(meta["params"], cls, path))
    for name in _ARRAYS:
        setattr(model, name, npz[name])
    for name in _OPTIONAL_ARRAYS + _ADAPTATION_ARRAYS:
        if name in npz:
            if npz[name].dtype.kind not in "biuf":
                raise _bad(path, f"array {name!r} should be numeric, got dtype "
                                 f"{npz[name].dtype}")
            setattr(model, name, npz[name])
    optional = meta.get("optional", {})
    if not isinstance(optional, dict):
        raise _bad(path, "__meta__ 'optional' should be a JSON object")
    for name in _OPTIONAL_JSON + _ADAPTATION_JSON:
        if name in optional:
            setattr(model, name, optional[name])
    for name in _RAGGED:
        data, off = npz[name + ".data"], npz[name + ".offsets"]
        setattr(model, name, [data[off[i]:off[i + 1]] for i in range(len(off) - 1)])
    scalars = meta["scalars"]
    for name in _SCALARS + _JSON:
        setattr(model, name, scalars[name])
    model.columns_ = tuple(model.columns_)
    model.rests_ = _read_rests(npz, path, len(model.columns_))
    model.timings_ = {k: tuple(v) for k, v in model.timings_.items()}
    fields = meta.get("feature_stats_fields", [])
    if not isinstance(fields, list) or not all(isinstance(f, str) for f in fields):
        raise _bad(path, "'feature_stats_fields' should be a list of names")
    if fields:
        from .preprocessing import FeatureStats
        kwargs = {}
        for f in fields:
            v = npz["feature_stats." + f]
            kwargs[f] = v.item() if v.ndim == 0 else v
        model.feature_stats_ = FeatureStats(**kwargs)
    else:
        model.feature_stats_ = None
    model.times_ = [np.arange(n) * model.dt_ for n in model.lengths_]
    h = meta["hmm"]
    if not isinstance(h.get("log_likelihood_history_"), list):
        raise _bad(path, "'hmm' should hold 'log_likelihood_history_' as a list")
    hmm = BakisHMM(model.n_states_, model.n_symbols_, n_iter=h["n_iter"], tol=h["tol"])
    hmm.startprob_ = model.startprob_
    hmm.transmat_ = model.transmat_
    hmm.emissionprob_ = model.emissionprob_
    hmm.n_iter_ = h["n_iter_"]
    hmm.converged_ = h["converged_"]
    hmm.log_likelihood_history_ = list(h["log_likelihood_history_"])
    model.hmm_ = hmm
    if hasattr(model, "frame_names_"):
        _check_frame_model(model, path)
    return model


@contextmanager
def model_file_errors(path):
    """Turn mismatched arrays of the model file ``path`` into an :class:`InputError`.

    Inside the block, arrays that do not fit together give an error naming the file
    (exit 2 on the command line).

    :func:`load_model` checks every array's type, shape and bounds it knows of; a plot
    or a report reads combinations of them.  ``path`` None (a model fitted in this
    process) lets every exception through.
    """
    try:
        yield
    except (ValueError, IndexError, TypeError, KeyError, AttributeError) as exc:
        if path is None or isinstance(exc, InputError):
            raise
        text = " ".join(str(exc).split())[:200]
        raise InputError(f"the model's arrays do not fit together ({type(exc).__name__}: "
                         f"{text})", path=str(path)) from None
