"""Bounds that keep learning linear in the data: N_s, and the numba cache location."""
import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np

from keytraj._runtime import numba_cache as _numba_cache
from keytraj.keypoints import bounded_key_points, prune_key_points
from keytraj.learner import TrajectoryLearner

SRC = Path(__file__).resolve().parents[1] / "src" / "keytraj"


def test_bounded_key_points_by_hand():
    kp = np.array([10, 30, 50, 70, 90])
    # separation 20 keeps 30, 50, 70 (10 is too near the start, 90 the end)
    assert prune_key_points(kp, 20, 100).tolist() == [30, 50, 70]
    kept, sep = bounded_key_points(kp, 20, 100, None)
    assert kept.tolist() == [30, 50, 70] and sep == 20
    kept, sep = bounded_key_points(kp, 20, 100, 4)        # 3 key points = 4 states: fits
    assert kept.tolist() == [30, 50, 70] and sep == 20
    kept, sep = bounded_key_points(kp, 20, 100, 3)        # at most 2: 21 drops 50
    assert kept.tolist() == [30, 70] and sep == 21
    kept, sep = bounded_key_points(kp, 20, 100, 2)        # at most 1
    assert kept.size == 1 and prune_key_points(kp, sep - 1, 100).size > 1


def test_learner_bounds_the_state_count():
    from keytraj.datasets import painting_panel

    s = painting_panel(n_subjects=1, demos_per_subject=3, duration_scale=0.3, random_state=2)
    free = TrajectoryLearner(max_states=None, n_symbols=8).fit(s.demonstrations, times=s.times,
                                                  columns=s.columns)
    assert free.n_states_ > 12
    bounded = TrajectoryLearner(max_states=12, n_symbols=8).fit(s.demonstrations, times=s.times,
                                                   columns=s.columns)
    assert bounded.n_states_ <= 12
    assert bounded.key_point_separation_ > 20
    assert any("max_states=12" in a for a in bounded.adaptations_)
    assert bounded.hmm_.band_.shape == (bounded.n_states_, 3)
    assert np.isfinite(bounded.trajectory_).all()


def test_cache_dir_left_alone_when_the_package_is_writable(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    assert _numba_cache.package_cache_writable(tmp_path)
    assert _numba_cache.configure(tmp_path) is None
    assert "NUMBA_CACHE_DIR" not in os.environ


def test_numba_cache_goes_to_the_user_dir_when_the_package_is_read_only(tmp_path):
    """A copy of the package whose __pycache__ cannot be created (a plain file is in
    its way: this holds for root too, unlike permission bits): the kernels are cached
    under $XDG_CACHE_HOME/keytraj/numba, and a second process loads them from there."""
    site = tmp_path / "site"
    shutil.copytree(SRC, site / "keytraj", ignore=shutil.ignore_patterns("__pycache__"))
    (site / "keytraj" / "__pycache__").write_text("not a folder")
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "KEYTRAJ_CACHE_DIR")}
    env.update(PYTHONPATH=str(site), XDG_CACHE_HOME=str(tmp_path / "cache"),
               PYTHONDONTWRITEBYTECODE="1")
    code = ("import os, keytraj.dtw as d; d.dtw([1., 2., 3.], [1., 2.]); "
            "print(os.environ['NUMBA_CACHE_DIR']); "
            "print(sum(d._dtw_window_kernel.stats.cache_hits.values()))")
    runs = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, timeout=300) for _ in range(2)]
    for r in runs:
        assert r.returncode == 0, r.stderr
    cache = tmp_path / "cache" / "keytraj" / "numba"
    assert runs[0].stdout.split()[0] == str(cache)
    assert list(cache.rglob("*_dtw_window_kernel*.nbi"))
    assert runs[0].stdout.split()[1] == "0"      # compiled the first time
    assert int(runs[1].stdout.split()[1]) >= 1   # loaded from the user cache


def test_import_and_help_load_nothing_heavy():
    """`import keytraj` and `keytraj --help` import neither NumPy nor numba, SciPy,
    scikit-learn, matplotlib or dask (they load when a command needs them)."""
    code = ("import sys; import keytraj, keytraj.cli; from click.testing import CliRunner; "
            "r = CliRunner().invoke(keytraj.cli.cli, ['--help']); assert r.exit_code == 0; "
            "print(' '.join(m for m in ('numpy', 'numba', 'scipy', 'sklearn', 'matplotlib', "
            "'dask') if m in sys.modules))")
    env = {**os.environ, "PYTHONPATH": str(SRC.parent)}
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == ""
    # and the names are still there, on first use
    r = subprocess.run([sys.executable, "-c", "import keytraj; print(keytraj.TrajectoryLearner"
                        ".__name__, keytraj.load_model.__module__)"], env=env,
                       capture_output=True, text=True, timeout=120)
    # keytraj.load_model(path) is TrajectoryLearner.load(path), defined in the package
    # itself so that model_io never imports the learner (the import-cycle test)
    assert r.stdout.split() == ["TrajectoryLearner", "keytraj"], r.stderr


