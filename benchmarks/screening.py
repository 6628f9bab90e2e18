"""Screening benchmark: detection and false-alarm rates per kind of bad demonstration.

For every kind of :data:`keytraj.datasets.FAULT_KINDS` at every severity, and
for the fault-free families ("clean", "tempo": subjects 2x faster than the
others), ``--seeds`` sets of 16 painting demonstrations (4 subjects x 4) are
drawn with :func:`keytraj.datasets.faulty_panel` and screened per
demonstration with :func:`keytraj.screening.screen` (default rule).

Reported per kind and severity:

The extra row "paper" is the built-in jerky demonstrator of painting_panel
(subject 4 of 4, jerky all the time, like the paper's discarded subject).

* ``caught``: the fraction of seeds where every bad demonstration is flagged
  (for "glitch": its spikes are found; a glitch is repaired, not dropped) with a
  reason of the right kind;
* ``false/16``: flagged good demonstrations per 16 good ones, averaged over seeds;
* ``clean sets``: the fraction of seeds where no good demonstration is flagged.

Targets: caught >= 95 % at "moderate"; false/16 <= 1; clean sets >= 90 % for
"clean".  Run:  python benchmarks/screening.py [--seeds 50] [--jobs 2] [--all-severities]

Default: natural durations (the paper's 37-79 s) recorded at 100 Hz, moderate severity
only (about 5 minutes with 2 jobs on an idle 2-core machine); --all-severities adds mild
and severe.  The sets are screened as ``keytraj screen`` and ``learn --drop-outliers``
screen them: resampled at the learner's learning rate (100 Hz, ``--learning-rate``)
with its 10-sample smoothing window, whatever the recording rate (``--rate``);
``--learning-rate 0`` screens at the recording rate instead, with the window scaled to
the same 0.1 s.
"""
from __future__ import annotations

import argparse
import multiprocessing
import sys
import time
import warnings

import numpy as np

from keytraj.datasets import FAULT_FREE_KINDS, FAULT_KINDS, SEVERITIES, faulty_panel, painting_panel
from keytraj.screening import screen

#: The words a reason must contain for each kind to count as caught for the right reason.
EXPECTED = {
    "jerks": ("jerk",),
    "glitch": ("tracking glitch",),
    "swap": ("jumps", "tracking glitch"),
    "stopped": ("path length", "ends"),
    "mirrored": ("DTW", "starts", "ends"),
    "reversed": ("DTW", "starts", "ends"),
    "pause": ("still",),
    "scale": ("path length", "DTW", "starts", "ends"),
    "offset": ("DTW", "starts", "ends"),
    "paper": ("median jerk", "roughness", "jerk p99"),
}

#: Extra family: the paper's jerky demonstrator (painting_panel's jerky_subjects),
#: jerky all the time rather than intermittently.
EXTRA_KINDS = ("paper",)


def run_one(kind, severity, seed, duration_scale, rate, learning_rate=100.0):
    """Screen one set; return (every bad demo flagged for the right reason, good flagged, good)."""
    if kind == "paper":
        s = painting_panel(n_subjects=4, jerky_subjects=(4,), duration_scale=duration_scale,
                           rate=rate, random_state=seed)
        bad_idx = tuple(int(i) for i in np.flatnonzero(s.subjects == 4))
    else:
        fs = faulty_panel(kind, severity, duration_scale=duration_scale, rate=rate,
                          random_state=seed)
        s, bad_idx = fs.set, fs.bad
    screened_at = learning_rate or rate
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # the learner's 10-sample window at 100 Hz, the same 0.1 s at other rates
        res = screen(s.demonstrations, times=s.times, columns=s.columns,
                     learning_rate=learning_rate or None,
                     smoothing_window=max(1, round(10 * screened_at / 100.0)))
    flagged = {i for i, src in enumerate(res.sources) if src in res.reasons}
    bad = set(bad_idx)
    ok = True
    for i in bad:
        why = " ".join(res.reasons.get(res.sources[i], []))
        if not why or not any(w in why for w in EXPECTED[kind]):
            ok = False
    false = len(flagged - bad)
    return ok, false, len(res.sources) - len(bad)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--duration-scale", type=float, default=1.0)
    ap.add_argument("--rate", type=float, default=100.0, help="recording rate (Hz)")
    ap.add_argument("--learning-rate", type=float, default=100.0,
                    help="rate screened at, the learner's (Hz); 0: the recording rate")
    ap.add_argument("--all-severities", action="store_true",
                    help="mild and severe too (three times as long)")
    ap.add_argument("--kinds", default=",".join(FAULT_KINDS + EXTRA_KINDS + FAULT_FREE_KINDS))
    ap.add_argument("--jobs", type=int, default=1, help="worker processes")
    args = ap.parse_args(argv)
    kinds = args.kinds.split(",")
    at = f"{args.learning_rate:g} Hz" if args.learning_rate else "the recording rate"
    print(f"{args.seeds} seeds per row, 16 demonstrations (4 subjects x 4), duration scale "
          f"{args.duration_scale}, {args.rate:g} Hz; screened per demonstration at {at}")
    print(f"{'kind':<10}{'severity':<10}{'caught':>8}{'false/16':>10}{'clean sets':>12}"
          f"{'s/set':>8}")
    worst = {"caught": 1.0, "false": 0.0, "clean": 1.0}
    for kind in kinds:
        sevs = ("moderate",) if (kind in FAULT_FREE_KINDS + EXTRA_KINDS + ("mirrored", "reversed")
                                 or not args.all_severities) else SEVERITIES
        for sev in sevs:
            t0 = time.perf_counter()
            caught, false, clean = 0, 0.0, 0
            jobs = [(kind, sev, seed, args.duration_scale, args.rate, args.learning_rate)
                    for seed in range(args.seeds)]
            if args.jobs > 1:
                with multiprocessing.Pool(args.jobs) as pool:
                    outcomes = pool.starmap(run_one, jobs)
            else:
                outcomes = [run_one(*j) for j in jobs]
            for ok, f, n_good in outcomes:
                caught += ok
                false += 16.0 * f / n_good
                clean += f == 0
            dt = (time.perf_counter() - t0) / args.seeds
            c = caught / args.seeds if kind not in FAULT_FREE_KINDS else float("nan")
            fa = false / args.seeds
            cl = clean / args.seeds
            shown = "-" if kind in FAULT_FREE_KINDS + EXTRA_KINDS else sev
            cs = "-" if np.isnan(c) else f"{c:.0%}"
            print(f"{kind:<10}{shown:<10}{cs:>8}{fa:>10.2f}{cl:>12.0%}{dt:>8.2f}")
            sys.stdout.flush()
            if sev == "moderate" and kind in FAULT_KINDS:
                worst["caught"] = min(worst["caught"], c)
            worst["false"] = max(worst["false"], fa)
            if kind == "clean":
                worst["clean"] = cl
    print(f"worst: caught at moderate {worst['caught']:.0%} (target >= 95 %), false alarms "
          f"{worst['false']:.2f} per 16 good (target <= 1), clean sets without a flag "
          f"{worst['clean']:.0%} (target >= 90 %)")


if __name__ == "__main__":
    main()
