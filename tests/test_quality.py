"""End-to-end quality on a task whose truth is known: a small serpentine fill (issue 7).

The strokes of a fill look alike, so grouping key points by HMM state index (the
paper's Section III-B, ``preset="paper"``) can pair one subject's stroke end with
another subject's neighbouring one; the default groups them through the DTW
alignment.  The truth is the waypoints every demonstration passes (corners and
stroke ends) and the phase window in which each demonstration reaches them.
"""
import warnings

import numpy as np
import pytest

from keytraj import TrajectoryLearner
from keytraj.baselines.compare import compare_all
from keytraj.datasets import serpentine_fill

SPACING = 40.0


@pytest.fixture(scope="module")
def fill():
    # 6 demonstrations by 3 subjects (1900-4200 frames), strokes 40 mm apart
    return serpentine_fill(spacing=SPACING, speeds=(170.0, 240.0, 340.0), demos_per_subject=2,
                           random_state=1)


def _fit(fill, **params):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return TrajectoryLearner(**params).fit(fill.demonstrations, times=fill.times,
                                              columns=fill.columns)


@pytest.fixture(scope="module")
def default_fit(fill):
    return _fit(fill)


@pytest.fixture(scope="module")
def paper_fit(fill):
    return _fit(fill, preset="paper")


def waypoint_errors(model, fill):
    """Distance (mm) from each true waypoint to the trajectory, within its phase window."""
    phases = np.array([wt / t[-1] for wt, t in zip(fill.waypoint_times, fill.times)])
    lo, hi = phases.min(axis=0) - 0.05, phases.max(axis=0) + 0.05
    tau = model.time_ / model.time_[-1]
    traj = model.trajectory_[:, :3]
    return np.array([np.linalg.norm(traj[(tau >= a) & (tau <= b)] - w, axis=1).min()
                     for w, a, b in zip(fill.waypoints, lo, hi)])


def interior_spread(model):
    """Largest distance of a cluster member from its cluster's median, for clusters on
    the panel (the approach and departure are loose by design)."""
    P = model.key_points_[:, :, :3]
    med = np.nanmedian(P, axis=0)
    spread = np.nanmax(np.linalg.norm(P - med, axis=2), axis=0)
    inside = (med[:, 2] < 40.0) & (med[:, 0] > -5.0) & (med[:, 0] < 505.0)
    return spread[inside]


def test_default_passes_every_stroke_end(default_fit, fill):
    err = waypoint_errors(default_fit, fill)
    assert err.size == fill.waypoints.shape[0] == 19
    # issue 7's targets: median <= 2 mm, max <= 8 mm (measured: 0.95 and 4.3 mm)
    assert np.median(err) <= 2.0
    assert err.max() <= 8.0


def test_default_beats_every_demonstration_by_eq8(default_fit, fill):
    results = compare_all({"keytraj": default_fit.trajectory_[:, :3]},
                          [d[:, :3] for d in fill.demonstrations])
    for r in results:  # linear scaling, then DTW onto each of three references
        best_demo = r.cumulative[1:].min()
        assert r.cumulative[0] < 0.97 * best_demo, r.format_table()


def test_default_clusters_never_mix_strokes(default_fit, paper_fit):
    # a member 3/4 of a stroke spacing from its cluster's median comes from another stroke
    far = 0.75 * SPACING
    mine = interior_spread(default_fit)
    assert np.mean(mine > far) <= 0.02, np.sort(mine)[-5:]
    # the failure the default fixes: grouped by state index, strokes mix
    theirs = interior_spread(paper_fit)
    assert np.mean(theirs > far) >= 0.1, np.sort(theirs)[-5:]


def test_key_point_times_never_run_backwards(default_fit):
    t = default_fit.aligned_key_times_
    assert np.all(np.diff(t[0]) >= 0)
    # one time per cluster: every member of a cluster is placed at the same time
    np.testing.assert_array_equal(t, np.broadcast_to(t[0], t.shape))


def test_turns_become_key_points(default_fit, fill):
    # every corner and stroke end has a cluster whose centre lies within 5 mm of it
    centres = default_fit.cluster_centers_[:, :3]
    d = np.linalg.norm(centres[:, None] - fill.waypoints[None], axis=2).min(axis=0)
    assert d.max() < 5.0, d.round(1)
