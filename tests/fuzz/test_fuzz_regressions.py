"""Regressions of the fuzzing suite for model files, plots, memory and sizes, and the
messages of the CLI: each case rebuilt from the fuzzing run that found it, as a named test.
(The readers' cases are in tests/io, the outputs' in tests/_runtime.)

Each runs the command in-process (``keytraj.cli`` through ``CliRunner``, except where a
crash could take the test process down: then in a subprocess) and asks the fuzzing
oracle (:func:`fuzzlib.classify`) for the outcome: ``ok`` or ``clean`` (exit 2, one
``keytraj: error: <file>: <problem>`` line, outputs untouched).
"""
import json
from pathlib import Path

import numpy as np
import pytest

from fuzz import fuzzlib
from fuzz.fuzzlib import assert_clean, learn, outcome

# ------------------------------------------------------------------------- models
def _model_arrays(corpus):
    z = np.load(corpus["model"][0], allow_pickle=False)
    arrays = {k: z[k] for k in z.files}
    return arrays, json.loads(str(arrays["__meta__"]))


def _plot(corpus, model, tmp_path):
    figs = tmp_path / "figs"
    figs.mkdir(exist_ok=True)
    (figs / "fig08_generalized.png").write_bytes(fuzzlib.SENTINEL)
    return outcome(["plot", "--model", model, "--out", figs], [figs], [model])


def _model_case(corpus, tmp_path, edit):
    arrays, meta = _model_arrays(corpus)
    edit(arrays, meta)
    bad = tmp_path / "bad_model.npz"
    np.savez_compressed(bad, **arrays)
    return bad


def _set_meta(arrays, meta):
    arrays["__meta__"] = np.array(json.dumps(meta))


MODEL_CASES = {
    "meta_json_list": lambda a, m: a.__setitem__("__meta__", np.array(json.dumps([1, 2]))),
    "timings_list": lambda a, m: (m["scalars"].__setitem__("timings_", [1, 2]),
                                  _set_meta(a, m)),
    "lengths_1e12": lambda a, m: a.__setitem__("lengths_", np.full_like(a["lengths_"],
                                                                        10 ** 12)),
    "trajectory_2_columns": lambda a, m: a.__setitem__("trajectory_", a["trajectory_"][:, :2]),
    "trajectory_1d": lambda a, m: a.__setitem__("trajectory_", a["trajectory_"].ravel()),
    "key_points_missing_column": lambda a, m: a.__setitem__("key_points_",
                                                            a["key_points_"][..., :-1]),
    "reversed_offsets": lambda a, m: a.__setitem__(
        "dtw_paths_.offsets", a["dtw_paths_.offsets"][::-1].copy()),
    "trajectory_strings": lambda a, m: a.__setitem__("trajectory_",
                                                     a["trajectory_"].astype(str)),
    "arrays_disagree": lambda a, m: a.__setitem__("time_", a["time_"][:-3]),
}


@pytest.mark.parametrize("case", sorted(MODEL_CASES))
def test_malformed_model(corpus, tmp_path, case):
    bad = _model_case(corpus, tmp_path, MODEL_CASES[case])
    assert_clean(_plot(corpus, bad, tmp_path), f"{bad}: ")


@pytest.mark.parametrize("cut", [0, 1, 100, -1000])
def test_empty_or_truncated_model(corpus, tmp_path, cut):
    """Was: exit 1 with only ``Aborted!`` (click's answer to an EOFError)."""
    raw = Path(corpus["model"][0]).read_bytes()
    bad = tmp_path / "cut.npz"
    bad.write_bytes(raw[:cut])
    got = _plot(corpus, bad, tmp_path)
    assert_clean(got)
    assert "Aborted" not in got[2]


@pytest.mark.parametrize("member,shape", [("trajectory_", (10 ** 12, 6)),
                                          ("lengths_", (10 ** 12,))])
def test_model_declared_shape_1e12(corpus, tmp_path, member, shape):
    bad = tmp_path / "declared.npz"
    bad.write_bytes(fuzzlib._set_npy_shape(Path(corpus["model"][0]).read_bytes(), member,
                                           shape))
    assert_clean(_plot(corpus, bad, tmp_path), f"declares shape {shape}")


