"""Per-frame statistics, fusion, exact constraints and the adapted result."""
import copy
import warnings

import numpy as np
import pytest

from keytraj import KeytrajWarning
from keytraj.adaptation import frames as fr
from keytraj.adaptation.deform import constraint_rows, deform
from keytraj.adaptation.model import oas_shrink


def test_oas_matches_scikit_learn():
    from sklearn.covariance import oas

    rng = np.random.default_rng(0)
    for n, d in ((3, 3), (5, 3), (8, 3), (30, 2)):
        X = rng.normal(size=(n, d)) @ rng.normal(size=(d, d))
        ref, _ = oas(X)
        S = np.cov(X.T, ddof=0)
        np.testing.assert_allclose(oas_shrink(S, n), ref, rtol=1e-10, atol=1e-12)


def test_relevance_finds_the_frame_each_part_belongs_to(seam_model):
    rel = seam_model.frame_relevance_
    names = seam_model.frame_names_
    t = seam_model.frame_key_times_
    part = rel[:, names.index("part")]
    start = rel[:, names.index("start")]
    assert start[0] > 0.9 and rel[-1, names.index("goal")] > 0.9
    # the middle third of the task is on the seam: the part frame owns it
    middle = (t > t[-1] / 3) & (t < 2 * t[-1] / 3)
    assert np.median(part[middle]) > 0.9
    np.testing.assert_allclose(rel.sum(axis=1), 1.0)


def _rigid_adapt(model, rigid_set, A):
    """Move the part to A and say where the path starts and ends on it (A p(0), A p(1)):
    the demonstrations start and end on the part, so a start frame left where it was
    demonstrated would be as credible as the part."""
    ends = rigid_set["p"][[0, -1]] @ A[:3, :3].T + A[:3, 3]
    return model.adapt(frames={"part": A}, start=ends[0], goal=ends[1])


def test_rotated_part_frame_gives_the_closed_form_result(rigid_set, rigid_model):
    """Every demonstration is one curve p(s) in the part frame; in a new part pose A the
    adapted path must be A p(s), the tool A_R R_tool(s) (away from the free ends)."""
    A = fr.as_pose([220.0, -140.0, 30.0, 0.0, 0.0, np.deg2rad(35.0)], "A")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)     # 35 deg is outside the demos
        out = _rigid_adapt(rigid_model, rigid_set, A)
    Ai = fr.invert_pose(A)
    P = out.trajectory_[:, :3] @ Ai[:3, :3].T + Ai[:3, 3]
    d = np.linalg.norm(rigid_set["p"][:, None] - P[None], axis=-1)
    # the curve spans 130 mm; keytraj's smoothing spline (p = smoothing_p_) moves the
    # exact curve by up to 0.43 mm when fitted to it directly at the cluster times
    assert d.min(axis=1).max() < 0.5


def test_rotated_part_frame_gives_the_closed_form_orientation(rigid_set, rigid_model):
    A = fr.as_pose([220.0, -140.0, 30.0, 0.0, 0.0, np.deg2rad(35.0)], "A")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        out = _rigid_adapt(rigid_model, rigid_set, A)
    Ai = fr.invert_pose(A)
    P = out.trajectory_[:, :3] @ Ai[:3, :3].T + Ai[:3, 3]
    d = np.linalg.norm(rigid_set["p"][:, None] - P[None], axis=-1)
    R = Ai[:3, :3] @ fr.rpy_to_matrix(out.trajectory_[:, 3:])
    j = d.argmin(axis=1)
    ang = np.linalg.norm(fr.log_so3(np.swapaxes(R[j], 1, 2) @ rigid_set["R"]), axis=1)
    assert np.rad2deg(ang).max() < 0.5


def test_adapt_returns_a_new_model_and_leaves_the_model_unchanged(rigid_model):
    before = {k: copy.deepcopy(v) for k, v in vars(rigid_model).items()
              if isinstance(v, np.ndarray)}
    out = rigid_model.adapt(frames={"part": rigid_model.frame_poses_[1, 3]})
    assert out is not rigid_model and not np.array_equal(out.trajectory_,
                                                         rigid_model.trajectory_)
    for k, v in before.items():
        assert np.array_equal(getattr(rigid_model, k), v, equal_nan=True), k
    assert not hasattr(rigid_model, "adaptation_")


