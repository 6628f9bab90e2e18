"""keytraj.batch without Dask (``client=False``): the content hash, re-runs and skips, rows
and the final table. The same task function runs on every worker (tests/test_batch.py)."""
import json
import shutil

import numpy as np
import pytest

from keytraj.batch import (ROW_FIELDS, TaskSpec, format_table, learn_many, learn_task,
                           task_files, task_hash)

from batch_helpers import write_broken, write_tasks


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    """One small task folder of 3 synthetic demonstrations."""
    return write_tasks(tmp_path_factory.mktemp("tasks"), [3])[0]


# ------------------------------------------------------------------ content hash
def test_hash_covers_the_file_names(good, tmp_path):
    files = task_files(good)
    h = task_hash(files, {})
    # the same bytes under another name: a renamed file is a changed task
    renamed = tmp_path / "renamed"
    renamed.mkdir()
    copies = []
    for k, f in enumerate(files):
        dst = renamed / (f.name if k else "other.csv")
        shutil.copy(f, dst)
        copies.append(dst)
    assert h != task_hash(copies, {})
    # the same names and bytes in another folder: the same task
    moved = tmp_path / "moved"
    shutil.copytree(good, moved)
    assert h == task_hash(task_files(moved), {})
    # the order of the files counts, and the name is not a byte of the content
    assert h != task_hash(files[::-1], {})
    a, b = tmp_path / "ab", tmp_path / "a"
    a.write_bytes(b"x")
    b.write_bytes(b"bx")
    assert task_hash([a], {}) != task_hash([b], {})


def test_hash_of_a_bag_folder_covers_its_file_names(tmp_path):
    bag = tmp_path / "run1"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("m")
    (bag / "run1_0.db3").write_bytes(b"data")
    h = task_hash([bag], {})
    (bag / "run1_0.db3").rename(bag / "run1_1.db3")
    assert task_hash([bag], {}) != h
    (bag / "run1_1.db3").write_bytes(b"datb")
    assert task_hash([bag], {}) not in (h,)


def test_hash_covers_options_and_version(good, monkeypatch):
    import keytraj

    files = task_files(good)
    h = task_hash(files, {"a": 1, "b": 2})
    assert h == task_hash(files, {"b": 2, "a": 1})        # sorted keys
    assert h != task_hash(files, {"a": 1, "b": 3})
    assert len(h) == 64 and int(h, 16) >= 0
    monkeypatch.setattr(keytraj, "__version__", "0.0.0-other")
    assert h != task_hash(files, {"a": 1, "b": 2})


def test_task_files(tmp_path):
    for name in ("b.CSV", "a.dat", ".hidden.csv", "notes.md", "c.npz", "d.c3d", "e.bag",
                 "f.TXT"):
        (tmp_path / name).write_text("x")
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("m")
    (tmp_path / "plain").mkdir()
    (tmp_path / "plain" / "g.csv").write_text("x")
    assert [p.name for p in task_files(tmp_path)] == ["a.dat", "b.CSV", "bag", "c.npz",
                                                       "d.c3d", "e.bag", "f.TXT"]


# ------------------------------------------------------------- re-runs and skips
def test_unchanged_task_is_skipped_and_a_renamed_file_is_relearned(good, tmp_path):
    task = tmp_path / "task0"
    shutil.copytree(good, task)
    out = tmp_path / "out"
    first = learn_many([task], False, out_dir=out)
    assert [r["status"] for r in first] == ["ok"]
    again = learn_many([task], False, out_dir=out)
    assert again[0]["status"] == "skipped"
    for key in ("frames", "n_demonstrations", "seconds", "warnings", "hash"):
        assert again[0][key] == first[0][key], key
    name = task_files(task)[0]
    name.rename(task / ("x" + name.name))
    renamed = learn_many([task], False, out_dir=out)
    assert renamed[0]["status"] == "ok" and renamed[0]["hash"] != first[0]["hash"]


@pytest.mark.parametrize("damage", ["trajectory.csv", "model.npz", "summary.json", "status",
                                    "hash"])
