"""`keytraj batch` and `keytraj learn --max-speed` as a user runs them: exit statuses, Ctrl-C,
and warning lines."""
import json
import sys

import pytest
from click.testing import CliRunner

from keytraj.cli import cli

from batch_helpers import (copies, interrupt_after_the_first_task, metre_demos, write_broken,
                           write_tasks)


@pytest.fixture(scope="module")
def tasks(tmp_path_factory):
    """Two small good tasks and one broken one."""
    root = tmp_path_factory.mktemp("cli_tasks")
    return write_tasks(root, (20, 21)), write_broken(root / "broken")


def test_batch_exits_1_when_a_task_failed_and_says_so(tasks, tmp_path):
    good, bad = tasks
    res = CliRunner().invoke(cli, ["batch", str(good[0]), str(bad), "-o", str(tmp_path / "o"),
                                   "--serial"], catch_exceptions=False)
    assert res.exit_code == 1, res.output
    assert res.output.splitlines()[-2] == ("FAILED: 1 of 2 tasks (broken); the errors are in "
                                           "each task's summary.json")
    res = CliRunner().invoke(cli, ["batch", str(bad), "-o", str(tmp_path / "q"), "--serial",
                                   "-q"], catch_exceptions=False)
    assert res.exit_code == 1 and res.output == ""


def test_batch_exits_0_when_every_task_succeeded(tasks, tmp_path):
    good, _ = tasks
    res = CliRunner().invoke(cli, ["batch", str(good[0]), "-o", str(tmp_path / "o"),
                                   "--serial"], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    again = CliRunner().invoke(cli, ["batch", str(good[0]), "-o", str(tmp_path / "o"),
                                     "--serial"], catch_exceptions=False)
    assert again.exit_code == 0 and "0 learned, 1 skipped" in again.output


def test_ctrl_c_exits_130_without_a_traceback(tasks, tmp_path):
    pytest.importorskip("distributed", reason="keytraj[batch] (dask.distributed) is not "
                                              "installed")
    good, _ = tasks
    dirs = copies(good, tmp_path / "t", 20)          # many still to run at the signal
    out = tmp_path / "out"
    proc, stdout, stderr = interrupt_after_the_first_task(
        [sys.executable, "-m", "keytraj", "batch", *dirs, "-o", out, "--workers", "1"],
        out, dirs)
    assert proc.returncode == 130, stderr
    assert stderr.strip().splitlines() == ["keytraj: interrupted: the finished tasks are kept"]
    statuses = [t["status"] for t in json.loads((out / "batch.json").read_text())["tasks"]]
    assert "ok" in statuses and "interrupted" in statuses
    assert "not run (interrupted)" in stdout


def test_limit_violations_are_warning_lines(tmp_path):
    files = metre_demos(tmp_path)
    res = CliRunner().invoke(cli, ["learn", *files, "-o", str(tmp_path / "o.csv"), "-q",
                                   "--units", "m", "--columns", "x,y,z", "--max-speed", "0.1",
                                   "--max-acc", "0.5"], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    limit_lines = [ln for ln in res.stderr.splitlines() if "m/s" in ln]
    assert limit_lines
    assert all(ln.startswith("keytraj: warning: limit exceeded: ") for ln in limit_lines)
    assert "m/s" not in res.stdout
    res = CliRunner().invoke(cli, ["learn", *files, "-o", str(tmp_path / "o.csv"),
                                   "--units", "m", "--max-speed", "100"],
                             catch_exceptions=False)
    assert res.exit_code == 0 and "within limits" in res.stdout
    assert "limit exceeded" not in res.stderr
