"""Time keytraj's TrajectoryLearner against GMM/GMR with 40 Gaussians (Tables II and III).

Experiment-1-sized synthetic data: ``painting_panel()``, 12 demonstrations of about
5500 frames x 6 columns (x, y, z, roll, pitch, yaw).  keytraj is timed warm: every
numba kernel is compiled first by a fit on a short set (``--warm full`` repeats the
full fit instead).  GMM/GMR is :class:`keytraj.baselines.GMRBaseline` with
``n_components=40`` (scikit-learn's full-covariance GaussianMixture after DTW
alignment against the demonstration of median length), timed from the raw
demonstrations like the learner.  Both are printed in one table, per step, in CPU
and wall seconds, with the machine.

    python benchmarks/bench_gmr.py [--components 40] [--duration-scale 1.0]
                                   [--repeat 1] [--warm short|full] [--init time|kmeans]
"""
from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from keytraj.baselines import GMR_TIMING_STEPS, GMRBaseline
from keytraj.datasets import painting_panel
from keytraj.learner import TIMING_STEPS, TrajectoryLearner


def _fit_timed(make, data):
    cpu0, wall0 = time.process_time(), time.perf_counter()
    est = make().fit(data.demonstrations, times=data.times, columns=data.columns)
    return est, (time.process_time() - cpu0, time.perf_counter() - wall0)


def _mean_timings(runs, steps):
    out = {}
    for s in steps:
        vals = [r[s] for r in runs if s in r]
        if vals:
            out[s] = tuple(np.mean(vals, axis=0))
    return out


def _machine():
    import numba
    import sklearn
    from threadpoolctl import threadpool_info

    blas = ", ".join(f"{i['internal_api']}x{i['num_threads']}" for i in threadpool_info())
    return [f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
            f"os.cpu_count()={os.cpu_count()}",
            f"python {platform.python_version()}, numpy {np.__version__}, scikit-learn "
            f"{sklearn.__version__}, numba {numba.__version__} "
            f"(threads={numba.get_num_threads()}), thread pools: {blas}"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--components", type=int, default=40, help="GMM components (paper: 40)")
    ap.add_argument("--duration-scale", type=float, default=1.0)
    ap.add_argument("--repeat", type=int, default=1, help="timed runs of each method")
    ap.add_argument("--warm", choices=("short", "full"), default="short")
    ap.add_argument("--init", choices=("time", "kmeans"), default="time",
                    help="GMM initialisation: time slices (as [4]) or scikit-learn's k-means")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    data = painting_panel(duration_scale=args.duration_scale, random_state=args.seed)
    lengths = [d.shape[0] for d in data.demonstrations]
    print("\n".join(_machine()))
    print(f"data: painting_panel(duration_scale={args.duration_scale}), "
          f"{len(lengths)} demonstrations x {min(lengths)}-{max(lengths)} frames "
          f"(mean {np.mean(lengths):.0f}) x {len(data.columns)} columns")

    warm = data if args.warm == "full" else painting_panel(n_subjects=1, demos_per_subject=2,
                                                           duration_scale=0.1)
    _fit_timed(TrajectoryLearner, warm)

    kt_runs, kt_totals, gm_runs, gm_totals = [], [], [], []
    for _ in range(args.repeat):
        learner, total = _fit_timed(TrajectoryLearner, data)
        kt_runs.append(learner.timings_)
        kt_totals.append(total)
    for _ in range(args.repeat):
        est, total = _fit_timed(
            lambda: GMRBaseline(n_components=args.components, init=args.init,
                                random_state=args.seed), data)
        gm_runs.append(est.timings_)
        gm_totals.append(total)
    kt = _mean_timings(kt_runs, TIMING_STEPS)
    gm = _mean_timings(gm_runs, GMR_TIMING_STEPS)

    print(f"keytraj: N_s={learner.n_states_}, Q={learner.n_symbols_}, "
          f"{learner.hmm_.n_iter_} Baum-Welch iterations; X_gen {learner.trajectory_.shape[0]} "
          "frames")
    print(f"GMM/GMR: K={est.n_components_}, init={args.init}, {est.gmm_.n_iter_} EM iterations "
          f"(converged={est.converged_}), reference X{est.reference_ + 1} "
          f"({lengths[est.reference_]} frames), {est.aligned_.shape[0] * est.aligned_.shape[1]}"
          " samples")
    print(f"mean of {args.repeat} run(s); seconds as cpu / wall")
    width = 28
    print(f"{'step':<{width}} {'keytraj (Table II)':>22} {'GMM/GMR (Table III)':>22}")

    def cell(d, s):
        return f"{d[s][0]:9.2f} / {d[s][1]:8.2f}" if s in d else f"{'-':>20}"

    for s in dict.fromkeys(TIMING_STEPS + GMR_TIMING_STEPS):
        if s not in kt and s not in gm:
            continue
        print(f"{s:<{width}} {cell(kt, s):>22} {cell(gm, s):>22}")
    kt_tot, gm_tot = np.mean(kt_totals, axis=0), np.mean(gm_totals, axis=0)
    print(f"{'total (fit)':<{width}} {kt_tot[0]:9.2f} / {kt_tot[1]:8.2f}   "
          f"{gm_tot[0]:9.2f} / {gm_tot[1]:8.2f}")
    print(f"GMM/GMR / keytraj wall time: {gm_tot[1] / kt_tot[1]:.1f}x")


if __name__ == "__main__":
    main()
