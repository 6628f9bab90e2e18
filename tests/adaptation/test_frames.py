"""SO(3)/SE(3) helpers against scipy's Rotation and pytransform3d; frames.csv parsing."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from keytraj import InputError
from keytraj.adaptation import frames as fr


@pytest.fixture
def rotations():
    return Rotation.random(500, random_state=3)


def test_rpy_matches_keytraj_convention(rotations):
    rpy = rotations.as_euler("xyz")
    np.testing.assert_allclose(fr.rpy_to_matrix(rpy), rotations.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(fr.matrix_to_rpy(rotations.as_matrix()), rpy, atol=1e-9)


def test_hand_worked_rotations():
    # yaw of 90 deg turns x into y; roll of 90 deg turns y into z
    np.testing.assert_allclose(fr.rpy_to_matrix([0, 0, np.pi / 2]) @ [1, 0, 0], [0, 1, 0],
                               atol=1e-15)
    np.testing.assert_allclose(fr.rpy_to_matrix([np.pi / 2, 0, 0]) @ [0, 1, 0], [0, 0, 1],
                               atol=1e-15)
    # a half turn about z: quaternion (0, 0, 0, 1), rotation vector (0, 0, pi)
    R = np.diag([-1.0, -1.0, 1.0])
    np.testing.assert_allclose(np.abs(fr.matrix_to_quat(R)), [0, 0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(np.abs(fr.log_so3(R)), [0, 0, np.pi], atol=1e-12)


def test_quaternions_and_tangent_space(rotations):
    q = rotations.as_quat(scalar_first=True)
    q *= np.sign(q[:, :1])
    np.testing.assert_allclose(fr.matrix_to_quat(rotations.as_matrix()), q, atol=1e-12)
    np.testing.assert_allclose(fr.quat_to_matrix(q), rotations.as_matrix(), atol=1e-12)
    w = rotations.as_rotvec()
    np.testing.assert_allclose(fr.log_so3(rotations.as_matrix()), w, atol=1e-9)
    np.testing.assert_allclose(fr.exp_so3(w), rotations.as_matrix(), atol=1e-12)
    tiny = np.array([[1e-9, -2e-9, 3e-10]])
    np.testing.assert_allclose(fr.exp_so3(tiny), Rotation.from_rotvec(tiny).as_matrix(),
                               atol=1e-15)


def test_log_is_accurate_next_to_a_half_turn():
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    for angle in (np.pi - 1e-7, np.pi):
        w = angle * axis
        got = fr.log_so3(fr.exp_so3(w))
        assert min(np.linalg.norm(got - w), np.linalg.norm(got + w)) < 1e-7


def test_karcher_mean_matches_scipy_mean_for_close_rotations():
    base = Rotation.from_euler("xyz", [0.3, -0.2, 2.9])
    R = base * Rotation.from_rotvec(np.random.default_rng(0).normal(0, 0.05, (7, 3)))
    got = fr.karcher_mean(R.as_matrix())
    # scipy's mean is the chordal L2 mean; for a 0.05 rad spread the two differ by ~1e-5
    ref = R.mean().as_matrix()
    assert np.linalg.norm(fr.log_so3(got.T @ ref)) < 1e-4
    # the Karcher mean's defining property: the tangent residuals sum to zero
    res = fr.log_so3(got.T @ R.as_matrix())
    np.testing.assert_allclose(res.sum(axis=0), 0.0, atol=1e-10)


def test_pose_inverse_and_composition_match_pytransform3d(rotations):
    pt = pytest.importorskip("pytransform3d.transformations")
    p = np.random.default_rng(1).normal(0, 100, (5, 3))
    for R, t in zip(rotations.as_matrix()[:5], p):
        A = fr.pose_matrix(t, R)
        np.testing.assert_allclose(fr.invert_pose(A), pt.invert_transform(A), atol=1e-12)
        np.testing.assert_allclose(A, pt.transform_from(R, t), atol=1e-15)


def test_a_point_in_a_rotated_frame_by_hand():
    # frame at (100, 0, 0), turned 90 deg about z: the frame's x axis is the world's y
    A = fr.as_pose([100, 0, 0, 0, 0, np.pi / 2], "A")
    p_frame = np.array([10.0, 0.0, 5.0])
    np.testing.assert_allclose(A[:3, :3] @ p_frame + A[:3, 3], [100, 10, 5], atol=1e-12)
    back = fr.invert_pose(A)
    np.testing.assert_allclose(back[:3, :3] @ [100, 10, 5] + back[:3, 3], p_frame, atol=1e-12)


def test_as_pose_forms_and_errors():
    q = Rotation.from_euler("xyz", [0.1, 0.2, 0.3]).as_quat(scalar_first=True)
    np.testing.assert_allclose(fr.as_pose([1, 2, 3, 0.1, 0.2, 0.3], "p"),
                               fr.as_pose([1, 2, 3, *q], "p"), atol=1e-12)
    with pytest.raises(ValueError, match=r"pose should be a 4x4 pose.*got shape \(5,\)"):
        fr.as_pose([1, 2, 3, 4, 5], "pose")
    with pytest.raises(ValueError, match="not a rotation"):
        fr.as_pose(np.diag([2.0, 1, 1, 1]), "pose")
    with pytest.raises(ValueError, match="--start should be 3 or 6 finite numbers"):
        fr.parse_pose("1,2", "--start")
    with pytest.raises(ValueError, match="comma-separated numbers"):
        fr.parse_pose("1,a,3", "--start")


def _write(tmp_path, text):
    path = tmp_path / "frames.csv"
    path.write_text(text)
    return path


def test_read_task_frames_angles_and_quaternions(tmp_path):
    p = _write(tmp_path, "demo,frame,x,y,z,roll,pitch,yaw\n"
                         "a.csv,part,1,2,3,0,0,1.5707963267948966\n"
                         "b.csv,part,4,5,6,0,0,0\n")
    frames = fr.read_task_frames(p, ["/data/a.csv", "/data/b.csv"])
    assert list(frames) == ["part"] and frames["part"].shape == (2, 4, 4)
    np.testing.assert_allclose(frames["part"][0, :3, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(frames["part"][1, :3, 3], [4, 5, 6])
    q = _write(tmp_path, "demo,frame,x,y,z,qw,qx,qy,qz\na.csv,part,1,2,3,0.7071067811865476,"
                         "0,0,0.7071067811865476\nb.csv,part,4,5,6,1,0,0,0\n")
    np.testing.assert_allclose(fr.read_task_frames(q, ["a.csv", "b.csv"])["part"],
                               frames["part"], atol=1e-12)


@pytest.mark.parametrize("text, match", [
    ("demo,frame,x,y,z\na.csv,part,1,2,3\n", "header should be demo,frame,x,y,z,roll"),
    ("demo,frame,x,y,z,roll,pitch,yaw\nc.csv,part,1,2,3,0,0,0\n",
     "demo 'c.csv' is not one of the demonstrations"),
    ("demo,frame,x,y,z,roll,pitch,yaw\na.csv,part,1,2,3,0,0,0\n",
     "frame 'part' has no pose for demo 'b.csv'"),
    ("demo,frame,x,y,z,roll,pitch,yaw\na.csv,part,1,x,3,0,0,0\n", "line 2: x, y, z"),
    ("demo,frame,x,y,z,roll,pitch,yaw\na.csv,start,1,2,3,0,0,0\n", "'start' is reserved"),
    ("demo,frame,x,y,z,roll,pitch,yaw\na.csv,p,1,2,3,0,0,0\na.csv,p,1,2,3,0,0,0\n",
     "a second row"),
])
def test_read_task_frames_errors_name_the_file(tmp_path, text, match):
    p = _write(tmp_path, text)
    with pytest.raises(InputError, match=match) as info:
        fr.read_task_frames(p, ["a.csv", "b.csv"])
    assert str(info.value).startswith(str(p))