def test_model_with_more_trajectory_frames_than_the_limit(corpus, tmp_path, monkeypatch):
    """The 30M x 6 compressed trajectory_ (5.7 GB, 31 s) at a small scale: rows are
    bounded by max_frames before the arrays are used, and the arrays' total size by a
    memory budget before they are read (the budget is shown with a small max_bytes)."""
    from keytraj._validation import InputError
    from keytraj.io._npzsafe import read_npz_arrays

    def long(a, m):
        a["trajectory_"] = np.zeros((5000, a["trajectory_"].shape[1]))
        a["time_"] = np.arange(5000) * 0.01

    bad = _model_case(corpus, tmp_path, long)
    monkeypatch.setenv("KEYTRAJ_MAX_FRAMES", "1000")
    assert_clean(_plot(corpus, bad, tmp_path), "5000 frames (trajectory_) is more than "
                                               "the limit of 1000")
    with pytest.raises(InputError, match="need more than 1.0 KiB of memory"):
        read_npz_arrays(bad, max_bytes=1024)


def test_failed_plot_leaves_no_figure_behind(corpus, tmp_path, monkeypatch):
    """Was: 9 failed plot runs left 1-4 finished PNGs behind."""
    from keytraj.report import plotting

    def boom(model, path):
        raise ValueError("x and y must have same first dimension")

    monkeypatch.setattr(plotting, "plot_generalized", boom)
    got = _plot(corpus, corpus["model"][0], tmp_path)
    assert_clean(got, "the model's arrays do not fit together")
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == ["fig08_generalized.png"]
    fresh = tmp_path / "new_figs"
    res = fuzzlib.invoke(["plot", "--model", str(corpus["model"][0]), "--out", str(fresh)])
    assert res[0] == 2 and not fresh.exists()


# --------------------------------------------------------------- memory and size
def test_frames_beyond_max_frames_are_refused_before_fitting(corpus, tmp_path, monkeypatch):
    """2 CSVs of 2,000,000 frames ran out of memory in the HMM: the loader refuses
    frames beyond --max-frames (default sized to the machine) before anything is fit."""
    from keytraj import learner

    def never(*a, **k):
        raise AssertionError("fit should not be reached")

    monkeypatch.setattr(learner.TrajectoryLearner, "fit", never)
    assert_clean(learn(corpus, corpus["csv"][1], tmp_path, extra=["--max-frames", "100"]),
                 "120 frames in this and the files before it is more than the limit of 100")
    got = learn(corpus, corpus["csv"][1], tmp_path, extra=["--max-frames", "50"])
    assert_clean(got, "61 lines is more than the limit of 50")
    assert f"keytraj: error: {corpus['csv'][0]}: " in got[2]


def test_default_max_frames_fits_the_machine():
    from keytraj import _validation as v

    frames = v.default_max_frames()
    assert frames >= v._MIN_DEFAULT_FRAMES
    assert frames * v.BYTES_PER_FRAME <= max(v._physical_memory(),
                                             v._MIN_DEFAULT_FRAMES * v.BYTES_PER_FRAME)


def test_memory_error_in_the_pipeline_is_a_clean_error(corpus, tmp_path, monkeypatch):
    from keytraj import learner

    def oom(self, *a, **k):
        raise MemoryError()

    monkeypatch.setattr(learner.TrajectoryLearner, "fit", oom)
    got = learn(corpus, corpus["csv"][1], tmp_path)
    assert_clean(got, "out of memory while learning; use shorter or fewer demonstrations")


def test_deep_error_names_the_file_not_x_list():
    from keytraj._validation import InputError, name_the_file

    err = name_the_file(ValueError("X_list[1] should not contain NaN or inf values (3 found)."),
                        ["a.csv", "b.csv"])
    assert isinstance(err, InputError)
    assert str(err) == "b.csv: should not contain NaN or inf values (3 found)"
    other = ValueError("something else")
    assert name_the_file(other, ["a.csv"]) is other


def test_numpy_warning_is_one_line_without_source_text(corpus, tmp_path, monkeypatch):
    from keytraj import learner

    real = learner.TrajectoryLearner.fit

    def noisy(self, *a, **k):
        for _ in range(3):
            np.float64(1e308) * np.float64(10)
        return real(self, *a, **k)

    monkeypatch.setattr(learner.TrajectoryLearner, "fit", noisy)
    out = tmp_path / "o.csv"
    code, stdout, stderr, exc = fuzzlib.invoke(["learn", *map(str, corpus["csv"]), "-o",
                                                str(out), "-q"])
    assert exc is None and code == 0
    lines = [ln for ln in stderr.splitlines() if "RuntimeWarning" in ln]
    assert lines == ["keytraj: warning: RuntimeWarning: overflow encountered in "
                     "scalar multiply"]
    assert "np.float64" not in stderr


