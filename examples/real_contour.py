"""The 8 real contour demonstrations (KU Leuven tool recordings) end to end.

Loads ``data_demo_{c,d,e,f}_{1,2}.dat``, learns a generalized trajectory of the tool
position with several settings, prints the numbers of ``docs/real-data.md`` and
writes its figure::

    python examples/real_contour.py [DATA_DIR] [--out docs/img/real_contour.png] [--all]

DATA_DIR defaults to ``$KEYTRAJ_CONTOUR_DATA`` or ``../shared/data/tool-demos/contour``
beside the repository.  The data is Vochten et al., KU Leuven (MIT licence); it is
read in place, never copied.  ``--all`` adds the native-rate and quaternion settings.
"""
from __future__ import annotations

import argparse
import os
import time
import warnings
from pathlib import Path

import numpy as np

import keytraj
from keytraj import KeytrajWarning, TrajectoryLearner
from keytraj.baselines.compare import compare_all, scale_dtw

NAMES = [f"data_demo_{g}_{i}.dat" for g in "cdef" for i in (1, 2)]
DEFAULT_DIR = Path(__file__).resolve().parents[2] / "shared" / "data" / "tool-demos" / "contour"

#: (label, orientation, columns kept, TrajectoryLearner parameters)
SETTINGS = [
    ("xyz, defaults (learn at 100 Hz, Q -> 19)", "rpy", ("x", "y", "z"), dict()),
    ("xyz, Q=256 forced (the paper's)", "rpy", ("x", "y", "z"), dict(min_frames_per_symbol=1)),
    ("xyz, Q=16", "rpy", ("x", "y", "z"), dict(n_symbols=16)),
]
MORE_SETTINGS = [
    ("xyz, learning at the native 417 Hz", "rpy", ("x", "y", "z"), dict(learning_rate=None)),
    ("xyz+quat, defaults", "quat", None, dict()),
    ("xyz+quat, learning at 417 Hz", "quat", None, dict(learning_rate=None)),
    ("xyz, 417 Hz, frames scaled to 100 Hz seconds", "rpy", ("x", "y", "z"),
     dict(learning_rate=None, delay=83, min_key_point_separation=83, smoothing_window=42)),
]