def test_deformation_meets_constraints_to_1e_9():
    rng = np.random.default_rng(5)
    n, d = 400, 3
    t = np.linspace(0.0, 4.0, n)
    X0 = np.column_stack([np.sin(t), np.cos(2 * t), t]) * 100.0
    A = rng.normal(size=(n, d, d))
    W = A @ np.swapaxes(A, 1, 2) + np.eye(d)
    times = [0.0, 1.3, 2.71, 4.0]
    targets = X0[[0, 130, 271, -1]] + rng.normal(0, 50, (4, d))
    C = constraint_rows(n, d, t, times)
    X = deform(X0, W, C, targets.reshape(-1), lam=1e6)
    got = np.stack([[np.interp(tc, t, X[:, a]) for a in range(d)] for tc in times])
    assert np.abs(got - targets).max() < 1e-9
    # away from the constraints the change decays: the middle of the longest gap moves less
    assert np.linalg.norm(X - X0, axis=1)[200] < np.abs(targets - X0[[0, 130, 271, -1]]).max()


def test_deformation_is_the_kkt_solution():
    """The banded solve equals a dense KKT solve of the same problem."""
    rng = np.random.default_rng(2)
    n, d = 40, 2
    t = np.arange(n, dtype=float)
    X0 = rng.normal(size=(n, d))
    W = np.stack([np.diag(rng.uniform(0.5, 2.0, d)) for _ in range(n)])
    C = constraint_rows(n, d, t, [0.0, 17.5, 39.0])
    b = rng.normal(size=C.shape[0])
    lam = 3.0
    D2 = np.zeros((n - 2, n))
    for i in range(n - 2):
        D2[i, i:i + 3] = [1.0, -2.0, 1.0]
    H = np.zeros((n * d, n * d))
    for i in range(n):
        H[i * d:(i + 1) * d, i * d:(i + 1) * d] = W[i]
    H += lam * np.kron(D2.T @ D2, np.eye(d))
    K = np.block([[2 * H, C.T], [C, np.zeros((C.shape[0], C.shape[0]))]])
    rhs = np.concatenate([np.zeros(n * d), b - C @ X0.reshape(-1)])
    ref = X0 + np.linalg.solve(K, rhs)[:n * d].reshape(n, d)
    np.testing.assert_allclose(deform(X0, W, C, b, lam), ref, atol=1e-10)


def test_adapted_start_goal_and_via_are_exact(seam_model):
    m = seam_model
    t = m.time_
    start = np.array([100.0, -400.0, 500.0, np.pi, 0.1, 0.2])
    goal = np.array([250.0, 420.0, 380.0, -np.pi + 0.05, -0.1, 0.3])
    k = len(t) // 2
    via_pose = m.trajectory_[k].copy()
    via_pose[:3] += [5.0, -3.0, 8.0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)     # the start and goal are far
        out = m.adapt(start=start, goal=goal, via=[(float(t[k]), via_pose)])
    X, T = out.trajectory_, out.time_
    # the via is given in the learned time axis; the adapted axis is re-timed
    tv = out.adaptation_["constraints"][2]["t"] + T[0]
    assert out.adaptation_["constraints"][2]["t_learned"] == float(t[k] - t[0])
    via_row = np.array([np.interp(tv, T, X[:, a]) for a in range(3)])
    np.testing.assert_allclose(via_row, via_pose[:3], rtol=0, atol=1e-9)
    for row, want in ((X[0], start), (X[-1], goal)):
        assert np.abs(row[:3] - want[:3]).max() < 1e-9
        Rg, Rw = fr.rpy_to_matrix(row[3:]), fr.rpy_to_matrix(want[3:])
        assert np.linalg.norm(fr.log_so3(Rg.T @ Rw)) < 1e-9
    assert out.adaptation_["constraint_errors"][2]["orientation_deg"] < 1e-7
    assert all(e["position"] < 1e-9 for e in out.adaptation_["constraint_errors"])


def test_a_via_between_samples_holds_for_the_interpolated_path(seam_model):
    m = seam_model
    tv = float(m.time_[300] + 0.37 / m.rate_)
    target = np.array([np.interp(tv, m.time_, m.trajectory_[:, a]) for a in range(3)]) + 4.0
    out = m.adapt(via=[(tv, target)])
    got = np.array([np.interp(tv, out.time_, out.trajectory_[:, a]) for a in range(3)])
    assert np.abs(got - target).max() < 1e-9


def test_far_outside_frame_warns_once_with_a_distance(seam_model, seam):
    centre = seam.frames["part"][:, :3, 3].mean(axis=0)
    far = fr.pose_matrix(centre + [600.0, 0, 0], fr.rpy_to_matrix([0, 0, 1.5]))
    with pytest.warns(KeytrajWarning, match=r"frame 'part' \d+\.\d standard deviations") as w:
        out = seam_model.adapt(frames={"part": far})
    assert len([x for x in w if issubclass(x.category, KeytrajWarning)]) == 1
    dist = out.adaptation_["frame_distances"]["part"]
    assert dist["outside"] and dist["offset"] > 550 and dist["angle_deg"] > 60
    # a demonstrated pose is inside: no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error", KeytrajWarning)
        inside = seam_model.adapt(frames={"part": seam.frames["part"][2]})
    assert not inside.adaptation_["frame_distances"]["part"]["outside"]