def test_a_task_is_skipped_only_with_all_its_outputs_and_an_ok_summary(good, tmp_path,
                                                                         damage):
    out = tmp_path / "out"
    first = learn_many([good], False, out_dir=out)[0]
    summary = out / "task0" / "summary.json"
    if damage == "summary.json":
        summary.write_text("{not json")
    elif damage in ("status", "hash"):
        doc = json.loads(summary.read_text())
        doc[damage] = "failed" if damage == "status" else "0" * 64
        summary.write_text(json.dumps(doc))
    else:
        (out / "task0" / damage).unlink()
    again = learn_many([good], False, out_dir=out)[0]
    assert again["status"] == "ok" and again["hash"] == first["hash"]
    assert (out / "task0" / "trajectory.csv").is_file()
    assert json.loads(summary.read_text())["status"] == "ok"


def test_failed_task_is_never_reported_as_skipped(tmp_path):
    bad = write_broken(tmp_path / "broken")
    out = tmp_path / "out"
    for _ in range(2):
        row = learn_many([bad], False, out_dir=out)[0]
        assert row["status"] == "failed", row
        assert row["error"] == (f"{bad / 'a.csv'}: too short to use: 2 valid samples (of 2), "
                                "need at least 10")
    summary = json.loads((out / "broken" / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["hash"] == row["hash"]
    assert json.loads((out / "batch.json").read_text())["tasks"][0]["status"] == "failed"


def test_force_relearns(good, tmp_path):
    out = tmp_path / "out"
    learn_many([good], False, out_dir=out)
    assert learn_many([good], False, out_dir=out, force=True)[0]["status"] == "ok"


# ----------------------------------------------------------------------- rows
def test_rows_without_an_output_folder_carry_the_result(good):
    row = learn_many([good], False)[0]
    assert row["status"] == "ok" and row["columns"] == ["x", "y", "z", "roll", "pitch", "yaw"]
    assert row["trajectory"].shape == (len(row["time"]), 6)
    assert row["frames"] == sum(np.loadtxt(f, delimiter=",", skiprows=1).shape[0]
                                for f in task_files(good))
    assert row["n_demonstrations"] == 3 and row["seconds"] > 0


def test_row_fields_and_batch_json(good, tmp_path):
    out = tmp_path / "out"
    rows = learn_many([good, write_broken(tmp_path / "broken")], False, out_dir=out)
    doc = json.loads((out / "batch.json").read_text())
    assert [list(t) for t in doc["tasks"]] == [list(ROW_FIELDS)] * 2
    assert [t["task"] for t in doc["tasks"]] == ["task0", "broken"]
    assert [t["status"] for t in doc["tasks"]] == [r["status"] for r in rows]


def test_task_names_are_made_unique(tmp_path):
    a = write_broken(tmp_path / "x" / "task")
    b = write_broken(tmp_path / "y" / "task")
    c = write_broken(tmp_path / "z" / "task")
    rows = learn_many([a, b, c], False, out_dir=tmp_path / "out")
    assert [r["task"] for r in rows] == ["task", "task-2", "task-3"]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["batch.json", "task",
                                                                     "task-2", "task-3"]


def test_too_few_files_and_a_missing_folder(tmp_path):
    one = tmp_path / "one"
    one.mkdir()
    (one / "a.csv").write_text("t,x\n0,1\n")
    row = learn_many([one], False)[0]
    assert row["status"] == "failed"
    assert row["error"] == f"{one}: needs at least 2 demonstration files, found 1"
    spec = TaskSpec(name="none", files=[], source="")
    row = learn_task(spec)
    assert row["error"] == "none: needs at least 2 demonstration files, found 0"
    assert learn_many([tmp_path / "missing"], False)[0]["n_demonstrations"] == 0


def test_errors_are_one_line_and_unexpected_ones_keep_a_traceback(good, tmp_path,
                                                                  monkeypatch):
    from keytraj import batch

    def boom(files, options):
        raise RuntimeError("deep\nproblem")

    monkeypatch.setattr(batch, "_load", boom)
    out = tmp_path / "out"
    row = learn_many([good], False, out_dir=out)[0]
    assert row["status"] == "failed" and row["error"] == "RuntimeError: deep"
    summary = json.loads((out / "task0" / "summary.json").read_text())
    assert "Traceback" in summary["traceback"] and "boom" in summary["traceback"]


@pytest.mark.parametrize("exc, text", [
    (MemoryError(), "out of memory"),
    (MemoryError("numpy array of 9 GiB"), "out of memory: numpy array of 9 GiB"),
    (ValueError("bad value\nsecond line"), "bad value"),
    (ValueError(""), "ValueError"),
    (RuntimeError("  spaced  "), "RuntimeError: spaced"),
    (KeyError(), "KeyError"),
    (OSError(28, "No space left on device"), "OSError: [Errno 28] No space left on device"),
])
def test_one_line(exc, text):
    from keytraj._validation import InputError
    from keytraj.batch import _one_line

    assert _one_line(exc) == text
    assert _one_line(InputError("is bad", path="a.csv")) == "a.csv: is bad"


def test_on_result_sees_every_row(tmp_path):
    seen = []
    rows = learn_many([write_broken(tmp_path / "a"), write_broken(tmp_path / "b")], False,
                      on_result=seen.append)
    assert seen == rows


# ----------------------------------------------------------------------- table
def test_format_table():
    rows = [
        {"task": "a" * 30, "status": "ok", "frames": 1234, "seconds": 1.234, "warnings": [],
         "error": None},
        {"task": "b", "status": "skipped", "frames": 7, "seconds": 0.0,
         "warnings": ["w1", "w2"], "error": None},
        {"task": "c", "status": "failed", "frames": 0, "seconds": 0.5, "warnings": ["w"],
         "error": "c/x.csv: bad"},
    ]
    assert format_table(rows).splitlines() == [
        "task                    status         frames  seconds  warnings / error",
        "aaaaaaaaaaaaaaaaaaaaaaa ok               1234     1.23",
        "b                       skipped             7     0.00  2 warning(s): w1",
        "c                       failed              0     0.50  c/x.csv: bad",
        "3 tasks: 1 learned, 1 skipped (unchanged), 1 failed",
        "FAILED: 1 of 3 tasks (c); the errors are in each task's summary.json",
    ]
    assert format_table(rows[:2]).splitlines()[-1] == \
        "2 tasks: 1 learned, 1 skipped (unchanged), 0 failed"
    many = [dict(rows[2], task=f"t{k}") for k in range(12)]
    assert format_table(many).splitlines()[-1] == (
        "FAILED: 12 of 12 tasks (t0, t1, t2, t3, t4, t5, t6, t7, t8, t9 and 2 more); the "
        "errors are in each task's summary.json")
    stopped = [rows[0], dict(rows[1], status="interrupted", frames=0)]
    assert format_table(stopped).splitlines()[-1] == (
        "2 tasks: 1 learned, 0 skipped (unchanged), 0 failed, 1 not run (interrupted)")


def test_exit_status():
    from keytraj.batch import exit_status

    assert exit_status([]) == 0
    assert exit_status([{"status": "ok"}, {"status": "skipped"}]) == 0
    assert exit_status([{"status": "ok"}, {"status": "failed"}]) == 1
    assert exit_status([{"status": "failed"}] * 3) == 1
    assert exit_status([{"status": "interrupted"}]) == 0


def test_hash_covers_rate_reader_options_and_learner_parameters(tmp_path):
    bad = write_broken(tmp_path / "broken")
    h = learn_many([bad], False)[0]["hash"]
    assert learn_many([bad], False)[0]["hash"] == h
    assert learn_many([bad], False, rate=50.0)[0]["hash"] != h
    assert learn_many([bad], False, load_options={"columns": "x"})[0]["hash"] != h
    assert learn_many([bad], False, smooth=0.9)[0]["hash"] != h
    spec = TaskSpec(name="given", files=task_files(bad), hash="f" * 64)
    assert learn_many([spec], False)[0]["hash"] == "f" * 64      # a given hash is kept


def test_a_data_error_keeps_no_traceback(tmp_path):
    out = tmp_path / "out"
    learn_many([write_broken(tmp_path / "broken")], False, out_dir=out)
    summary = json.loads((out / "broken" / "summary.json").read_text())
    assert summary["status"] == "failed" and "traceback" not in summary
    assert list(summary) == list(ROW_FIELDS)


def test_killed_and_interrupted_rows():
    from keytraj.batch import BatchInterrupted, _killed_row

    spec = TaskSpec(name="t", files=["a", "b"], source="src", hash="h")
    row = _killed_row(spec, RuntimeError("x"))
    assert row == {"task": "t", "status": "failed", "frames": 0, "n_demonstrations": 2,
                   "seconds": 0.0, "warnings": [], "error": "worker died running this task "
                   "(RuntimeError; out of memory?)", "hash": "h", "source": "src"}
    stop = BatchInterrupted([row, dict(row, status="interrupted")])
    assert isinstance(stop, KeyboardInterrupt)
    assert str(stop) == "interrupted: 1 of 2 tasks not run" and len(stop.rows) == 2


def test_a_task_finished_while_interrupting_is_kept(tmp_path):
    import os
    import time

    from keytraj.batch import _finished_meanwhile

    spec = TaskSpec(name="t", files=["a", "b"], hash="h")
    (tmp_path / "t").mkdir()
    summary = tmp_path / "t" / "summary.json"
    started = time.time()
    assert _finished_meanwhile(spec, tmp_path, started)["status"] == "interrupted"
    for status in ("ok", "failed"):
        summary.write_text(json.dumps({"task": "t", "status": status, "hash": "h",
                                       "frames": 7}))
        row = _finished_meanwhile(spec, tmp_path, started)
        assert row["status"] == status and row["frames"] == 7 and list(row) == list(ROW_FIELDS)
    summary.write_text(json.dumps({"task": "t", "status": "ok", "hash": "other"}))
    assert _finished_meanwhile(spec, tmp_path, started)["status"] == "interrupted"
    summary.write_text(json.dumps({"task": "t", "status": "ok", "hash": "h"}))
    os.utime(summary, (started - 10, started - 10))          # from an earlier run
    assert _finished_meanwhile(spec, tmp_path, started)["status"] == "interrupted"
    summary.write_text("{broken")
    assert _finished_meanwhile(spec, tmp_path, started)["status"] == "interrupted"
    assert _finished_meanwhile(spec, None, started)["status"] == "interrupted"


def test_sigint_ignored_only_inside_and_only_in_the_main_thread():
    import signal
    import threading

    from keytraj.batch import _sigint_ignored

    before = signal.getsignal(signal.SIGINT)
    with _sigint_ignored():
        assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    assert signal.getsignal(signal.SIGINT) == before
    with pytest.raises(RuntimeError):
        with _sigint_ignored():
            raise RuntimeError
    assert signal.getsignal(signal.SIGINT) == before
    errors = []

    def in_a_thread():
        try:
            with _sigint_ignored():
                pass
        except Exception as exc:          # signal.signal outside the main thread
            errors.append(exc)

    t = threading.Thread(target=in_a_thread)
    t.start()
    t.join()
    assert errors == []


def test_interrupt_in_the_serial_path_writes_batch_json(tmp_path, monkeypatch):
    from keytraj import batch
    from keytraj.batch import BatchInterrupted

    tasks = [write_broken(tmp_path / f"b{k}") for k in range(3)]
    real = batch.learn_task
    calls = []

    def second_is_interrupted(spec, *args, **kwargs):
        calls.append(spec.name)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(spec, *args, **kwargs)

    monkeypatch.setattr(batch, "learn_task", second_is_interrupted)
    out = tmp_path / "out"
    with pytest.raises(BatchInterrupted) as stop:
        learn_many(tasks, False, out_dir=out)
    assert [r["status"] for r in stop.value.rows] == ["failed", "interrupted", "interrupted"]
    table = json.loads((out / "batch.json").read_text())["tasks"]
    assert [t["status"] for t in table] == ["failed", "interrupted", "interrupted"]
    assert calls == ["b0", "b1"]


def test_seconds_are_rounded_to_milliseconds(tmp_path, monkeypatch):
    from keytraj import batch

    calls = []

    def clock():                         # the task's start, then its end
        calls.append(1)
        return 10.0 if len(calls) == 1 else 11.23456

    monkeypatch.setattr(batch._time, "perf_counter", clock)
    row = learn_task(TaskSpec(name="t", files=[]))
    assert row["seconds"] == 1.235