def _small_csv_set(folder, random_state):
    """4 short painting demonstrations (2 subjects) as CSV files in ``folder``; their paths."""
    from keytraj.io import write_trajectory
    from keytraj.datasets import painting_panel

    s = painting_panel(random_state=random_state, duration_scale=0.05, n_subjects=2,
                       demos_per_subject=2)
    files = []
    for m, (t, x) in enumerate(zip(s.times, s.demonstrations)):
        files.append(str(folder / f"d{m}.csv"))
        write_trajectory(files[-1], t, x, s.columns)
    return files


def test_learn_imports_no_interpolation_learning_or_plotting_library(tmp_path):
    """A plain `keytraj learn` of CSV files loads neither scipy.interpolate (the learner
    solves its spline itself: the import cost 0.3 s) nor SciPy's spatial, ndimage or
    optimize, scikit-learn, matplotlib, plotly, dask or the C3D and ROS readers.
    (numba itself imports scipy.linalg for its own BLAS check, which is not ours.)"""
    files = _small_csv_set(tmp_path, random_state=0)
    code = ("import sys, warnings; warnings.simplefilter('ignore'); import keytraj.cli\n"
            "try:\n    keytraj.cli.main(['learn', '-q', *sys.argv[1:]])\n"
            "except SystemExit as e:\n    assert not e.code, e.code\n"
            "print(' '.join(m for m in ('scipy.interpolate', 'scipy.spatial', "
            "'scipy.ndimage', 'scipy.optimize', 'sklearn', 'matplotlib', 'plotly', 'dask', "
            "'ezc3d', 'rosbags') if m in sys.modules))")
    env = {**os.environ, "PYTHONPATH": str(SRC.parent)}
    r = subprocess.run([sys.executable, "-c", code, *files, "-o", str(tmp_path / "out.csv")],
                       env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out.csv").stat().st_size > 0
    assert r.stdout.strip().splitlines()[-1:] in ([], [""]), r.stdout


def test_first_run_compiles_the_hmm_kernels_in_a_second_process(tmp_path):
    """With an empty numba cache, `keytraj learn` starts keytraj._runtime.warmup's child, which
    compiles the Baum-Welch kernels while the command compiles DTW and LBG; the learner
    waits for it and *loads* those kernels from the cache (a cache hit is only possible
    from the child: the cache was empty).  The trajectory is the one of an ordinary fit."""
    from keytraj.io import load_demonstrations

    files = _small_csv_set(tmp_path, random_state=1)
    out = tmp_path / "out.csv"
    code = ("import sys, warnings; warnings.simplefilter('ignore')\n"
            "import keytraj._runtime.warmup as w, keytraj.cli, keytraj.hmm._scaled as h\n"
            "assert not w.hmm_kernels_cached()\n"
            "try:\n    keytraj.cli.main(['learn', '-q', *sys.argv[1:]])\n"
            "except SystemExit as e:\n    assert not e.code, e.code\n"
            "print(sum(h._accumulate_one.stats.cache_hits.values()), "
            "sum(h._accumulate_one.stats.cache_misses.values()), w.hmm_kernels_cached())")
    env = {k: v for k, v in os.environ.items() if k != "KEYTRAJ_NO_WARMUP"}
    env.update(PYTHONPATH=str(SRC.parent), NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    r = subprocess.run([sys.executable, "-c", code, *files, "-o", str(out)], env=env,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    hits, misses, cached = r.stdout.split()[-3:]
    assert int(hits) >= 1 and int(misses) == 0 and cached == "True", r.stdout
    ours = np.loadtxt(out, delimiter=",", skiprows=1, comments="#")
    with warnings.catch_warnings():     # tiny data: Q and N_s are lowered, with warnings
        warnings.simplefilter("ignore")
        model = TrajectoryLearner().fit(load_demonstrations(files))
    np.testing.assert_allclose(ours[:, 1:], model.trajectory_, rtol=0, atol=1e-9)