def test_orientation_stays_continuous_through_pi(seam_model, seam):
    """The tool points down (roll near +-pi); turning the part by 160 deg sends the
    yaw across +-pi too. The angles stay continuous and the rotations right."""
    centre = seam.frames["part"][:, :3, 3].mean(axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        out = seam_model.adapt(frames={"part": fr.pose_matrix(
            centre, fr.rpy_to_matrix([0, 0, np.deg2rad(160)]))})
    ang = out.trajectory_[:, 3:]
    assert np.abs(np.diff(ang, axis=0)).max() < 0.1
    wrapped = np.angle(np.exp(1j * ang[:, 2]))
    assert np.abs(np.diff(wrapped)).max() > np.pi     # it did cross +-pi
    R = fr.rpy_to_matrix(ang)
    steps = np.linalg.norm(fr.log_so3(np.swapaxes(R[:-1], 1, 2) @ R[1:]), axis=1)
    assert steps.max() < 0.05


def test_unknown_frame_and_bad_constraints_are_named(seam_model):
    with pytest.raises(ValueError, match=r"unknown frame 'table'.*\['part'\]"):
        seam_model.adapt(frames={"table": np.eye(4)})
    with pytest.raises(ValueError, match=r"via\[0\] time=99 s should lie within"):
        seam_model.adapt(via=[(99.0, [0, 0, 0])])
    with pytest.raises(ValueError, match=r"start should be 3 numbers"):
        seam_model.adapt(start=[1.0, 2.0])


def test_fit_without_frames_gives_the_same_trajectory_and_the_frame_model_changes_nothing(
        seam, seam_model):
    from .conftest import _fit

    plain = _fit(seam.demonstrations, seam.times, seam.columns)
    assert np.array_equal(plain.trajectory_, seam_model.trajectory_)
    assert np.array_equal(plain.std_, seam_model.std_)
    # without frames, fit computes the tube only; adapt makes the default frames' model
    assert not hasattr(plain, "frame_names_")
    moved = plain.adapt(start=plain.trajectory_[0, :3] + [5.0, 0.0, 0.0])
    assert moved.frame_names_ == ("world", "start", "goal")
    assert not hasattr(plain, "frame_names_")
    from keytraj.adaptation import fit_frame_model

    copy_ = copy.copy(plain)
    before = {k: v for k, v in vars(plain).items() if isinstance(v, np.ndarray)
              and not k.startswith("frame_") and k not in ("covariance_", "std_")}
    fit_frame_model(copy_, {"part": seam.frames["part"]})
    for k, v in before.items():
        assert getattr(copy_, k) is v or np.array_equal(getattr(copy_, k), v), k


def test_save_load_keeps_the_frame_model_and_old_files_still_adapt(seam_model, tmp_path):
    from keytraj import TrajectoryLearner
    from keytraj.adaptation.model import FRAME_ATTRIBUTES

    seam_model.save(tmp_path / "m.npz")
    back = TrajectoryLearner.load(tmp_path / "m.npz")
    assert back.frame_names_ == seam_model.frame_names_
    pose = seam_model.frame_poses_[0, 3]
    a, b = seam_model.adapt(frames={"part": pose}), back.adapt(frames={"part": pose})
    np.testing.assert_array_equal(a.trajectory_, b.trajectory_)
    old = copy.copy(seam_model)
    for name in FRAME_ATTRIBUTES + ("frame_names_", "position_floor_", "rotation_floor_"):
        if hasattr(old, name):
            delattr(old, name)
    old.save(tmp_path / "old.npz")
    loaded = TrajectoryLearner.load(tmp_path / "old.npz")
    assert not hasattr(loaded, "frame_names_")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        moved = loaded.adapt(start=seam_model.trajectory_[0, :3] + 10.0)
    np.testing.assert_allclose(moved.trajectory_[0, :3], seam_model.trajectory_[0, :3] + 10.0,
                               atol=1e-9)
    a.save(tmp_path / "adapted.npz")
    again = TrajectoryLearner.load(tmp_path / "adapted.npz")
    np.testing.assert_array_equal(again.trajectory_, a.trajectory_)
    assert again.adaptation_["given"] == ["part"]
