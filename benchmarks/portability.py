"""Run the numerical tests as other CPUs would: every BLAS kernel and numba target.

Two things differ between x86-64 machines and change the last digits of keytraj's
results: OpenBLAS picks its kernels by CPU (``OPENBLAS_CORETYPE`` overrides the
choice), and numba compiles for the host CPU (``NUMBA_CPU_NAME`` overrides it; each
target gets its own ``NUMBA_CACHE_DIR`` so that no cached code of another target is
loaded).  This script runs the numerical tests under each combination and prints one
row per combination; every row must pass.  A tolerance that holds only on one CPU
fails here.

    python benchmarks/portability.py                     # the default grid, numerical tests
    python benchmarks/portability.py --coretypes Haswell --cpus generic -- tests/test_spline.py

OpenBLAS core types that need instructions this CPU lacks (AVX-512 on an AVX2 machine)
cannot run here and are reported as such, not as failures.
"""
from __future__ import annotations

import argparse
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

#: The tests whose numbers depend on BLAS and on numba's code generation.
NUMERICAL_TESTS = [
    "tests/test_spline.py", "tests/test_dtw.py", "tests/hmm", "tests/test_lbg.py",
    "tests/test_lbg_oracle.py", "tests/test_weighting.py", "tests/test_preprocessing.py",
    "tests/test_correspondence.py", "tests/test_learner_units.py", "tests/test_learner.py",
    "tests/baselines", "tests/screening", "tests/test_orientation.py", "tests/test_limits.py",
    "tests/adaptation", "tests/robot", "tests/test_rests.py",
]


def cpu_flags() -> set:
    """The CPU's feature flags (Linux), empty elsewhere."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return set()
    m = re.search(r"^flags\s*:\s*(.*)$", text, re.M)
    return set(m.group(1).split()) if m else set()


#: What each OpenBLAS core type needs of the CPU.
NEEDS = {"Prescott": set(), "Core2": set(), "Nehalem": {"sse4_2"},
         "Sandybridge": {"avx"}, "Haswell": {"avx2", "fma"}, "Zen": {"avx2", "fma"},
         "SkylakeX": {"avx512f"}, "Cooperlake": {"avx512_bf16"}}


def run(coretype, cpu, tests, pytest_args):
    env = dict(os.environ)
    env["OPENBLAS_CORETYPE"] = coretype
    env["NUMBA_CPU_NAME"] = cpu
    env["NUMBA_CACHE_DIR"] = str(Path(tempfile.gettempdir()) / f"keytraj-portability-{cpu}")
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *pytest_args,
           *tests]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    tail = [ln for ln in proc.stdout.splitlines() if re.search(r"\d+ (passed|failed)", ln)]
    failed = re.findall(r"^FAILED (\S+)", proc.stdout, re.M)
    return proc.returncode, (tail[-1] if tail else proc.stdout[-300:]), failed, \
        time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--coretypes", default="Prescott,Sandybridge,Haswell,Zen",
                    help="comma-separated OPENBLAS_CORETYPE values")
    ap.add_argument("--cpus", default="generic,haswell,host",
                    help="comma-separated NUMBA_CPU_NAME values")
    ap.add_argument("tests", nargs="*", help="test paths (default: the numerical tests)")
    args = ap.parse_args(argv)
    tests = args.tests or [t for t in NUMERICAL_TESTS if (ROOT / t).exists()]
    flags = cpu_flags()
    print(f"{platform.platform()}, {platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}; CPU has "
          f"{', '.join(f for f in ('avx', 'avx2', 'fma', 'avx512f') if f in flags) or '?'}")
    print(f"tests: {' '.join(tests)}")
    print(f"{'OPENBLAS_CORETYPE':<18} {'NUMBA_CPU_NAME':<15} {'result':<40} {'s':>6}")
    bad = 0
    for core in args.coretypes.split(","):
        for cpu in args.cpus.split(","):
            if flags and not NEEDS.get(core, set()) <= flags:
                lacks = "(this CPU lacks " + ", ".join(sorted(NEEDS[core] - flags)) + ")"
                print(f"{core:<18} {cpu:<15} {lacks:<40}")
                continue
            rc, summary, failed, secs = run(core, cpu, tests, [])
            print(f"{core:<18} {cpu:<15} {summary.strip()[:40]:<40} {secs:6.0f}")
            for f in failed:
                print(f"    FAILED {f}")
            bad += rc != 0
    print("all combinations passed" if not bad else f"{bad} combination(s) failed")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
