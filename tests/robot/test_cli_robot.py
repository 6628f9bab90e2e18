"""keytraj robot on the command line: same result as the API, one-line errors, the extra."""
import json
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from click.testing import CliRunner

from keytraj.cli import cli
from keytraj.io import write_trajectory
from keytraj.robot import CartesianPath, solve

from .robot_cases import PANEL_BASES, PANEL_TCP as TCP

pin = pytest.importorskip("pinocchio")


def _deg(v):
    return ",".join(repr(float(x)) for x in np.r_[v[:3], np.rad2deg(v[3:])])


@pytest.fixture(scope="module")
def panel_csv(small_model, tmp_path_factory):
    path = tmp_path_factory.mktemp("robot") / "gen.csv"
    write_trajectory(path, small_model.time_, small_model.trajectory_, small_model.columns_)
    return path


def test_cli_output_equals_the_api(panel_csv, tmp_path, small_model):
    base = PANEL_BASES["ur5"]
    out, summary = tmp_path / "joints.csv", tmp_path / "summary.json"
    res = CliRunner().invoke(cli, ["robot", str(panel_csv), "--units", "mm", "--robot", "ur5",
                                   f"--base={_deg(np.array(base))}",
                                   f"--tcp={_deg(np.array(TCP))}", "-o", str(out),
                                   "--json", str(summary)])
    assert res.exit_code == 0, res.output
    joints, feas = solve(CartesianPath(small_model.time_, small_model.trajectory_,
                                       small_model.columns_, "mm", str(panel_csv)),
                         "ur5", base=base, tcp=TCP)
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    header = out.read_text().splitlines()[0].split(",")
    assert header == ["t", *joints.names]
    # the CSV round-trips floats with repr, and degrees -> radians costs ~1 ulp
    np.testing.assert_allclose(table[:, 1:], joints.positions, atol=1e-9)
    np.testing.assert_allclose(table[:, 0], joints.time)
    doc = json.loads(summary.read_text())
    assert doc["feasible"] is True and doc["violations"] == []
    assert doc["max_position_error_mm"] <= 0.1


def test_infeasible_path_exits_2_with_one_line_and_writes_no_joints(panel_csv, tmp_path):
    out, summary = tmp_path / "joints.csv", tmp_path / "s.json"
    # the UR5 at the panel's far corner: most of the path is beyond its reach
    res = CliRunner().invoke(cli, ["robot", str(panel_csv), "--units", "mm", "--robot", "ur5",
                                   "--base=1500,1500,0,0,0,0", "--tcp", "0,0,100,180,0,0",
                                   "-o", str(out), "--json", str(summary)])
    assert res.exit_code == 2
    # stderr holds the one error line and nothing else; stdout the summary
    assert res.stderr.count("\n") == 1, res.stderr
    err = res.stderr.strip()
    assert re.match(rf"^keytraj: error: {re.escape(str(panel_csv))}: unreachable from "
                    r"\d+\.\d\d s to \d+\.\d\d s \(\d+ mm beyond reach at \d+\.\d\d s\)$",
                    err), err
    assert "NOT feasible" in res.stdout
    assert not out.exists()
    doc = json.loads(summary.read_text())
    assert doc["feasible"] is False
    assert all({"start", "end", "check", "message"} <= set(v) for v in doc["violations"])


def test_units_must_be_known(panel_csv, tmp_path):
    res = CliRunner().invoke(cli, ["robot", str(panel_csv), "-o", str(tmp_path / "j.csv")])
    assert res.exit_code == 2
    assert "units of x, y, z are unknown" in res.output and "--units" in res.output


@pytest.mark.parametrize("option,value", [("--base", "1,2"), ("--tcp", "a,b,c,d,e,f"),
                                          ("--place-base", "0:1,2")])
def test_bad_pose_text_is_one_line(panel_csv, tmp_path, option, value):
    res = CliRunner().invoke(cli, ["robot", str(panel_csv), "--units", "mm",
                                   f"{option}={value}", "-o", str(tmp_path / "j.csv")])
    assert res.exit_code == 2
    assert f"keytraj: error: {option} should be" in res.output


def test_rosbag2_holds_one_joint_trajectory(panel_csv, tmp_path, small_model):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    base = PANEL_BASES["ur5"]
    bag = tmp_path / "joints_bag"
    res = CliRunner().invoke(cli, ["robot", str(panel_csv), "--units", "mm",
                                   f"--base={_deg(np.array(base))}",
                                   f"--tcp={_deg(np.array(TCP))}", "-o", str(bag),
                                   "--output-format", "rosbag2", "-q"])
    assert res.exit_code == 0, res.output
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        msgs = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
    assert len(msgs) == 1 and msgs[0].__msgtype__ == "trajectory_msgs/msg/JointTrajectory"
    joints, _ = solve(CartesianPath(small_model.time_, small_model.trajectory_,
                                    small_model.columns_, "mm", "x"), "ur5", base=base, tcp=TCP)
    assert list(msgs[0].joint_names) == list(joints.names)
    pos = np.array([p.positions for p in msgs[0].points])
    np.testing.assert_allclose(pos, joints.positions, atol=1e-9)
    t = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec
                  for p in msgs[0].points])
    np.testing.assert_allclose(t, joints.time - joints.time[0], atol=1e-9)


