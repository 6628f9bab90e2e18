"""Helpers of the batch and limits tests: task folders, metre data, and a Ctrl-C."""
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np

SRC = str(Path(__file__).resolve().parents[1] / "src")


def write_tasks(root, seeds):
    """One small task folder per seed (3 synthetic painting demonstrations each)."""
    from keytraj.datasets import painting_panel, save_csv_set

    good = []
    for k, seed in enumerate(seeds):
        s = painting_panel(n_subjects=1, demos_per_subject=3, duration_scale=0.25,
                           random_state=seed)
        d = Path(root) / f"task{k}"
        d.mkdir(parents=True)
        save_csv_set(s, d, "demo")
        good.append(d)
    return good


def write_broken(folder):
    """A task whose files cannot be learned from (too short; not a table)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "a.csv").write_text("t,x,y\n0,1,2\n0.01,1,2\n")
    (folder / "b.csv").write_text("this is not a table\n")
    return folder


def copies(good, folder, n):
    """``n`` task folders ``t0..`` in ``folder``, copies of the ``good`` ones in turn."""
    out = []
    for k in range(n):
        d = Path(folder) / f"t{k}"
        d.mkdir(parents=True)
        for f in sorted(good[k % len(good)].iterdir()):
            (d / f.name).write_bytes(f.read_bytes())
        out.append(d)
    return out


def interrupt_after_the_first_task(argv, out, dirs, timeout=300):
    """Run ``argv`` in a new session; SIGINT its process group (a terminal's Ctrl-C) once
    a task of ``dirs`` has its ``out/<task>/summary.json``. Return ``(proc, stdout,
    stderr)`` after it ended."""
    env = dict(os.environ, PYTHONPATH=SRC)
    # SIGINT at its default in the child: a test run started in the background (`&` in a
    # script) ignores it, and an ignored SIGINT stays ignored in every process below
    proc = subprocess.Popen([str(a) for a in argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if any((Path(out) / d.name / "summary.json").is_file() for d in dirs):
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=timeout)
    return proc, stdout, stderr


def metre_demos(folder, seed=5):
    """Three synthetic demonstrations as CSV files of positions in metres (t, x, y, z)."""
    from keytraj.datasets import painting_panel

    s = painting_panel(n_subjects=1, demos_per_subject=3, duration_scale=0.25,
                       random_state=seed)
    files = []
    for k, (X, t) in enumerate(zip(s.demonstrations, s.times)):
        p = Path(folder) / f"d{k}.csv"
        rows = np.column_stack([t, X[:, :3] / 1000.0])           # mm -> m
        p.write_text("t,x,y,z\n" + "".join(",".join(repr(float(v)) for v in r) + "\n"
                                           for r in rows))
        files.append(str(p))
    return files
