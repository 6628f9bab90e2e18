"""Benchmark keytraj.hmm against hmmlearn's dense CategoricalHMM.

Paper scale: N_s = 80 states, Q = 256 symbols, 12 sequences x 5500 frames, drawn from a
random Bakis model.  hmmlearn runs a few EM iterations only; times are per iteration.

    python benchmarks/bench_hmm.py [--frames 5500] [--sequences 12] [--hmmlearn-iter 3]
    python benchmarks/bench_hmm.py --pipeline      # the pipeline's own sequences

``--pipeline`` fits on the painting-panel demonstrations after the pipeline's
preprocessing, clustering and Bakis initialisation, where the scaled recursions lose
precision for some sequences in the first iterations (the extended-range fallback):
it reports the fit time, n_iter_, the sequences redone by the fallback per iteration
and the largest relative error of score_samples against the dense log-space reference.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from keytraj import hmm
from keytraj.hmm import _drivers, _extended, _params, _reference


def sample_bakis(n_states, n_symbols, n_seq, n_frames, rng):
    """Random Bakis model and sequences sampled from it."""
    tau = rng.integers(n_frames // n_states // 2, 2 * n_frames // n_states, size=n_states)
    counts = np.zeros((n_states, n_symbols))
    for i in range(n_states):          # each state favours a few symbols
        counts[i, rng.choice(n_symbols, size=8, replace=False)] = rng.integers(1, 20, size=8)
    startprob, transmat, emissionprob = hmm.bakis_init_from_durations(
        tau, counts, emission_pseudocount=0.05)
    cum_a = np.cumsum(transmat, axis=1)
    cum_b = np.cumsum(emissionprob, axis=1)
    seqs = []
    for _ in range(n_seq):
        u = rng.random((n_frames, 2))
        s = 0
        out = np.empty(n_frames, dtype=np.int64)
        for t in range(n_frames):
            if t:
                s = min(int(np.searchsorted(cum_a[s], u[t, 0], side="right")), n_states - 1)
            out[t] = min(int(np.searchsorted(cum_b[s], u[t, 1], side="right")), n_symbols - 1)
        seqs.append(out)
    return (startprob, transmat, emissionprob), seqs


def timed(fn, repeat=3):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def bench_pipeline():
    """Fit on the pipeline's real sequences (see the module docstring)."""
    from keytraj import TrajectoryLearner
    from keytraj.preprocessing import as_demonstration_arrays
    from keytraj.datasets import painting_panel

    s = painting_panel(random_state=0)
    m = TrajectoryLearner()
    m._validate_params()
    m.adaptations_ = []
    m.timings_ = {}
    raw = as_demonstration_arrays(s.demonstrations, times=s.times, columns=s.columns)
    m._preprocess(raw)
    m._cluster()
    sp, a, b = m._select_delta()
    seqs = m.observations_
    print(f"pipeline: N_s={m.n_states_} Q={m.n_symbols_} M={len(seqs)} sequences of "
          f"{min(map(len, seqs))}-{max(map(len, seqs))} frames")
    init = dict(startprob=sp, transmat=a, emissionprob=b)
    hmm.BakisHMM(m.n_states_, m.n_symbols_, n_iter=2).fit(seqs, **init)   # compile
    t_fit, h = timed(lambda: hmm.BakisHMM(m.n_states_, m.n_symbols_).fit(seqs, **init))
    t_score, ll = timed(lambda: h.score_samples(seqs))
    ref = np.array([_reference._reference_forward_log(h.startprob_, h.transmat_, h.emissionprob_,
                                               q)[1] for q in seqs])
    _, ll0_used = _drivers._forward_many(*_params._check_params(sp, a, b),
                                    *_params._check_sequences(seqs, m.n_symbols_)[1:])
    print(f"fit {t_fit:.3f} s, n_iter_={h.n_iter_}, converged_={h.converged_}")
    print(f"sequences redone by the fallback per EM iteration: {h.n_fallback_history_}")
    print(f"  (at the initial model: {np.flatnonzero(ll0_used).tolist()})")
    print(f"score_samples {t_score:.4f} s, max relative error vs dense log reference "
          f"{np.max(np.abs(ll - ref) / np.abs(ref)):.2e}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=80)
    ap.add_argument("--symbols", type=int, default=256)
    ap.add_argument("--sequences", type=int, default=12)
    ap.add_argument("--frames", type=int, default=5500)
    ap.add_argument("--iter", type=int, default=10, help="keytraj EM iterations")
    ap.add_argument("--hmmlearn-iter", type=int, default=3)
    ap.add_argument("--pipeline", action="store_true",
                    help="benchmark on the pipeline's sequences instead")
    args = ap.parse_args()
    if args.pipeline:
        bench_pipeline()
        return
    import numba
    from hmmlearn.hmm import CategoricalHMM

    rng = np.random.default_rng(0)
    (pi, a, b), seqs = sample_bakis(args.states, args.symbols, args.sequences, args.frames, rng)
    init = dict(startprob=pi, transmat=a, emissionprob=b)
    n_frames = sum(len(s) for s in seqs)
    print(f"N_s={args.states} Q={args.symbols} M={args.sequences} x {args.frames} frames "
          f"({n_frames} total), numba threads={numba.get_num_threads()}")

    # warm-up: compile every kernel
    hmm.BakisHMM(args.states, args.symbols, n_iter=2, tol=0.0).fit(seqs[:1], **init)
    model = hmm.BakisHMM(args.states, args.symbols, n_iter=2, tol=0.0).fit(seqs, **init)
    model.score_samples(seqs)
    model.decode(seqs[:1])

    _, concat, offsets = _params._check_sequences(seqs, args.symbols)
    s, band, e = _params._check_params(pi, a, b)
    t_serial, _ = timed(lambda: _drivers._accumulate_many(s, band, e, concat, offsets))
    t_par, _ = timed(lambda: _drivers._threaded(_drivers._accumulate_many, s, band, e, concat,
                                                offsets))
    forward_par = _drivers._forward_many_parallel
    forward_par(s, band, e, concat, offsets)
    t_fs, (_, used_fwd) = timed(lambda: _drivers._forward_many(s, band, e, concat, offsets))
    t_fp, _ = timed(lambda: forward_par(s, band, e, concat, offsets))
    # the extended-range fallback kernels, run on every sequence, for comparison
    seqs64 = [concat[offsets[m]:offsets[m + 1]] for m in range(len(seqs))]
    _extended._forward_ext(s, band, e, seqs64[0][:10])
    t_flog, _ = timed(lambda: [_extended._forward_ext(s, band, e, q) for q in seqs64])

    def e_step_ext():
        n, q = e.shape
        for seq in seqs64:
            _extended._accumulate_one_ext(s, band, e, seq, np.zeros(n), np.zeros((n, 3)),
                                    np.zeros((n, q)))

    e_step_ext()
    t_elog, _ = timed(e_step_ext)

    t_fit, model = timed(lambda: hmm.BakisHMM(args.states, args.symbols, n_iter=args.iter,
                                              tol=0.0).fit(seqs, **init), repeat=1)
    t_score, ours_ll = timed(lambda: model.score(seqs))
    t_decode, _ = timed(lambda: model.decode(seqs))

    X = np.concatenate(seqs)[:, None]
    lengths = [len(s_) for s_ in seqs]

    def make_ref(n_iter):
        ref = CategoricalHMM(n_components=args.states, n_features=args.symbols,
                             n_iter=n_iter, tol=-np.inf, init_params="", params="ste")
        ref.startprob_, ref.transmat_, ref.emissionprob_ = pi, a, b
        return ref

    t_ref_fit, ref = timed(lambda: make_ref(args.hmmlearn_iter).fit(X, lengths), repeat=1)
    t_ref_score, _ = timed(lambda: ref.score(X, lengths), repeat=1)
    t_ref_decode, _ = timed(lambda: ref.decode(X, lengths), repeat=1)

    per_ours = t_fit / args.iter
    per_ref = t_ref_fit / args.hmmlearn_iter
    rows = [
        ("fit, per EM iteration", per_ours, per_ref),
        ("score (forward, all seqs)", t_score, t_ref_score),
        ("decode (Viterbi, all seqs)", t_decode, t_ref_decode),
    ]
    print(f"\n{'operation':<30}{'keytraj [s]':>13}{'hmmlearn [s]':>14}{'ratio':>9}")
    for name, ours, theirs in rows:
        print(f"{name:<30}{ours:>13.4f}{theirs:>14.4f}{theirs / ours:>8.1f}x")
    print(f"\nE-step counts, serial driver : {t_serial:.4f} s")
    print(f"E-step counts, threaded driver : {t_par:.4f} s  ({t_serial / t_par:.2f}x)")
    print(f"forward only, serial driver  : {t_fs:.4f} s")
    print(f"forward only, threaded driver  : {t_fp:.4f} s  ({t_fs / t_fp:.2f}x)")
    print(f"extended-range fallback, all seqs : E-step {t_elog:.4f} s, "
          f"forward {t_flog:.4f} s")
    print(f"sequences redone by the fallback: fit {model.n_fallback_history_}, "
          f"score {int(used_fwd.sum())}")
    ll_ours = float(_drivers._forward_many(s, band, e, concat, offsets)[0].sum())
    print(f"\nlog-likelihood at init: keytraj {ll_ours:.3f}  "
          f"hmmlearn {make_ref(1).score(X, lengths):.3f}")


if __name__ == "__main__":
    main()