def test_report_shows_the_robot_joints_and_margins(panel_csv, tmp_path):
    base = PANEL_BASES["ur5"]
    report = tmp_path / "r.html"
    res = CliRunner().invoke(cli, ["robot", str(panel_csv), "--units", "mm",
                                   f"--base={_deg(np.array(base))}",
                                   f"--tcp={_deg(np.array(TCP))}", "-o",
                                   str(tmp_path / "j.csv"), "--report", str(report), "-q"])
    assert res.exit_code == 0, res.output
    html = report.read_text()
    for fig in ("robot-3d", "robot-joints", "robot-margins", "robot-checks"):
        assert f'id="{fig}"' in html
    assert "robot at" in html and "shoulder_pan_joint" in html


def test_missing_extra_is_one_line_naming_it(panel_csv, tmp_path):
    """Run the console entry point in a subprocess where importing pinocchio fails."""
    code = textwrap.dedent(f"""
        import sys
        class Block:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in ("pinocchio", "example_robot_data"):
                    raise ImportError(f"No module named {{name!r}}")
                return None
        sys.meta_path.insert(0, Block())
        for m in [m for m in sys.modules if m.startswith("pinocchio")]:
            del sys.modules[m]
        from keytraj.cli import main
        main(["robot", {str(panel_csv)!r}, "--units", "mm", "-o", {str(tmp_path / "j.csv")!r}])
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"keytraj: error: {panel_csv}: keytraj robot needs the robot extra "
                              "(pinocchio is not installed)")
    assert "pip install 'keytraj[robot]'" in lines[0]
    assert not (tmp_path / "j.csv").exists()


def test_keytraj_help_does_not_import_pinocchio():
    code = ("import sys\nfrom keytraj.cli import main\n"
            "try:\n    main(['robot', '--help'])\nexcept SystemExit:\n    pass\n"
            "print('pinocchio' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.stdout.strip().splitlines()[-1] == "False"


def test_place_base_prints_the_base_in_the_units_of_base(panel_csv, tmp_path):
    """--place-base on a region fixed in every coordinate: one candidate, the known
    base, printed as --base reads it (degrees), and in the JSON summary."""
    summary = tmp_path / "s.json"
    res = CliRunner().invoke(cli, ["robot", str(panel_csv), "--units", "mm",
                                   "--place-base", "230,733,-2,137", f"--tcp={_deg(np.array(TCP))}",
                                   "-o", str(tmp_path / "j.csv"), "--json", str(summary)])
    assert res.exit_code == 0, res.output
    assert res.stdout.splitlines()[0] == "base: 230,733,-2,0,0,137"
    doc = json.loads(summary.read_text())
    assert doc["placement"]["candidates"] == 1 and doc["placement"]["feasible"] is True
    np.testing.assert_allclose(doc["placement"]["base"], [230, 733, -2, 0, 0, 137])


def test_tool_axis_and_joint_acceleration_options_reach_the_solver(panel_csv, tmp_path):
    """--tool-axis x with --free-tool-axis, --max-joint-acc (checked, not "not checked");
    a malformed --max-joint-acc is one line naming the option."""
    summary = tmp_path / "s.json"
    base = PANEL_BASES["ur5"]
    res = CliRunner().invoke(cli, ["robot", str(panel_csv), "--units", "mm",
                                   f"--base={_deg(np.array(base))}",
                                   f"--tcp={_deg(np.array(TCP))}", "--free-tool-axis",
                                   "--tool-axis", "x", "--max-joint-acc", "1000",
                                   "-o", str(tmp_path / "j.csv"), "--json", str(summary), "-q"])
    assert res.exit_code == 0 and res.output == ""
    doc = json.loads(summary.read_text())
    assert doc["free_tool_axis"] is True and doc["tool_axis"] == "x"
    assert doc["checks"]["joint acceleration"] == "ok"      # checked: a limit was given
    assert doc["max_rotation_error_deg"] <= 0.1             # the TCP's x axis is met
    res = CliRunner().invoke(cli, ["robot", str(panel_csv), "--units", "mm",
                                   "--max-joint-acc", "1,a", "-o", str(tmp_path / "j.csv")])
    assert res.exit_code == 2
    assert res.stderr.strip() == ("keytraj: error: --max-joint-acc should be numbers "
                                  "separated by commas, got '1,a'.")


def test_readme_runs_the_ur5_at_the_tested_base():
    """The README's command places the UR5 where the tests show the panel feasible."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    m = re.search(r"keytraj robot keytraj-demo/panel_generalized\.csv --units mm --robot ur5"
                  r" \\\n\s+--base=([-\d.,]+) --tcp ([-\d.,]+)", text)
    assert m, "the README's keytraj robot example"
    np.testing.assert_allclose([float(v) for v in m[1].split(",")],
                               np.r_[PANEL_BASES["ur5"][:3], np.rad2deg(PANEL_BASES["ur5"][3:])])
    np.testing.assert_allclose([float(v) for v in m[2].split(",")],
                               np.r_[TCP[:3], np.rad2deg(TCP[3:])])
