"""keytraj.batch and `keytraj batch` on a real LocalCluster of 2 worker processes."""
import json
import os
import signal
import threading
import time

import numpy as np
import pytest
from click.testing import CliRunner

distributed = pytest.importorskip("distributed", reason="keytraj[batch] (dask.distributed) "
                                                        "is not installed")

from keytraj.batch import learn_many, task_files, task_hash  # noqa: E402
from keytraj.cli import cli  # noqa: E402


def _data(path):
    return np.loadtxt(path, delimiter=",", comments="#", skiprows=1)


@pytest.fixture(scope="module")
def tasks(tmp_path_factory):
    """Four small good tasks and one broken one (an unreadable file)."""
    from keytraj.datasets import painting_panel, save_csv_set

    root = tmp_path_factory.mktemp("tasks")
    good = []
    for k in range(4):
        s = painting_panel(n_subjects=1, demos_per_subject=3, duration_scale=0.25,
                           random_state=10 + k)
        d = root / f"task{k}"
        d.mkdir()
        save_csv_set(s, d, "demo")
        good.append(d)
    bad = root / "broken"
    bad.mkdir()
    (bad / "a.csv").write_text("t,x,y\n0,1,2\n0.01,1,2\n")
    (bad / "b.csv").write_text("this is not a table\n")
    return good, bad


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster
    import logging

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.CRITICAL)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_batch_matches_serial_learn_and_records_the_broken_task(tasks, client, tmp_path):
    good, bad = tasks
    out = tmp_path / "out"
    rows = learn_many([*good[:2], bad], client, out_dir=out)
    by = {r["task"]: r for r in rows}
    assert [r["task"] for r in rows] == ["task0", "task1", "broken"]
    assert by["broken"]["status"] == "failed"
    err = by["broken"]["error"]
    assert "broken" in err and "\n" not in err
    for d in good[:2]:
        r = by[d.name]
        assert r["status"] == "ok", r
        assert r["frames"] > 1000 and r["n_demonstrations"] == 3
        # the same folder through `keytraj learn` in this process
        serial = tmp_path / f"{d.name}.csv"
        files = [str(f) for f in task_files(d)]
        res = CliRunner().invoke(cli, ["learn", *files, "-o", str(serial), "-q"],
                                 catch_exceptions=False)
        assert res.exit_code == 0, res.output
        np.testing.assert_array_equal(_data(out / d.name / "trajectory.csv"), _data(serial))
        assert (out / d.name / "model.npz").is_file()
        summary = json.loads((out / d.name / "summary.json").read_text())
        assert summary["status"] == "ok" and summary["hash"] == r["hash"]
    table = json.loads((out / "batch.json").read_text())["tasks"]
    assert [t["status"] for t in table] == ["ok", "ok", "failed"]
    assert table[2]["error"] == err


def test_rerun_skips_unchanged_tasks(tasks, client, tmp_path):
    good, _ = tasks
    out = tmp_path / "out"
    first = learn_many(good[:2], client, out_dir=out)
    assert [r["status"] for r in first] == ["ok", "ok"]
    stamp = (out / "task0" / "trajectory.csv").stat().st_mtime_ns
    again = learn_many(good[:2], client, out_dir=out)
    assert [r["status"] for r in again] == ["skipped", "skipped"]
    assert (out / "task0" / "trajectory.csv").stat().st_mtime_ns == stamp
    assert again[0]["frames"] == first[0]["frames"]
    # a changed option changes every hash; force re-learns
    changed = learn_many(good[:1], client, out_dir=out, smooth=0.9)
    assert changed[0]["status"] == "ok" and changed[0]["hash"] != first[0]["hash"]
    forced = learn_many(good[:1], client, out_dir=out, smooth=0.9, force=True)
    assert forced[0]["status"] == "ok"


def test_hash_follows_file_content(tasks, tmp_path):
    good, _ = tasks
    files = task_files(good[0])
    h = task_hash(files, {"a": 1})
    assert h == task_hash(files, {"a": 1})
    assert h != task_hash(files, {"a": 2})
    assert h != task_hash(files[:-1], {"a": 1})
    copy = tmp_path / files[0].name
    copy.write_bytes(files[0].read_bytes() + b"\n")
    assert h != task_hash([copy, *files[1:]], {"a": 1})


def test_batch_completes_after_a_worker_is_killed(tasks, client, tmp_path):
    good, _ = tasks
    out = tmp_path / "out"
    killed = []

    def kill_a_busy_worker():
        # as soon as a task is running, SIGKILL the worker process running it
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not killed:
            busy = [w for w, keys in client.processing().items() if keys]
            if busy:
                pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
                time.sleep(0.3)                 # mid-task: loading and fitting
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
            time.sleep(0.05)

    killer = threading.Thread(target=kill_a_busy_worker)
    killer.start()
    rows = learn_many(good, client, out_dir=out, force=True)
    killer.join()
    assert killed, "no worker was killed"
    assert [r["status"] for r in rows] == ["ok"] * len(good), rows
    for d in good:
        assert _data(out / d.name / "trajectory.csv").shape[0] > 100


def test_cli_batch_serial_writes_the_layout(tasks, tmp_path):
    good, bad = tasks
    out = tmp_path / "out"
    res = CliRunner().invoke(cli, ["batch", str(good[0]), str(bad), "-o", str(out), "--serial"],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    assert "task0" in res.output and "failed" in res.output
    assert "1 learned, 0 skipped (unchanged), 1 failed" in res.output
    for name in ("trajectory.csv", "model.npz", "summary.json"):
        assert (out / "task0" / name).is_file()
    assert (out / "broken" / "summary.json").is_file()
    assert not (out / "broken" / "trajectory.csv").exists()
    res = CliRunner().invoke(cli, ["batch", str(good[0]), "-o", str(out), "--serial"],
                             catch_exceptions=False)
    assert "0 learned, 1 skipped" in res.output
