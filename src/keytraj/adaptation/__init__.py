"""Adapting a learned task to a new scene: task frames, exact constraints, a tube.

Notation (added to the paper's, see :mod:`keytraj`)
---------------------------------------------------
F, f
    Task frames (``frame_names_``): ``"start"`` and ``"goal"`` (the first and last
    key points' positions) and the frames given at learning (a part, a fixture...).
A_{m,f} = [[R, t], [0, 1]]
    The pose of frame f in demonstration m (4x4; ``frame_poses_``).
mu_{f,j}, S_{f,j}
    Mean and covariance of key-point cluster j expressed in frame f.
Rbar_{f,j}, G_{f,j}
    Its mean orientation in frame f (Karcher mean on SO(3)) and the covariance of
    the body tangent vectors around it.
r_{j,f}
    The relevance of frame f at cluster j (``frame_relevance_``, (K, F)).
Sigma(t)
    The tube: the covariance along the trajectory (``covariance_``, ``std_``).

Modules
-------
:mod:`.frames`
    SO(3)/SE(3) on arrays and ``frames.csv``.
:mod:`.tube`
    The tube from the key-point clusters.
:mod:`.model`
    Per-frame statistics, relevance and the product of Gaussians.
:mod:`.deform`
    The exactly constrained, variability-weighted deformation.
:mod:`.adapt`
    :meth:`TrajectoryLearner.adapt <keytraj.learner.TrajectoryLearner.adapt>`.

The task families with ground truth are in :mod:`keytraj.datasets.frames`.
"""
from .adapt import FAR_OUTSIDE, adapt_model
from .frames import parse_pose, read_task_frames
from .model import FRAME_ATTRIBUTES, fit_frame_model, fit_tube_and_frames

__all__ = ["fit_frame_model", "fit_tube_and_frames", "adapt_model", "read_task_frames",
           "parse_pose", "FAR_OUTSIDE", "FRAME_ATTRIBUTES"]
