"""Time ``keytraj learn`` on experiment-1-sized data and report peak memory.

Usage::

    python benchmarks/bench_pipeline.py [--repeat 3]

Prints a table: the in-process ``TrajectoryLearner.fit`` time per step (warm: the
numba kernels are compiled and cached by a first run), and the wall time and peak
resident memory of the whole ``keytraj learn`` command in a fresh process (Python
start-up, imports, reading 12 CSV files, learning and writing included).
"""
from __future__ import annotations

import argparse
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    from keytraj import TrajectoryLearner, load_demonstrations
    from keytraj.datasets import painting_panel, save_csv_set

    s = painting_panel(random_state=0)
    with tempfile.TemporaryDirectory() as tmp:
        files = [str(p) for p in save_csv_set(s, Path(tmp), "panel")]
        demos = load_demonstrations(files)
        n = [d.data.shape[0] for d in demos]
        print(f"machine: {platform.machine()} {platform.processor() or ''}, "
              f"{os.cpu_count()} cores, Python {platform.python_version()}, "
              f"{platform.system()} {platform.release()}")
        print(f"data: {len(demos)} demonstrations x {min(n)}-{max(n)} frames "
              f"(mean {np.mean(n):.0f}) x {demos[0].data.shape[1]}-D")
        TrajectoryLearner().fit(demos)  # compile / load the numba cache
        fits = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            model = TrajectoryLearner().fit(demos)
            fits.append((time.perf_counter() - t0, model.timings_))
        best = min(fits, key=lambda f: f[0])
        print()
        print(f"{'step (Table II)':<28}{'CPU s':>9}{'wall s':>9}")
        for step, (c, w) in best[1].items():
            print(f"{step.replace('_', ' '):<28}{c:>9.3f}{w:>9.3f}")
        print(f"{'fit, total (best of %d)' % args.repeat:<28}{'':>9}{best[0]:>9.3f}")
        print()
        walls = []
        for _ in range(args.repeat):
            out = Path(tmp) / "gen.csv"
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "keytraj", "learn", *files, "-o", str(out),
                            "-q"], check=True)
            walls.append(time.perf_counter() - t0)
        peak_kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        print(f"{'keytraj learn (fresh process)':<28}{'':>9}{min(walls):>9.3f}"
              f"   wall s, best of {args.repeat}")
        print(f"{'peak resident memory':<28}{'':>9}{peak_kib / 1024:>9.0f}   MiB")


if __name__ == "__main__":
    main()
