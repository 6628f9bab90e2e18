"""Would ahead-of-time compiled kernels beat numba's?  The scaled forward pass, both ways.

Usage::

    python benchmarks/bench_aot.py [--repeat 5]

Compiles a line-for-line C translation of ``keytraj.hmm._scaled._forward_scaled`` (the
scaled forward pass with its recorded flush, the innermost loop of Baum-Welch) with the
machine's ``gcc`` at ``-O2`` and ``-O3``, loads it with ``ctypes``, and runs it and
the numba kernel on the HMM and the quantised sequences of the paper-sized painting
set.  Prints the time per lattice cell (sequence frames x states) of each, best of
``--repeat`` passes over the 12 sequences, and whether the outputs are bit-identical.

Then it builds a busy loop with numba's own ahead-of-time compiler, ``numba.pycc``,
and times one call against two calls on two threads, beside the same loop as a
``@njit(nogil=True)`` function: whether pycc-built kernels could still use both cores.

This measures the question behind issue 10's 1-second start: numba's per-process cost
(``bench_startup.py``) could be avoided by building the kernels at install time, but
only if that is worth a second implementation, which it is not if the compiled kernels
run no faster than numba's.  Needs ``gcc``; the C source is not part of keytraj.
"""
from __future__ import annotations

import argparse
import ctypes
import importlib
import shutil
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
from pathlib import Path

import numpy as np

_C = r"""
#include <stdint.h>
#include <stdlib.h>
#define FLUSH 1e-280
#define TINY 5e-324
/* keytraj.hmm._scaled._forward_scaled, line for line (row-major band (N, 3), emis (N, Q)) */
void forward_scaled(int n, int q, int64_t t_len, const double *sp, const double *band,
                    const double *emis, const int64_t *seq, double *alpha, double *scale)
{
    double *prev = calloc(n, sizeof(double)), *cur = calloc(n, sizeof(double)), *tmp;
    int64_t o = seq[0];
    double c = 0.0;
    for (int i = 0; i < n; i++) { double v = sp[i] * emis[i * q + o]; cur[i] = v; c += v; }
    scale[0] = c;
    if (c <= 0.0) goto done;
    for (int i = 0; i < n; i++) {
        double x = cur[i] / c;
        if (x >= FLUSH) { alpha[i] = x; prev[i] = x; }
        else {
            prev[i] = 0.0;
            if (x > 0.0) alpha[i] = x;
            else if (sp[i] > 0.0 && emis[i * q + o] > 0.0) alpha[i] = TINY;
        }
    }
    for (int64_t t = 1; t < t_len; t++) {
        double *at = alpha + t * n, *ap = alpha + (t - 1) * n;
        o = seq[t];
        c = 0.0;
        for (int j = 0; j < n; j++) {
            double v = prev[j] * band[3 * j];
            if (j >= 1) v += prev[j - 1] * band[3 * (j - 1) + 1];
            if (j >= 2) v += prev[j - 2] * band[3 * (j - 2) + 2];
            v *= emis[j * q + o];
            cur[j] = v;
            c += v;
        }
        scale[t] = c;
        if (c <= 0.0) goto done;
        for (int j = 0; j < n; j++) {
            double v = cur[j], x = v / c;
            if (x >= FLUSH) { at[j] = x; cur[j] = x; continue; }
            cur[j] = 0.0;
            if (x > 0.0) at[j] = x;
            else if (v > 0.0) at[j] = TINY;
            else if (emis[j * q + o] > 0.0) {
                if ((prev[j] > 0.0 && band[3 * j] > 0.0)
                    || (j >= 1 && prev[j - 1] > 0.0 && band[3 * (j - 1) + 1] > 0.0)
                    || (j >= 2 && prev[j - 2] > 0.0 && band[3 * (j - 2) + 2] > 0.0))
                    at[j] = TINY;
                else if ((ap[j] != 0.0 && band[3 * j] > 0.0)
                         || (j >= 1 && ap[j - 1] != 0.0 && band[3 * (j - 1) + 1] > 0.0)
                         || (j >= 2 && ap[j - 2] != 0.0 && band[3 * (j - 2) + 2] > 0.0))
                    at[j] = -1.0;
            }
        }
        tmp = prev; prev = cur; cur = tmp;
    }
done:
    free(prev);
    free(cur);
}
"""


