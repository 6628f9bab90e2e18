"""Adaptation benchmark (first cut): keytraj's adapt on the seam and pick-and-place families.

Usage::

    python benchmarks/adaptation.py seam 5      # family (seam | pp), M demonstrations

Prints the medians over 10 scenes inside and 10 outside the demonstrated range of:
per frame segment the closest-point shape error mean and max (mm) and the tool-axis
error mean and max (deg), then the largest step relative to the ground truth's, and
the time to adapt (ms). The anchors (DMP, ProMP, TP-GMR, Laplacian editing) are not
in this first cut.
"""
import numpy as np, time, warnings, sys
from keytraj.adaptation.datasets import seam_task, pick_place_task, scene_poses
from keytraj.adaptation import frames as fr
from keytraj import TrajectoryLearner, KeytrajWarning
fam = {"seam": seam_task, "pp": pick_place_task}[sys.argv[1]]
M = int(sys.argv[2]) if len(sys.argv) > 2 else 5
task = fam()
with warnings.catch_warnings():
    warnings.simplefilter("ignore", KeytrajWarning)
    m = TrajectoryLearner().fit(task.demonstrations[:M], times=task.times[:M], columns=task.columns,
                                frames={k: v[:M] for k, v in task.frames.items()})
def closest(P, Q):
    d = np.linalg.norm(P[:, None, :] - Q[None, :, :], axis=-1)
    return d.min(axis=1), d.argmin(axis=1)
for kind in ("inside", "outside"):
    res = []
    for sc in scene_poses(task, kind, 10, 0):
        gt = task.ground_truth(sc)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", KeytrajWarning)
            a = m.adapt(frames=sc.frames, start=sc.start, goal=sc.goal)
        X = a.trajectory_[:, :3]; R = fr.rpy_to_matrix(a.trajectory_[:, 3:])
        row = []
        for name, (f, i0, i1) in gt.segments.items():
            A = sc.frames[f]; Ai = fr.invert_pose(A)
            Pg = gt.position[i0:i1+1] @ Ai[:3,:3].T + Ai[:3,3]
            Pa = X @ Ai[:3,:3].T + Ai[:3,3]
            dist, j = closest(Pg, Pa)
            zg = gt.rotation[i0:i1+1][:, :, 2]; za = R[j][:, :, 2]
            ang = np.rad2deg(np.arccos(np.clip(np.sum(zg*za, 1), -1, 1)))
            row += [dist.mean(), dist.max(), ang.mean(), ang.max()]
        # step
        n = 1000
        def rs(P, t): 
            g = np.linspace(t[0], t[-1], n); return np.column_stack([np.interp(g, t, P[:, k]) for k in range(3)])
        sa = np.linalg.norm(np.diff(rs(X, a.time_), axis=0), axis=1).max()
        sg = np.linalg.norm(np.diff(rs(gt.position, gt.time), axis=0), axis=1).max()
        row.append(sa/sg)
        row.append(a.adaptation_["seconds"]*1000)
        res.append(row)
    print(kind, np.round(np.median(res, axis=0), 2))
sc = scene_poses(task, "outside", 3, 0)[0]
gt = task.ground_truth(sc)
a = m.adapt(frames=sc.frames, start=sc.start, goal=sc.goal)
X = a.trajectory_[:, :3]; R = fr.rpy_to_matrix(a.trajectory_[:, 3:])
f, i0, i1 = list(gt.segments.values())[0]
A = sc.frames[f]; Ai = fr.invert_pose(A)
Pg = gt.position[i0:i1+1] @ Ai[:3,:3].T + Ai[:3,3]
Pa = X @ Ai[:3,:3].T + Ai[:3,3]
dist, j = closest(Pg, Pa)
zg = gt.rotation[i0:i1+1][:, :, 2]; za = R[j][:, :, 2]
ang = np.rad2deg(np.arccos(np.clip(np.sum(zg*za, 1), -1, 1)))
np.set_printoptions(precision=2, suppress=True, linewidth=160)
print(dist[::len(dist)//20]); print(ang[::len(ang)//20])
# compare with the raw fused orientation at key points
from keytraj.adaptation.model import fuse_key_points
from keytraj.adaptation.adapt import _new_poses
poses, _ = _new_poses(m, sc.frames, sc.start[:3,3], sc.goal[:3,3])
mean, cov, rot, rc = fuse_key_points(m, poses)
# part frame prediction of rotations vs fused
fi = m.frame_names_.index("part")
Qp = poses[fi][:3,:3] @ m.frame_rotations_[fi]
print("fused vs part-pred angle deg", np.rad2deg(np.linalg.norm(fr.log_so3(np.swapaxes(rot,-1,-2) @ Qp), axis=-1))[::8])
print("relevance part", m.frame_relevance_[::8, fi])
