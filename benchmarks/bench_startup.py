"""Where the wall time of a fresh ``keytraj learn`` goes, against programs that do less.

Usage::

    python benchmarks/bench_startup.py [--repeat 5]

Times fresh processes, interleaved in ``--repeat`` rounds so that a drift of the
machine's speed touches every row alike, and prints the best and the median wall
time of each:

* the interpreter alone, ``import numpy``, ``import numba``, and ``import
  scipy.linalg`` after NumPy (what numba's CPU target imports for its BLAS check);
* the smallest numba program: one ``@njit(cache=True)`` function of one line,
  compiled and cached by a first run, called once.  Every process that runs a
  numba kernel pays this.  The same program under the numba and SciPy settings
  that might shorten numba's start (``NUMBA_OPT=0``, ``NUMBA_DISABLE_INTEL_SVML=1``,
  ``SCIPY_ARRAY_API=1``; the cached code is loaded either way, so these rows show
  only whether the setting changes the start), and the same function built ahead
  of time by ``numba.pycc`` (if ``gcc`` is on PATH), imported and called without
  numba;
* ``keytraj --help``, and ``keytraj learn`` on the paper-sized painting set (12
  CSV files, 66,675 frames, as ``bench_pipeline.py``), with the kernels cached;
  ``--help`` also through the ``keytraj`` console script beside the interpreter
  (a wrapper such as pyenv's shim adds its own start to that).

It then times ``TrajectoryLearner.fit`` on the same demonstrations in this (warm)
process, and prints the sum of the smallest numba program and that fit: a bound
below which no numba-based ``keytraj learn`` of this data can go on this machine.
"""
from __future__ import annotations

import argparse
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

_ONE_KERNEL = textwrap.dedent("""\
    import numba

    @numba.njit(cache=True)
    def f(x):
        return x + 1.0

    f(1.0)
    """)

_PYCC_BUILD = textwrap.dedent("""\
    import sys
    from numba.pycc import CC

    cc = CC("one_kernel_aot")
    cc.output_dir = sys.argv[1]

    @cc.export("f", "f8(f8)")
    def f(x):
        return x + 1.0

    cc.compile()
    """)


def _wall(cmd, env):
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()

    from keytraj import TrajectoryLearner, load_demonstrations
    from keytraj.datasets import painting_panel, save_csv_set

    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        files = [str(p) for p in save_csv_set(painting_panel(random_state=0), tmp, "panel")]
        kernel = tmp / "one_kernel.py"
        kernel.write_text(_ONE_KERNEL)
        env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp / "numba_cache"))
        learn = [py, "-m", "keytraj", "learn", "-q", *files, "-o", str(tmp / "gen.csv")]
        rows = [
            ("python -c pass", [py, "-c", "pass"], os.environ),
            ("import numpy", [py, "-c", "import numpy"], os.environ),
            ("import numpy, scipy.linalg", [py, "-c", "import numpy, scipy.linalg"],
             os.environ),
            ("import numba", [py, "-c", "import numba"], os.environ),
            ("one cached numba kernel, called once", [py, str(kernel)], env),
        ]
        for setting in ("NUMBA_OPT=0", "NUMBA_DISABLE_INTEL_SVML=1", "SCIPY_ARRAY_API=1"):
            key, value = setting.split("=")
            rows.append((f"  the same, {setting}", [py, str(kernel)], dict(env, **{key: value})))
        if shutil.which("gcc"):
            build = tmp / "build_aot.py"
            build.write_text(_PYCC_BUILD)
            subprocess.run([py, str(build), str(tmp)], check=True, env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            rows.append(("  the same function by numba.pycc",
                         [py, "-c", "import one_kernel_aot; one_kernel_aot.f(1.0)"],
                         dict(env, PYTHONPATH=str(tmp))))
        rows.append(("python -m keytraj --help", [py, "-m", "keytraj", "--help"], os.environ))
        script = Path(py).parent / "keytraj"
        if script.is_file():
            rows.append(("keytraj --help (console script)", [str(script), "--help"],
                         os.environ))
        rows += [
            ("keytraj learn, paper-sized set", learn, os.environ),
        ]
        for _, cmd, e in rows[4:]:           # compile and cache before timing
            _wall(cmd, e)
        walls = {name: [] for name, _, _ in rows}
        for _ in range(args.repeat):
            for name, cmd, e in rows:
                walls[name].append(_wall(cmd, e))

        demos = load_demonstrations(files)
        TrajectoryLearner().fit(demos)
        fits = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            TrajectoryLearner().fit(demos)
            fits.append(time.perf_counter() - t0)

    n = [d.data.shape[0] for d in demos]
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, {platform.system()} {platform.release()}; "
          f"load average at the end {os.getloadavg()[0]:.2f}")
    print(f"data: {len(n)} demonstrations, {sum(n)} frames; {args.repeat} interleaved rounds")
    print()
    print(f"{'fresh process':<40}{'best s':>9}{'median s':>10}")
    for name, w in walls.items():
        print(f"{name:<40}{min(w):>9.3f}{statistics.median(w):>10.3f}")
    print()
    floor = min(walls["one cached numba kernel, called once"])
    print(f"{'TrajectoryLearner.fit, warm, in process':<40}{min(fits):>9.3f}"
          f"{statistics.median(fits):>10.3f}")
    print(f"{'one-kernel program + fit (best)':<40}{floor + min(fits):>9.3f}")


if __name__ == "__main__":
    main()
