"""Fuzz keytraj's readers, model loader and outputs; print counts per format and class.

    python benchmarks/fuzz.py --n 5000 [--seed 0] [--show 20]
    python benchmarks/fuzz.py --c3d-cost [--repeat 20]

The first writes the seed corpus of tests/fuzz (CSV, .dat, NPZ, C3D, ROS 1 and ROS 2
bags, a model file), draws ``--n`` mutations (formats in turn, mutators at random from
``--seed``), runs each ``keytraj learn`` / ``keytraj plot --model`` in-process and
classifies it with the oracle of ``tests/fuzz/fuzzlib.py`` (ok / clean error /
failure). Failures are listed with their mutation, so each can be rebuilt. Exit
status 1 if any failure.

The second measures what reading a C3D file in a forked child (the default, so that
a crash in ezc3d cannot end keytraj) costs against reading it in-process: best of
``--repeat`` wall times for the 60-frame seed file and for a 10,000-frame file.
"""
import argparse
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "fuzz"))
sys.path.insert(0, str(ROOT / "src"))

import fuzzlib  # noqa: E402


def fuzz(n, seed, show):
    with tempfile.TemporaryDirectory() as d:
        corpus = fuzzlib.make_corpus(Path(d) / "corpus")
        t0 = time.perf_counter()
        cases = fuzzlib.sample(corpus, n, seed, Path(d) / "work")
        wall = time.perf_counter() - t0
    table = fuzzlib.counts(cases)
    print(f"{n} mutations, seed {seed}, {wall:.0f} s ({1000 * wall / n:.0f} ms per run)\n")
    print("| format | ok | clean error | failure |\n| --- | ---: | ---: | ---: |")
    for fmt, row in table.items():
        print(f"| {fmt} | {row['ok']} | {row['clean']} | {row['failure']} |")
    tot = {k: sum(r[k] for r in table.values()) for k in ("ok", "clean", "failure")}
    print(f"| **all** | **{tot['ok']}** | **{tot['clean']}** | **{tot['failure']}** |")
    failures = [c for c in cases if c.outcome == "failure"]
    for c in failures[:show]:
        print(f"\nFAILURE {c.fmt}: {c.what}\n  {c.reason}\n  keytraj {' '.join(c.argv)}")
    if show:
        common = Counter(c.stderr.split(": ", 3)[-1][:60] for c in cases
                         if c.outcome == "clean")
        print(f"\nmost common clean errors (of {tot['clean']}):")
        for msg, k in common.most_common(show):
            print(f"  {k:5d}  {msg}")
    return 1 if failures else 0


def c3d_cost(repeat):
    import numpy as np

    from keytraj.io import _c3d

    with tempfile.TemporaryDirectory() as d:
        small = fuzzlib.write_c3d(Path(d) / "small.c3d")
        old = fuzzlib.N_FRAMES
        fuzzlib.N_FRAMES = 10_000
        try:
            big = fuzzlib.write_c3d(Path(d) / "big.c3d")
        finally:
            fuzzlib.N_FRAMES = old
        print("| file | in-process s | forked child s | cost of the child s |")
        print("| --- | ---: | ---: | ---: |")
        for name, path in (("60 frames, 3 markers", small), ("10,000 frames, 3 markers", big)):
            times = {}
            for isolated in (False, True):
                best = np.inf
                for _ in range(repeat):
                    t0 = time.perf_counter()
                    _c3d.read_c3d(path, isolated=isolated)
                    best = min(best, time.perf_counter() - t0)
                times[isolated] = best
            print(f"| {name} | {times[False]:.4f} | {times[True]:.4f} | "
                  f"{times[True] - times[False]:+.4f} |")
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--show", type=int, default=20, help="failures and errors to list")
    ap.add_argument("--c3d-cost", action="store_true")
    ap.add_argument("--repeat", type=int, default=20)
    args = ap.parse_args()
    sys.exit(c3d_cost(args.repeat) if args.c3d_cost else fuzz(args.n, args.seed, args.show))


if __name__ == "__main__":
    main()