def load(folder, orientation, columns):
    """The 8 demonstrations; the gimbal-lock warnings of d and f are expected."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        demos = keytraj.load_demonstrations([Path(folder) / n for n in NAMES],
                                            orientation=orientation)
    if columns is None:
        return demos
    idx = [demos[0].columns.index(c) for c in columns]
    return [keytraj.Demonstration(d.time, d.data[:, idx], tuple(columns), d.source, d.units)
            for d in demos]


def measure(demos, params):
    """Fit (best of 3 after a warm-up fit) and return the model and its numbers."""
    warnings.simplefilter("ignore", KeytrajWarning)  # the Q adaptation, said in the table
    TrajectoryLearner(**params).fit(demos)  # warm-up: numba cache loading
    fit_s = np.inf
    for _ in range(3):  # best of 3: the machine may be shared
        t0 = time.perf_counter()
        model = TrajectoryLearner(**params).fit(demos)
        fit_s = min(fit_s, time.perf_counter() - t0)
    pos = [model.columns_.index(c) for c in ("x", "y", "z")]
    gen = model.trajectory_[:, pos]
    dist_mm = np.array([1000 * np.linalg.norm(scale_dtw(gen, X[:, pos]) - X[:, pos],
                                              axis=1).mean()
                        for X in model.demonstrations_])
    results = compare_all({"keytraj": model}, model)
    ranks = [int(np.sum(r.cumulative < r.cumulative[0])) + 1 for r in results]
    return model, dict(fit_s=fit_s, n_states=model.n_states_,
                       null=int(model.null_mask_[:, 1:-1].sum()),
                       n_interior=model.null_mask_[:, 1:-1].size, dist_mm=dist_mm,
                       ranks=ranks, cases=[r.label for r in results],
                       cumulative=[float(r.cumulative[0]) for r in results])


def dtw_mean_bound(model):
    """Per-demo distance of the DTW mean of the demonstrations (a central-path yardstick)."""
    X = [d[:, :3] for d in model.demonstrations_]
    best = None
    for ref in X:
        mean = np.mean([scale_dtw(Y, ref) for Y in X], axis=0)
        d = np.array([1000 * np.linalg.norm(scale_dtw(mean, Y) - Y, axis=1).mean() for Y in X])
        best = d if best is None or d.mean() < best.mean() else best
    pair = np.array([[1000 * np.linalg.norm(scale_dtw(A, B) - B, axis=1).mean() for A in X]
                     for B in X])
    return best, pair


def plot(models, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = dict(c="tab:red", d="tab:green", e="tab:orange", f="tab:purple")
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    first = next(iter(models.values()))
    for (ax, (i, j)) in zip(axes, [(0, 2), (0, 1)]):
        for m, X in enumerate(first.demonstrations_):
            g = NAMES[m].split("_")[2]
            ax.plot(X[:, i], X[:, j], color=colors[g], lw=0.8,
                    label=f"demos {g}_1, {g}_2" if m % 2 == 0 else None)
        for (label, model), style in zip(models.items(), [dict(color="k", lw=2.2),
                                                          dict(color="tab:blue", lw=1.6,
                                                               ls="--")]):
            ax.plot(model.trajectory_[:, i], model.trajectory_[:, j], label=label, **style)
        ax.set_xlabel(f"{first.columns_[i]} (m)")
        ax.set_ylabel(f"{first.columns_[j]} (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0].set_title("x-z (the contour plane); the tool moves from x=+0.16 to x=-0.34")
    axes[1].set_title("x-y (out of plane)")
    axes[0].legend(fontsize="small", loc="upper center", ncol=2)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data_dir", nargs="?",
                    default=os.environ.get("KEYTRAJ_CONTOUR_DATA", str(DEFAULT_DIR)))
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "docs" / "img"
                                         / "real_contour.png"))
    ap.add_argument("--all", action="store_true", help="also the native-rate and quat settings")
    args = ap.parse_args(argv)

    raw = keytraj.load_demonstration(Path(args.data_dir) / NAMES[0])
    steps_ms = np.diff(raw.time) * 1000
    print(f"{NAMES[0]}: {raw.n_samples} samples, time steps {steps_ms.min():.1f}-"
          f"{steps_ms.max():.1f} ms, columns {raw.columns}, units {raw.units}")
    models = {}
    print(f"\n{'setting':<46}{'fit s':>6}{'N_s':>5}{'null':>9}{'mean mm':>9}{'max mm':>8}"
          "  eq.(8) rank of keytraj among 9 (linear, dtw X2, X5, X6)")
    for label, orientation, columns, params in SETTINGS + (MORE_SETTINGS if args.all else []):
        model, r = measure(load(args.data_dir, orientation, columns), params)
        if orientation == "rpy" and len(models) < 2:
            models[label] = model
        print(f"{label:<46}{r['fit_s']:>6.2f}{r['n_states']:>5}"
              f"{r['null']:>5}/{r['n_interior']:<3}{r['dist_mm'].mean():>9.1f}"
              f"{r['dist_mm'].max():>8.1f}  {r['ranks']}")
        print(f"{'':<8}per-demo DTW distance (mm) c1..f2: {np.round(r['dist_mm']).astype(int)}"
              f"; cumulative eq. (8) {np.round(r['cumulative'], 1).tolist()} ({r['cases']})")
    best, pair = dtw_mean_bound(next(iter(models.values())))
    off = pair[~np.eye(len(pair), dtype=bool)]
    print(f"\nyardstick, DTW mean of the 8 demos: mean {best.mean():.1f} mm, "
          f"max {best.max():.1f} mm; demo-to-demo: mean {off.mean():.1f} mm, "
          f"max {off.max():.1f} mm, within a letter "
          f"{[round(float(pair[2 * k, 2 * k + 1]), 1) for k in range(4)]} mm")
    print(f"figure: {plot(models, args.out)}")


if __name__ == "__main__":
    main()
