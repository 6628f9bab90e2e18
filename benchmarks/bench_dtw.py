"""Benchmark keytraj.dtw at the paper's scale (Section V-A).

12 demonstrations of about 5500 frames x 6-D aligned against a 5522-frame reference
with band=0.1 (warm: the numba kernels are compiled before timing), compared for speed
with dtaidistance's C implementation (``dtw_ndim.warping_path`` with a window).

dtaidistance uses a squared-Euclidean local cost and a slightly different window
(``|i - j| < window + |R - F|``), so its costs and paths are not expected to equal
ours; it is a speed reference only.  Its ``warping_paths`` stores the full
``(R+1) x (F+1)`` float64 matrix, which the table reports next to our band storage.

``--multiscale`` instead checks the coarse-to-fine solver (used above
``TrajectoryLearner.dtw_max_cells`` band cells) against the exact banded DTW on the
paper-sized set: the 12 ``painting_panel()`` demonstrations, z-scored positions as the
learner aligns them, against the median-length one, band 0.1, the solver forced with
``max_cells=1``.  It prints, per demonstration, both costs, their ratio, the mean and
largest difference of the two frame maps (the reference frame matched to each test
frame, in frames) and both times.

Run::

    python benchmarks/bench_dtw.py [--demos 12] [--band 0.1] [--seed 0] [--no-dtaidistance]
    python benchmarks/bench_dtw.py --multiscale [--band 0.1]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from keytraj import dtw as kdtw


def make_demos(n_demos: int, n_ref: int, random_state=0):
    """Smooth 6-D reference and time-warped, noisy demonstrations of ~5500 frames."""
    rng = np.random.default_rng(random_state)
    t = np.linspace(0.0, 1.0, n_ref)
    freqs = rng.uniform(0.5, 4.0, size=(3, 6))
    phases = rng.uniform(0, 2 * np.pi, size=(3, 6))
    amps = rng.uniform(0.2, 1.0, size=(3, 6))

    def curve(tt):
        return sum(a * np.sin(2 * np.pi * f * tt[:, None] + p)
                   for a, f, p in zip(amps, freqs, phases))

    reference = curve(t)
    demos = []
    for _ in range(n_demos):
        n = int(rng.integers(5400, 5601))
        s = np.linspace(0.0, 1.0, n)
        bump = rng.uniform(-0.04, 0.04) * np.sin(np.pi * s) * rng.uniform(0.5, 1.5)
        warped = np.clip(s + bump, 0.0, 1.0)            # monotone time warp
        demos.append(curve(warped) + 0.01 * rng.normal(size=(n, 6)))
    return reference, demos


def _mib(nbytes: float) -> str:
    return f"{nbytes / 2**20:8.2f}"


def compare_multiscale(band):
    """Coarse-to-fine against exact banded DTW on ``painting_panel()``'s positions."""
    from keytraj.datasets import painting_panel

    s = painting_panel(random_state=0)
    pos = [d[:, :3] for d in s.demonstrations]
    mean = np.mean(np.concatenate(pos), axis=0)
    sd = np.std(np.concatenate(pos), axis=0)
    pos = [np.ascontiguousarray((p - mean) / sd) for p in pos]
    r = int(np.argsort([len(p) for p in pos])[len(pos) // 2])
    ref = pos[r]
    kdtw.dtw(ref[:50], pos[0][:50], band=band)                     # compile
    kdtw.dtw(ref[:200], pos[0][:200], band=band, max_cells=1)
    print(f"reference: demonstration {r} ({len(ref)} frames), band {band}, "
          f"radius {kdtw.MULTISCALE_RADIUS}")
    print("| demo | frames | exact cost | coarse-to-fine cost | ratio | map diff mean | "
          "map diff max | exact s | c-t-f s |")
    print("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    ratios, means = [], []
    for m, x in enumerate(pos):
        if m == r:
            continue
        t0 = time.perf_counter()
        c_e, p_e = kdtw.dtw(ref, x, band=band)
        t1 = time.perf_counter()
        c_m, p_m = kdtw.dtw(ref, x, band=band, max_cells=1)
        t2 = time.perf_counter()
        u_e = kdtw.dtw_path_to_map(p_e, len(x))
        u_m = kdtw.dtw_path_to_map(p_m, len(x))
        diff = np.abs(u_e - u_m)
        ratios.append(c_m / c_e)
        means.append(diff.mean())
        print(f"| {m} | {len(x)} | {c_e:.2f} | {c_m:.2f} | {c_m / c_e:.5f} | "
              f"{diff.mean():.2f} | {diff.max():.0f} | {t1 - t0:.3f} | {t2 - t1:.3f} |")
    print(f"cost ratio: median {np.median(ratios):.5f}, worst {max(ratios):.5f}; "
          f"mean map difference {np.mean(means):.2f} frames")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=int, default=12)
    parser.add_argument("--ref-length", type=int, default=5522)
    parser.add_argument("--band", type=float, default=0.1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-dtaidistance", action="store_true")
    parser.add_argument("--multiscale", action="store_true",
                        help="coarse-to-fine against exact, on the paper-sized set")
    args = parser.parse_args(argv)
    if args.multiscale:
        compare_multiscale(args.band)
        return

    reference, demos = make_demos(args.demos, args.ref_length, args.seed)
    R = reference.shape[0]
    # warm-up: compile (or load from cache) the numba kernels
    kdtw.dtw(reference[:50], demos[0][:60], band=args.band)
    kdtw.dtw(reference[:50], demos[0][:60], band=args.band, return_path=False)

    ddtw = None
    if not args.no_dtaidistance:
        try:
            from dtaidistance import dtw_ndim as ddtw
            ddtw.warping_path(reference[:50], demos[0][:60], window=10, use_c=True)
        except ImportError:
            print("dtaidistance not installed: skipping the comparison")

    header = (f"{'demo':>4} {'F':>5} {'w':>4} {'path ms':>8} {'cost ms':>8} "
              f"{'band MiB':>8} {'P':>6}")
    if ddtw is not None:
        header += f" | {'dtai path ms':>12} {'dtai cost ms':>12} {'full MiB':>8}"
    print(f"R={R} reference frames, D={reference.shape[1]}, band={args.band}")
    print(header)
    print("-" * len(header))
    totals = np.zeros(4)
    peak_band = 0
    for m, demo in enumerate(demos):
        F = demo.shape[0]
        w = kdtw.band_width(R, F, args.band)
        lo, hi = kdtw._band_bounds(R, F, w)
        width = int((hi - lo).max()) + 1
        # the kernel's arrays: int8 directions (R, W), two float64 cost rows (2, W) and
        # the int64 bounds (2, R) (tests/test_dtw.py checks the kernel against this)
        storage = R * width + 16 * width + 16 * R
        peak_band = max(peak_band, storage)
        t0 = time.perf_counter()
        cost, path = kdtw.dtw(reference, demo, band=args.band)
        t1 = time.perf_counter()
        kdtw.dtw(reference, demo, band=args.band, return_path=False)
        t2 = time.perf_counter()
        row = (f"{m:>4} {F:>5} {w:>4} {1e3 * (t1 - t0):8.1f} {1e3 * (t2 - t1):8.1f} "
               f"{_mib(storage)} {len(path):>6}")
        totals[:2] += (t1 - t0, t2 - t1)
        if ddtw is not None:
            window = w + 1  # dtaidistance: |i - j| < window + |R - F|
            t3 = time.perf_counter()
            ddtw.warping_path(reference, demo, window=window, use_c=True)
            t4 = time.perf_counter()
            ddtw.distance(reference, demo, window=window, use_c=True)
            t5 = time.perf_counter()
            totals[2:] += (t4 - t3, t5 - t4)
            row += f" | {1e3 * (t4 - t3):12.1f} {1e3 * (t5 - t4):12.1f} " \
                   f"{_mib((R + 1) * (F + 1) * 8)}"
        print(row)
    print("-" * len(header))
    line = f"{'all':>4} {'':>5} {'':>4} {1e3 * totals[0]:8.1f} {1e3 * totals[1]:8.1f} " \
           f"{_mib(peak_band)} {'':>6}"
    if ddtw is not None:
        line += f" | {1e3 * totals[2]:12.1f} {1e3 * totals[3]:12.1f}"
    print(line)
    print(f"peak band storage {peak_band / 2**20:.2f} MiB vs a full R x F float64 matrix of "
          f"{R * max(d.shape[0] for d in demos) * 8 / 2**20:.1f} MiB")


if __name__ == "__main__":
    main()
