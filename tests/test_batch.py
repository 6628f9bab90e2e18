"""keytraj.batch and `keytraj batch` on a real LocalCluster of 2 worker processes."""
import json
import os
import signal
import socket
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

distributed = pytest.importorskip("distributed", reason="keytraj[batch] (dask.distributed) "
                                                        "is not installed")

from keytraj.batch import (exit_status, format_table, learn_many, local_cluster,  # noqa: E402
                           task_files, task_hash)
from keytraj.cli import cli  # noqa: E402

from batch_helpers import (copies, interrupt_after_the_first_task, write_broken,  # noqa: E402
                           write_tasks)


def _data(path):
    return np.loadtxt(path, delimiter=",", comments="#", skiprows=1)


@pytest.fixture(scope="module")
def tasks(tmp_path_factory):
    """Four small good tasks and one broken one (an unreadable file)."""
    root = tmp_path_factory.mktemp("tasks")
    return write_tasks(root, range(10, 14)), write_broken(root / "broken")


@pytest.fixture(scope="module")
def client():
    """keytraj's own cluster (free ports only), 2 workers."""
    from distributed import Client

    cluster = local_cluster(2)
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
    assert exit_status(rows) == 1 and exit_status(rows[:2]) == 0
    assert format_table(rows).splitlines()[-1] == (
        "FAILED: 1 of 3 tasks (broken); the errors are in each task's summary.json")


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
    assert res.exit_code == 1, res.output    # the failed task (test_batch_cli.py)
    assert "task0" in res.output and "failed" in res.output
    assert "1 learned, 0 skipped (unchanged), 1 failed" in res.output
    for name in ("trajectory.csv", "model.npz", "summary.json"):
        assert (out / "task0" / name).is_file()
    assert (out / "broken" / "summary.json").is_file()
    assert not (out / "broken" / "trajectory.csv").exists()
    res = CliRunner().invoke(cli, ["batch", str(good[0]), "-o", str(out), "--serial"],
                             catch_exceptions=False)
    assert "0 learned, 1 skipped" in res.output


def _listening_ports(cluster):
    """The TCP ports the cluster's scheduler listens on (its comm and its HTTP server)."""
    ports = {int(cluster.scheduler_address.rsplit(":", 1)[1])}
    ports.add(cluster.scheduler.http_server.port)
    return ports


def test_two_clusters_side_by_side_use_no_fixed_port():
    """8787 (the dashboard's default) held here: keytraj's clusters must not even try it
    (dask warns "Port 8787 is already in use" otherwise, an error under pytest)."""
    holder = socket.socket()
    try:
        holder.bind(("127.0.0.1", 8787))
        holder.listen()
    except OSError:       # already held by another process: just as good for this test
        pass
    try:
        from distributed import Client

        a = local_cluster(1)
        b = local_cluster(1)
        try:
            pa, pb = _listening_ports(a), _listening_ports(b)
            assert 8787 not in pa | pb and not pa & pb
            with Client(a) as ca, Client(b) as cb:
                fa, fb = ca.submit(sum, [1, 2]), cb.submit(sum, [3, 4])
                assert (fa.result(), fb.result()) == (3, 7)
        finally:
            b.close()
            a.close()
    finally:
        holder.close()


DRIVER = textwrap.dedent("""
    import sys

    from keytraj.batch import BatchInterrupted, format_table, learn_many


    def main():
        *tasks, out = sys.argv[1:]
        try:
            learn_many(tasks, None, out_dir=out, n_workers=1)
        except BatchInterrupted as stop:       # what keytraj batch does on Ctrl-C
            print(format_table(stop.rows))
            sys.exit(130)
        sys.exit(0)


    if __name__ == "__main__":
        main()
""")


def _live_members(pgid):
    """Processes of the process group ``pgid`` that are alive (not zombies)."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if int(fields[2]) == pgid and fields[0] != "Z":
                out.append(int(d.name))
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="needs /proc (Linux)")
def test_ctrl_c_stops_the_cluster_and_keeps_the_finished_tasks(tasks, tmp_path):
    """A real SIGINT to the whole process group, as a terminal's Ctrl-C, once a task is done."""
    good, _ = tasks
    # one worker, 20 tasks of a second or more each: many are still to run at the signal
    many = copies(good, tmp_path / "tasks", 20)
    out = tmp_path / "out"
    script = tmp_path / "driver.py"
    script.write_text(DRIVER)
    proc, stdout, stderr = interrupt_after_the_first_task(
        [sys.executable, script, *many, out], out, many)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    assert len(stderr.splitlines()) <= 2, stderr
    table = json.loads((out / "batch.json").read_text())["tasks"]
    assert [t["task"] for t in table] == [d.name for d in many]
    done = [t for t in table if t["status"] == "ok"]
    assert done, table
    assert {t["status"] for t in table} <= {"ok", "interrupted"}
    assert any(t["status"] == "interrupted" for t in table), table
    for t in done:                    # finished tasks keep their outputs
        assert (out / t["task"] / "trajectory.csv").is_file()
        assert (out / t["task"] / "model.npz").is_file()
    assert "not run (interrupted)" in stdout
    # the worker processes are gone with the cluster
    deadline = time.monotonic() + 30
    while _live_members(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _live_members(proc.pid) == []


def test_workers_ignore_sigint_also_when_replaced():
    """Ctrl-C is the batch's to handle: the first workers and their replacements ignore it."""
    from distributed import Client

    from keytraj.batch import _ignore_sigint_in_new_workers

    cluster = local_cluster(2)
    try:
        with Client(cluster) as c:
            _ignore_sigint_in_new_workers(c)

            def handler():
                return os.getpid(), signal.getsignal(signal.SIGINT) == signal.SIG_IGN

            first = c.run(handler)
            assert all(ignored for _, ignored in first.values()), first
            victim = next(iter(first.values()))[0]
            os.kill(victim, signal.SIGKILL)
            deadline = time.monotonic() + 120
            now = {}
            while time.monotonic() < deadline:
                time.sleep(0.2)
                try:                     # the dead worker may still be listed for a while
                    now = c.run(handler)
                except OSError:          # CommClosedError, from the dead worker's comm
                    continue
                if len(now) == 2 and victim not in {pid for pid, _ in now.values()}:
                    break
            assert len(now) == 2 and victim not in {pid for pid, _ in now.values()}
            assert all(ignored for _, ignored in now.values()), now
    finally:
        cluster.close()


def test_a_task_that_kills_its_workers_is_recorded_failed(tmp_path, monkeypatch):
    """Past ``allowed-failures`` worker deaths the scheduler gives up on the task: its row
    says so and its summary.json is written."""
    import dask
    from distributed import Client

    from keytraj import batch

    def die(spec, *args, **kwargs):     # pickled by value: the workers run this one
        os._exit(1)

    monkeypatch.setattr(batch, "learn_task", die)
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = local_cluster(1)
    try:
        with Client(cluster) as c:
            out = tmp_path / "out"
            rows = learn_many([write_broken(tmp_path / "doomed")], c, out_dir=out, retries=0)
    finally:
        cluster.close()
    assert rows[0]["status"] == "failed"
    assert rows[0]["error"] == ("worker died running this task (KilledWorker; out of "
                                "memory?)")
    summary = json.loads((out / "doomed" / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["error"] == rows[0]["error"]
