"""Fitted models with task frames, shared by the adaptation tests (fitted once)."""
import warnings

import numpy as np
import pytest


def _fit(demos, times, columns, frames=None):
    from keytraj import KeytrajWarning, TrajectoryLearner

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)     # Q reduced for short sets
        return TrajectoryLearner().fit(demos, times=times, columns=columns, frames=frames)


@pytest.fixture(scope="session")
def seam():
    from keytraj.datasets import seam_task

    return seam_task(5, random_state=0)


@pytest.fixture(scope="session")
def seam_model(seam):
    return _fit(seam.demonstrations, seam.times, seam.columns, frames=seam.frames)


@pytest.fixture(scope="session")
def rigid_set():
    """Four demonstrations of one curve in a part frame, the part moved rigidly each time.

    In the part frame every demonstration is the same closed-form curve
    ``p(s) = (60 + 120 s, 40 sin(2 pi s), 10 + 20 s)``, the tool turned about the
    path's tangent; the part is shifted by up to 40 mm and turned by up to 15 deg
    about z. No noise: the adapted result is known in closed form.
    """
    from keytraj.adaptation import frames as fr

    rate, T = 100.0, 6.0
    t = np.arange(int(T * rate) + 1) / rate
    s = 0.5 - 0.5 * np.cos(np.pi * t / T)
    p = np.column_stack([60 + 120 * s, 40 * np.sin(2 * np.pi * s), 10 + 20 * s])
    R_tool = fr.rpy_to_matrix(np.column_stack([np.pi - 0.3 * s, 0.2 * np.sin(np.pi * s),
                                               0.5 * s]))
    poses = [fr.pose_matrix(np.array(o), fr.rpy_to_matrix(np.deg2rad([0, 0, a])))
             for o, a in (((0, 0, 0), 0), ((40, -20, 5), 15), ((-30, 35, 0), -12),
                          ((25, 30, -5), 8))]
    demos = []
    for A in poses:
        pw = p @ A[:3, :3].T + A[:3, 3]
        Rw = A[:3, :3] @ R_tool
        demos.append(np.column_stack([pw, fr.matrix_to_rpy(Rw)]))
    return {"t": t, "p": p, "R": R_tool, "poses": np.stack(poses), "demos": demos,
            "columns": ("x", "y", "z", "roll", "pitch", "yaw")}


@pytest.fixture(scope="session")
def rigid_model(rigid_set):
    r = rigid_set
    return _fit(r["demos"], [r["t"]] * 4, r["columns"], frames={"part": r["poses"]})