_PYCC_BUILD = textwrap.dedent("""\
    import sys
    from numba.pycc import CC

    cc = CC("spin_aot")
    cc.output_dir = sys.argv[1]

    @cc.export("spin", "f8(i8)")
    def spin(n):
        s = 0.0
        for i in range(n):
            s += (i % 7) * 0.5
        return s

    cc.compile()
    """)


def _spin(n):
    s = 0.0
    for i in range(n):
        s += (i % 7) * 0.5
    return s


def _one_and_two_threads(f, n):
    f(n)                                    # load or compile
    t0 = time.perf_counter()
    f(n)
    one = time.perf_counter() - t0
    threads = [threading.Thread(target=f, args=(n,)) for _ in range(2)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return one, time.perf_counter() - t0


def _gil_check(tmp):
    import numba

    build = tmp / "build_spin.py"
    build.write_text(_PYCC_BUILD)
    subprocess.run([sys.executable, str(build), str(tmp)], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sys.path.insert(0, str(tmp))
    aot = importlib.import_module("spin_aot").spin
    n = 200_000_000
    print()
    print(f"{f'a loop of {n:,} steps':<38}{'one call s':>11}{'two threads s':>15}")
    for name, f in (("numba.pycc (ahead of time)", aot),
                    ("@njit(nogil=True)", numba.njit(nogil=True)(_spin))):
        one, two = _one_and_two_threads(f, n)
        print(f"{name:<38}{one:>11.2f}{two:>15.2f}")


def _compile(tmp, opt):
    src = tmp / "forward.c"
    src.write_text(_C)
    lib = tmp / f"forward{opt}.so"
    subprocess.run(["gcc", opt, "-shared", "-fPIC", str(src), "-o", str(lib)], check=True)
    f = ctypes.CDLL(str(lib)).forward_scaled
    p = ctypes.c_void_p
    f.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int64, p, p, p, p, p, p]
    return f


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    if shutil.which("gcc") is None:
        sys.exit("bench_aot.py: needs gcc on PATH")

    from keytraj import TrajectoryLearner, load_demonstrations
    from keytraj.hmm._scaled import _forward_scaled
    from keytraj.datasets import painting_panel, save_csv_set

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        files = save_csv_set(painting_panel(random_state=0), tmp, "panel")
        model = TrajectoryLearner().fit(load_demonstrations([str(f) for f in files]))
        sp = np.ascontiguousarray(model.hmm_.startprob_)
        band = np.ascontiguousarray(model.hmm_.band_)
        emis = np.ascontiguousarray(model.hmm_.emissionprob_)
        seqs = [np.ascontiguousarray(s, dtype=np.int64) for s in model.observations_]
        n, q = emis.shape
        cells = sum(s.shape[0] for s in seqs) * n

        def numba_pass():
            return [_forward_scaled(sp, band, emis, s) for s in seqs]

        def c_pass(f):
            out = []
            for s in seqs:
                alpha, scale = np.zeros((s.shape[0], n)), np.zeros(s.shape[0])
                f(n, q, s.shape[0], sp.ctypes.data, band.ctypes.data, emis.ctypes.data,
                  s.ctypes.data, alpha.ctypes.data, scale.ctypes.data)
                out.append((alpha, scale))
            return out

        runs = {"numba (keytraj.hmm._scaled._forward_scaled)": numba_pass}
        for opt in ("-O2", "-O3"):
            f = _compile(tmp, opt)
            runs[f"C, gcc {opt}"] = lambda f=f: c_pass(f)
        reference = numba_pass()
        print(f"{len(seqs)} sequences, {cells // n} frames, N_s = {n}, Q = {q}; "
              f"best of {args.repeat}")
        print(f"{'kernel':<38}{'ns/cell':>9}{'  bit-identical to numba':>25}")
        for name, run in runs.items():
            best = np.inf
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                out = run()
                best = min(best, time.perf_counter() - t0)
            same = "-" if run is numba_pass else str(all(
                np.array_equal(a, b) and np.array_equal(c, d)
                for (a, c), (b, d) in zip(out, reference)))
            print(f"{name:<38}{best / cells * 1e9:>9.2f}{same:>25}")
        _gil_check(tmp)


if __name__ == "__main__":
    main()
