"""``keytraj learn --task-frames`` and ``keytraj adapt`` against the library calls."""
import json
import warnings

import numpy as np
import pytest
from click.testing import CliRunner

from keytraj.adaptation import frames as fr
from keytraj.cli import main


def _cli(args, capsys):
    """Run the console-script entry point; (exit status, stdout, stderr)."""
    with pytest.raises(SystemExit) as info:
        main(args)
    out = capsys.readouterr()
    return info.value.code, out.out, out.err


@pytest.fixture(scope="module")
def seam_files(tmp_path_factory):
    """Four seam demonstrations as CSV files and a frames.csv with quaternion columns."""
    from keytraj.datasets import seam_task

    task = seam_task(4, random_state=3)
    folder = tmp_path_factory.mktemp("seam")
    files = []
    for m, (x, t) in enumerate(zip(task.demonstrations, task.times)):
        path = folder / f"demo_{m}.csv"
        np.savetxt(path, np.column_stack([t, x]), delimiter=",", comments="",
                   header="t,x,y,z,roll,pitch,yaw", fmt="%.17g")
        files.append(path)
    lines = ["demo,frame,x,y,z,qw,qx,qy,qz"]
    for path, A in zip(files, task.frames["part"]):
        q = fr.matrix_to_quat(A[:3, :3])
        lines.append(",".join([path.name, "part", *(repr(float(v)) for v in (*A[:3, 3], *q))]))
    frames_csv = folder / "frames.csv"
    frames_csv.write_text("\n".join(lines) + "\n")
    return task, files, frames_csv


@pytest.fixture(scope="module")
def learned(seam_files, tmp_path_factory):
    task, files, frames_csv = seam_files
    out = tmp_path_factory.mktemp("learned")
    res = CliRunner().invoke(
        __import__("keytraj.cli", fromlist=["cli"]).cli,
        ["learn", *map(str, files), "--task-frames", str(frames_csv), "--model",
         str(out / "m.npz"), "-o", str(out / "gen.csv"), "-q"], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return out


def test_learn_with_task_frames_end_to_end(seam_files, learned):
    from keytraj import KeytrajWarning, TrajectoryLearner

    task, files, _ = seam_files
    model = TrajectoryLearner.load(learned / "m.npz")
    assert model.frame_names_ == ("world", "start", "goal", "part")
    # the quaternions of frames.csv are the demonstrated part poses
    np.testing.assert_allclose(model.frame_poses_[:, 3], task.frames["part"], atol=1e-12)
    # the trajectory written does not depend on the frames: the API's fit without them
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        api = TrajectoryLearner().fit(task.demonstrations, times=task.times,
                                      columns=task.columns)
    written = np.loadtxt(learned / "gen.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(written[:, 1:], api.trajectory_)
    # and the tube of learn's model is the API's
    np.testing.assert_array_equal(model.std_, api.std_)


def test_adapt_cli_writes_what_the_api_returns(seam_files, learned, tmp_path, capsys):
    from keytraj import TrajectoryLearner

    task, _, _ = seam_files
    part = task.frames["part"][1].copy()
    part[:3, 3] += [40.0, -25.0, 5.0]
    rpy = fr.matrix_to_rpy(part[:3, :3])
    pose = ",".join(repr(float(v)) for v in (*part[:3, 3], *rpy))
    start, via = "160,-440,460", "6.5:620,10,40"
    out = tmp_path / "new.npz"
    code, stdout, err = _cli(["adapt", str(learned / "m.npz"), "--set-frame", f"part={pose}",
                              "--start", start, "--via", via, "-o", str(out), "--json"], capsys)
    assert code == 0, err
    info = json.loads(stdout)
    model = TrajectoryLearner.load(learned / "m.npz")
    api = model.adapt(frames={"part": np.r_[part[:3, 3], rpy]},
                      start=np.array([160.0, -440.0, 460.0]),
                      via=[(6.5, np.array([620.0, 10.0, 40.0]))])
    with np.load(out) as npz:
        np.testing.assert_array_equal(npz["time"], api.time_)
        np.testing.assert_array_equal(npz["data"], api.trajectory_)
        meta = json.loads(str(npz["metadata"]))
    np.testing.assert_array_equal(np.array(meta["std"]["values"]), api.std_)
    np.testing.assert_array_equal(np.array(meta["std"]["time"]), api.time_)
    assert meta["std"]["columns"] == list(api.columns_)
    assert info["constraint_errors"] == api.adaptation_["constraint_errors"]
    assert all(e["position"] < 1e-9 for e in info["constraint_errors"])


@pytest.mark.parametrize("text, match", [
    ("demo,frame,x,y,z,qw,qx,qy,qz\ndemo_0.csv,part,1,2,3,1,0,0,0\n"
     "demo_1.csv,part,1,2,oops,1,0,0,0\n", r"line 3: x, y, z and the orientation"),
    ("demo,frame,x,y,z,qw,qx,qy,qz\ndemo_0.csv,part,1,2,3,0,0,0,0\n",
     r"line 2 has a quaternion of zero norm"),
    ("demo,frame,x,y,z\ndemo_0.csv,part,1,2,3\n", r"header should be demo,frame,x,y,z"),
])
def test_bad_frames_csv_exits_2_with_one_line_naming_file_and_line(seam_files, tmp_path,
                                                                   capsys, text, match):
    _, files, _ = seam_files
    bad = tmp_path / "frames.csv"
    bad.write_text(text)
    out = tmp_path / "gen.csv"
    code, _, err = _cli(["learn", *map(str, files), "--task-frames", str(bad), "-o", str(out),
                         "-q"], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"keytraj: error: {bad}: ")
    import re

    assert re.search(match, lines[0]), lines[0]
    assert not out.exists()


def test_adapt_report_draws_the_tube_and_says_the_warning(seam_files, learned, tmp_path,
                                                          capsys):
    task, _, _ = seam_files
    centre = task.frames["part"][:, :3, 3].mean(axis=0)
    far = ",".join(repr(float(v)) for v in (*(centre + [700.0, 0.0, 0.0]), 0.0, 0.0, 1.4))
    report = tmp_path / "r.html"
    code, _, err = _cli(["adapt", str(learned / "m.npz"), "--set-frame", f"part={far}",
                         "-o", str(tmp_path / "new.csv"), "--report", str(report), "-q"],
                        capsys)
    assert code == 0
    warnings_ = [line for line in err.splitlines() if line.startswith("keytraj: warning:")]
    assert len(warnings_) == 1 and "frame 'part'" in warnings_[0], err
    text = report.read_text()
    assert "tube, +-2 SD" in text and "standard deviations (Mahalanobis)" in text
