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

A reader refuses a file whose ``format`` is not ``keytraj-model`` or whose
``format_version`` is newer than it knows.
"""
from __future__ import annotations

import dataclasses
import json
import zipfile
from pathlib import Path

import numpy as np

from ._files import atomic_write
from ._validation import InputError

__all__ = ["save_model", "load_model", "FORMAT_NAME", "FORMAT_VERSION"]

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
    for name in _RAGGED:
        items = [np.asarray(a) for a in getattr(model, name)]
        arrays[name + ".data"] = np.concatenate(items, axis=0)
        arrays[name + ".offsets"] = np.concatenate([[0], np.cumsum([a.shape[0] for a in items])])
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
        If the file is missing, not a keytraj model, or of a newer format version.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("no such model file" if not path.exists() else "is not a file",
                         path=str(path))
    try:
        npz = np.load(path, allow_pickle=False)
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise InputError(f"not a keytraj model file ({exc})", path=str(path)) from None
    try:
        with npz:
            return _read(npz, path, cls)
    except InputError:
        raise
    except (KeyError, ValueError, TypeError, OSError, zipfile.BadZipFile) as exc:
        raise InputError(f"not a readable keytraj model file ({exc})", path=str(path)) from None


def _read(npz, path, cls):
    from .hmm import BakisHMM

    if "__meta__" not in npz.files:
        raise InputError("not a keytraj model file (no __meta__ entry)", path=str(path))
    meta = json.loads(str(npz["__meta__"]))
    if meta.get("format") != FORMAT_NAME:
        raise InputError(f"format is {meta.get('format')!r}, expected {FORMAT_NAME!r}",
                         path=str(path))
    if int(meta.get("format_version", 0)) > FORMAT_VERSION:
        raise InputError(f"format_version {meta['format_version']} is newer than this "
                         f"keytraj reads ({FORMAT_VERSION}); upgrade keytraj",
                         path=str(path))
    model = cls(**meta["params"])
    for name in _ARRAYS:
        setattr(model, name, npz[name])
    for name in _RAGGED:
        data, off = npz[name + ".data"], npz[name + ".offsets"]
        setattr(model, name, [data[off[i]:off[i + 1]] for i in range(len(off) - 1)])
    scalars = meta["scalars"]
    for name in _SCALARS + _JSON:
        setattr(model, name, scalars[name])
    model.columns_ = tuple(model.columns_)
    model.timings_ = {k: tuple(v) for k, v in model.timings_.items()}
    fields = meta.get("feature_stats_fields", [])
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
    hmm = BakisHMM(model.n_states_, model.n_symbols_, n_iter=h["n_iter"], tol=h["tol"])
    hmm.startprob_ = model.startprob_
    hmm.transmat_ = model.transmat_
    hmm.emissionprob_ = model.emissionprob_
    hmm.n_iter_ = h["n_iter_"]
    hmm.converged_ = h["converged_"]
    hmm.log_likelihood_history_ = list(h["log_likelihood_history_"])
    model.hmm_ = hmm
    return model
