"""Figures of the quality benchmark (docs/quality.md): fill, pick-and-place, LASA.

    python benchmarks/quality_figures.py [--candidates default,dba] [--seed 0]
                                         [--out docs/img/quality]

Writes, for the candidates named (``benchmarks/quality.py``'s ``CANDIDATES``):

* ``fill_seed{S}.png``: the synthetic serpentine fill task seen from above, the
  demonstrations in grey, each candidate in its colour, the true waypoints as
  crosses;
* ``pick_place_seed{S}.png``: the pick-and-place task from the side (x, z) with the
  obstacle, and each candidate's speed over time (log scale) with the stops it
  makes and the demonstrations' holds;
* ``lasa_{candidate}.png``: a grid of LASA's 26 shapes, demonstrations in grey, the
  candidate's trajectory in colour.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import quality  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
COLOURS = ("tab:red", "tab:blue", "tab:green", "tab:purple", "tab:orange", "tab:brown",
           "tab:pink")


def _save(fig, path):
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
    print(f"wrote {path}")


def fill_figure(candidates, seed, out):
    """The fill task from above: demonstrations grey, candidates coloured."""
    case = quality.load_cases(families=["fill"], seeds=[seed])[0]
    fig, axes = plt.subplots(1, len(candidates), figsize=(5.2 * len(candidates), 4.6),
                             squeeze=False)
    for ax, name, colour in zip(axes[0], candidates, COLOURS):
        for d in case.demos:
            ax.plot(d[:, 0], d[:, 1], color="0.7", lw=0.6)
        row = quality.evaluate_all({name: quality.CANDIDATES[name]}, case)[0]
        if "error" not in row:
            traj, _ = case.cache["fitted"][name]
            ax.plot(traj[:, 0], traj[:, 1], color=colour, lw=1.2, label=name)
        wp = case.truth["waypoints"]
        ax.plot(wp[:, 0], wp[:, 1], "k+", ms=7, mew=1.2)
        if "error" in row:
            title = f"{name}: failed"
        else:
            title = (f"{name}: waypoints {row['waypoint_median']:.1f} / "
                     f"{row['waypoint_max']:.1f} mm\neq. (8) / best demo: lin "
                     f"{row['ratio_linear']:.2f}, dtw {row['ratio_dtw']:.2f}")
        ax.set_title(title, fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_xlim(-60, 560)
        ax.set_ylim(-40, 390)
    fig.suptitle(f"serpentine fill, seed {seed}: 12 demonstrations (grey), waypoints (+)",
                 fontsize=10)
    fig.tight_layout()
    _save(fig, out / f"fill_seed{seed}.png")


def pick_place_figure(candidates, seed, out):
    """The pick-and-place from the side, and each candidate's speed over time."""
    case = quality.load_cases(families=["pick_place"], seeds=[seed])[0]
    rows = quality.evaluate_all({n: quality.CANDIDATES[n] for n in candidates}, case)
    fig, (side, speed) = plt.subplots(2, 1, figsize=(10, 8.5))
    for d in case.demos:
        side.plot(d[:, 0], d[:, 2], color="0.7", lw=0.6)
    lo, hi = case.truth["obstacle"]
    side.add_patch(plt.Rectangle((lo[0], lo[2]), hi[0] - lo[0], hi[2] - lo[2],
                                 color="0.85", zorder=0))
    for row, colour in zip(rows, COLOURS):
        name = row["candidate"]
        if "error" in row:
            continue
        traj, t = case.cache["fitted"][name]
        side.plot(traj[:, 0], traj[:, 2], color=colour, lw=1.2,
                  label=f"{name}: {row['contact_depth'][0]:.1f} / "
                        f"{row['contact_depth'][1]:.1f} mm below the contacts")
        v = np.linalg.norm(np.gradient(traj[:, :3], t, axis=0), axis=1)
        stops = ", ".join(f"{s:.2f}" for s in row["rest_stops"])
        speed.semilogy(t, np.maximum(v, 1e-2), color=colour, lw=1.0,
                       label=f"{name}: stops {stops} s")
    speed.axhline(quality.STOP_SPEED, color="k", lw=0.6, ls=":")
    holds = ", ".join(f"{r.median_duration:.2f}" for r in case.truth["rests"])
    speed.set_title(f"speed (mm/s); a stop is below {quality.STOP_SPEED:g} mm/s (dotted); "
                    f"the demonstrations' median holds: {holds} s", fontsize=9)
    speed.set_xlabel("time (s)")
    speed.legend(fontsize=8)
    side.set_aspect("equal")
    side.set_xlabel("x (mm)")
    side.set_ylabel("z (mm)")
    side.legend(fontsize=8, loc="upper left")
    side.set_title(f"pick-and-place, seed {seed}: 12 demonstrations (grey), the obstacle "
                   "(shaded)", fontsize=10)
    fig.tight_layout()
    _save(fig, out / f"pick_place_seed{seed}.png")


def lasa_figure(candidate, out, colour="tab:red"):
    """The 26 LASA shapes in a grid: demonstrations grey, the candidate coloured."""
    cases = quality.load_cases(families=["lasa"])
    cols = 7
    rows = int(np.ceil(len(cases) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(2.2 * cols, 2.2 * rows))
    for ax in axes.ravel():
        ax.set_axis_off()
    for ax, case in zip(axes.ravel(), cases):
        for d in case.demos:
            ax.plot(d[:, 0], d[:, 1], color="0.7", lw=0.7)
        row = quality.evaluate_all({candidate: quality.CANDIDATES[candidate]}, case)[0]
        if "error" not in row:
            traj, _ = case.cache["fitted"][candidate]
            ax.plot(traj[:, 0], traj[:, 1], color=colour, lw=1.1)
            label = f"{row['ratio_linear']:.2f} / {row['ratio_dtw']:.2f}"
        else:
            label = "failed"
        ax.set_title(f"{case.name.split('/')[1]}\n{label}", fontsize=7)
        ax.set_aspect("equal", adjustable="datalim")
    fig.suptitle(f"LASA, {candidate} (colour) over the demonstrations (grey); eq. (8) / "
                 "best demonstration, linear / DTW", fontsize=9)
    fig.tight_layout()
    _save(fig, out / f"lasa_{candidate}.png")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--candidates", default="default,dba",
                    help="comma-separated, among " + ",".join(quality.CANDIDATES))
    ap.add_argument("--seed", type=int, default=0, help="seed of the fill task")
    ap.add_argument("--out", default=str(ROOT / "docs" / "img" / "quality"))
    ap.add_argument("--no-lasa", action="store_true",
                    help="only the fill and pick-and-place figures")
    args = ap.parse_args(argv)
    names = [c.strip() for c in args.candidates.split(",") if c.strip()]
    unknown = [c for c in names if c not in quality.CANDIDATES]
    if unknown:
        ap.error(f"--candidates should be among {','.join(quality.CANDIDATES)}, got {unknown}")
    out = Path(args.out)
    fill_figure(names, args.seed, out)
    pick_place_figure(names, args.seed, out)
    if not args.no_lasa:
        for name, colour in zip(names, COLOURS):
            lasa_figure(name, out, colour)


if __name__ == "__main__":
    main()
