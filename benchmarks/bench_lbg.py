"""Time ``lbg(X, 256, keep=(64,))`` on random-walk-like features of 66,000 x 12.

The data mimic the paper's first experiment (Section V-A): 12 demonstrations of
5,500 frames, 6-D smoothed random-walk poses plus their velocities, z-scored
(2D = 12 features).  Run with ``python benchmarks/bench_lbg.py``.
"""
from __future__ import annotations

import time

import numpy as np

from keytraj.lbg import lbg


def random_walk_features(n_demos=12, n_frames=5500, dim=6, seed=0):
    """Stacked z-scored [position, velocity] features, shape (n_demos * n_frames, 2 dim)."""
    rng = np.random.default_rng(seed)
    kernel = np.ones(50) / 50
    demos = []
    for _ in range(n_demos):
        pos = np.cumsum(rng.normal(size=(n_frames, dim)), axis=0)
        pos = np.stack([np.convolve(pos[:, d], kernel, mode="same") for d in range(dim)], 1)
        demos.append(np.hstack([pos, np.gradient(pos, axis=0)]))
    U = np.vstack(demos)
    return (U - U.mean(axis=0)) / U.std(axis=0)


def main(repeats=5):
    X = random_walk_features()
    lbg(X[:2000], 8, keep=(4,))   # numba compile / cache load
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = lbg(X, 256, keep=(64,))
        times.append(time.perf_counter() - t0)
    n_iter = {k: res.history_n_clusters.count(k) for k in sorted(set(res.history_n_clusters))}
    print(f"X shape {X.shape}; lbg(X, 256, keep=(64,)): best {min(times):.3f} s, "
          f"median {np.median(times):.3f} s over {repeats} runs")
    centroids, labels = res.codebooks[64]
    print(f"distortion at 64: {np.mean(np.sum((X - centroids[labels]) ** 2, 1)):.4f}, "
          f"at 256: {res.distortion:.4f}")
    print("Lloyd assignments per codebook size:", n_iter)


if __name__ == "__main__":
    main()
