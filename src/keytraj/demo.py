"""``keytraj demo``: the paper's two experiments on the built-in synthetic data."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

__all__ = ["run_demo", "corner_errors"]


def corner_errors(trajectory, corners):
    """Distance (same units as the data) from each nominal corner to the trajectory.

    Parameters
    ----------
    trajectory : ndarray (L, >=3)
        Positions in the first three columns.
    corners : ndarray (K, 3)

    Returns
    -------
    ndarray (K,)
    """
    pos = np.asarray(trajectory)[:, :3]
    d = np.linalg.norm(pos[None, :, :] - np.asarray(corners)[:, None, :], axis=2)
    return d.min(axis=1)


#: GMM components of the GMM/GMR baseline per experiment: the paper's 40 and 75
#: (Section VI, found there "by trial and error").
GMR_COMPONENTS = {"panel": 40, "nonplanar": 75}


def run_demo(out, *, seed=0, duration_scale=1.0, echo=print, with_gmr=True, plot_dir=None,
             preset="keytraj"):
    """Generate both synthetic experiments, learn and compare each, write CSVs.

    For each experiment: the demonstrations as CSV files, keytraj's generalized
    trajectory (Gen1), the Fig. 15 table of cumulative eq. (8) differences for Gen1,
    Gen2 (Calinon), Gen3 (Asfour), GMM/GMR and every demonstration, and the CPU
    times of Tables II and III.

    Parameters
    ----------
    out : path
        Folder; gets ``<set>/`` with one CSV per demonstration and
        ``<set>_generalized.csv``.
    seed : int
    duration_scale : float
        1.0 for the paper's lengths; smaller is faster.
    echo : callable
        Where the summary lines go.
    with_gmr : bool
        Include the GMM/GMR baseline (the slowest part: tens of seconds).
    plot_dir : path, optional
        Also write the paper's figures, one sub-folder per experiment.
    preset : {"keytraj", "paper"}
        The learner's preset (:class:`~keytraj.learner.TrajectoryLearner`); ``"paper"``
        is the paper's pipeline, as docs/experiments.md reproduces it.

    Returns
    -------
    dict
        ``{name: fitted TrajectoryLearner}``.
    """
    from ._runtime.timings import format_timings
    from .run import output_metadata
    from .io import load_demonstrations, write_trajectory
    from .baselines.methods import format_comparison, run_comparison
    from .datasets import nonplanar_panel, painting_panel, save_csv_set

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sets = {
        # the paper's experiment 1: four subjects, the fourth much jerkier (Section V-A,
        # Fig. 5), screened out before learning from the remaining 12 demonstrations
        "panel": painting_panel(n_subjects=4, jerky_subjects=(4,), random_state=seed,
                                duration_scale=duration_scale),
        "nonplanar": nonplanar_panel(random_state=seed, duration_scale=duration_scale),
    }
    methods = ["keytraj", "calinon", "asfour"] + (["gmr"] if with_gmr else [])
    models = {}
    from ._runtime.progress import track

    for name, s in track(sets.items(), desc="keytraj demo", total=len(sets),
                         unit="experiment"):
        folder = out / name
        folder.mkdir(exist_ok=True)
        files = save_csv_set(s, folder, name)
        demos = load_demonstrations([str(f) for f in files])
        echo(f"== {name}: {len(files)} synthetic demonstrations in {folder}")
        groups = [f"subject {k}" for k in s.subjects]
        screening = None
        if len(set(groups)) >= 3:
            from .screening import screen

            screening = screen(demos, groups=groups)
            flagged = ", ".join(screening.flagged) or "none"
            echo(f"screening (Section V-A, by subject): inconsistent demonstrators: {flagged}")
            kept = screening.kept()
            if len(kept) < len(demos):
                echo(f"learning from the other {len(kept)} demonstrations")
            demos = [demos[i] for i in kept]
        t0 = time.perf_counter()
        report = run_comparison(demos, methods, gmr_components=GMR_COMPONENTS[name],
                                random_state=seed, params={"preset": preset})
        elapsed = time.perf_counter() - t0
        model = report["model"]
        target = out / f"{name}_generalized.csv"
        write_trajectory(target, model.time_, model.trajectory_, model.columns_,
                         metadata=output_metadata(method="keytraj",
                                                  params=model.get_params(),
                                                  sources=[d.source for d in demos],
                                                  units="mm", seed=seed))
        echo(model.summary())
        if name == "panel":
            errs = corner_errors(model.trajectory_, s.corners)
            echo("corner errors (mm): " + ", ".join(f"{e:.1f}" for e in errs))
        echo(f"wrote {target}")
        echo("")
        echo(format_comparison(report))
        echo("")
        for label, t in report["timings"].items():
            echo(f"CPU times, {label}:")
            echo(format_timings(t))
        echo(f"(learning and comparing took {elapsed:.1f} s)")
        echo("")
        if plot_dir is not None:
            from .report.plotting import plot_all, plot_comparison

            plot_all(model, Path(plot_dir) / name, screening=screening)
            plot_comparison(report["results"], Path(plot_dir) / name)
        models[name] = model
    return models
