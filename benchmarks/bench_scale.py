"""Learning cost against the amount of data: time and peak memory per frame.

Usage::

    python benchmarks/bench_scale.py [--family slow|many|both] [--sizes 50000,100000,...]

Two families of synthetic painting data (``keytraj.datasets.painting_panel``),
each at total frame counts from 50k to 2M (6 sizes by default):

* ``slow``: the same task slowed down: 12 demonstrations, 6-D, ``duration_scale``
  chosen so that the total is the size (1.0 is the paper's 66,700 frames);
* ``many``: many short demonstrations: 30 %-length demonstrations (about 1,670
  frames each), 4 per subject, as many subjects as the size needs.

Each size runs in a fresh process (so that its peak resident memory is its own):
the data are generated, ``TrajectoryLearner().fit`` runs once, and the process
prints wall and CPU seconds of the fit, its peak RSS (``ru_maxrss``, data
included), N_s, the Baum-Welch iterations and the per-step wall times.  "KiB/frame
net" is the peak RSS above the process's RSS after its imports (about 150 MiB of
NumPy, numba and keytraj), per frame: the memory that grows with the data.  The numba
kernels must already be cached (run any fit once before).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time, warnings
warnings.simplefilter("ignore")
from keytraj.datasets import painting_panel
from keytraj.learner import TrajectoryLearner
rss_start = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
family, size = sys.argv[1], int(sys.argv[2])
if family == "slow":
    s = painting_panel(duration_scale=size / 66700.0, random_state=0)
else:
    subjects = max(1, round(size / (4 * 1667)))
    s = painting_panel(n_subjects=subjects, demos_per_subject=4, duration_scale=0.3,
                       random_state=0)
frames = sum(len(d) for d in s.demonstrations)
rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0, c0 = time.perf_counter(), time.process_time()
m = TrajectoryLearner().fit(s.demonstrations, times=s.times, columns=s.columns)
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
print(json.dumps({"frames": frames, "demos": len(s.demonstrations), "wall": wall, "cpu": cpu,
                  "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "data_rss_mb": rss0 / 1024, "start_rss_mb": rss_start / 1024,
                  "n_states": m.n_states_,
                  "n_iter": m.hmm_.n_iter_, "steps": {k: w for k, (c, w) in m.timings_.items()}}))
"""

SIZES = (50_000, 100_000, 250_000, 500_000, 1_000_000, 2_000_000)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", choices=("slow", "many", "both"), default="both")
    ap.add_argument("--sizes", default=",".join(map(str, SIZES)))
    args = ap.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    families = ("slow", "many") if args.family == "both" else (args.family,)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, load average {os.getloadavg()[0]:.1f}")
    short = {"preprocessing": "prep", "lbg_clustering": "lbg", "hmm_training": "bw",
             "hmm_inference": "vit", "dtw_alignment": "dtw"}
    for family in families:
        print(f"\nfamily: {family}")
        print(f"| {'frames':>9} | {'demos':>5} | {'N_s':>4} | {'BW it':>5} | {'wall s':>7} | "
              f"{'CPU s':>7} | {'peak MiB':>8} | {'us/frame':>8} | {'CPU us/frame':>12} | "
              f"{'KiB/frame':>9} | {'KiB/frame net':>13} | "
              + " | ".join(f"{v:>5}" for v in short.values()) + " |")
        print("|" + "---:|" * (11 + len(short)))
        for size in sizes:
            proc = subprocess.run([sys.executable, "-c", CHILD, family, str(size)],
                                  capture_output=True, text=True)
            if proc.returncode != 0:
                print(f"| {size:>9} | failed: {proc.stderr.strip().splitlines()[-1]} |")
                continue
            r = json.loads(proc.stdout.strip().splitlines()[-1])
            per = 1e6 * r["wall"] / r["frames"]
            cpu_per = 1e6 * r["cpu"] / r["frames"]
            kib = 1024 * r["rss_mb"] / r["frames"]
            # above the process's resident memory after its imports (data included)
            net = 1024 * (r["rss_mb"] - r["start_rss_mb"]) / r["frames"]
            steps = " | ".join(f"{r['steps'].get(k, 0):>5.1f}" for k in short)
            print(f"| {r['frames']:>9} | {r['demos']:>5} | {r['n_states']:>4} | "
                  f"{r['n_iter']:>5} | {r['wall']:>7.1f} | {r['cpu']:>7.1f} | "
                  f"{r['rss_mb']:>8.0f} | {per:>8.1f} | {cpu_per:>12.1f} | {kib:>9.2f} | "
                  f"{net:>13.2f} | {steps} |", flush=True)


if __name__ == "__main__":
    main()
