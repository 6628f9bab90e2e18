"""What a new user meets first: inputs in any column order, missing files, the output
rate of irregular recordings, quiet defaults, Ctrl-C, the help text and the README."""
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from keytraj.cli import cli

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
TOOL_DEMOS = ROOT.parent / "shared" / "data" / "tool-demos"
PEG = Path(os.environ.get("KEYTRAJ_PEG_DATA", TOOL_DEMOS / "peg"))
CONTOUR = Path(os.environ.get("KEYTRAJ_CONTOUR_DATA", TOOL_DEMOS / "contour"))


def invoke(args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def _write(path, time, columns, data):
    header = ",".join(["t", *columns])
    np.savetxt(path, np.column_stack([time, data]), delimiter=",", header=header, comments="")
    return path


def _figure_eight(n=400, k=0):
    t = np.arange(n) / 100.0
    s = t / t[-1]
    xy = np.column_stack([60 * np.sin(2 * np.pi * s) + k, 30 * np.sin(4 * np.pi * s)])
    return t, xy


# ------------------------------------------------------------------------- inputs
def test_the_same_columns_in_any_order_are_matched_by_name(tmp_path):
    files = []
    for k, order in enumerate([(0, 1), (1, 0), (0, 1)]):
        t, xy = _figure_eight(k=k)
        files.append(_write(tmp_path / f"d{k}.csv", t, [("x", "y")[i] for i in order],
                            xy[:, order]))
    res = invoke(["learn", *files, "-o", tmp_path / "any.csv", "-q"])
    assert res.exit_code == 0, res.output
    # the second file's columns are read by name: the same result as if it were written
    # in the first file's order
    t, xy = _figure_eight(k=1)
    _write(files[1], t, ("x", "y"), xy)
    res = invoke(["learn", *files, "-o", tmp_path / "same.csv", "-q"])
    assert res.exit_code == 0, res.output
    a = np.loadtxt(tmp_path / "any.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(tmp_path / "same.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(a, b)
    assert (tmp_path / "any.csv").read_text().splitlines()[0] == "t,x,y"
    # --columns picks by name too, in the order asked for
    res = invoke(["learn", *files, "-o", tmp_path / "yx.csv", "--columns", "y,x", "-q"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "yx.csv").read_text().splitlines()[0] == "t,y,x"


def test_other_columns_are_still_refused(tmp_path):
    t, xy = _figure_eight()
    a = _write(tmp_path / "a.csv", t, ("x", "y"), xy)
    b = _write(tmp_path / "b.csv", t, ("x", "z"), xy)
    res = invoke(["learn", a, b, "-o", tmp_path / "o.csv"])
    assert res.exit_code == 2
    assert re.fullmatch(r"keytraj: error: \S*b\.csv: columns \(x, z\) differ from those of "
                        r"\S*a\.csv \(x, y\)\n", res.stderr)


@pytest.mark.parametrize("case", ["glob", "missing", "folder"])
def test_missing_inputs_and_folders_get_their_own_message(case, tmp_path):
    t, xy = _figure_eight()
    good = _write(tmp_path / "a.csv", t, ("x", "y"), xy)
    (tmp_path / "folder").mkdir()
    given, expected = {
        "glob": ([tmp_path / "nothere" / "*.csv"], "matches no file"),
        "missing": ([good, tmp_path / "b.csv"], "no such file"),
        "folder": ([tmp_path / "folder", good], "is a directory"),
    }[case]
    res = invoke(["learn", *given, "-o", tmp_path / "o.csv"])
    assert res.exit_code == 2
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and expected in lines[0], res.stderr
    assert str(given[0] if case != "missing" else given[1]) in lines[0]
    assert "need at least 2" not in res.stderr
    assert not (tmp_path / "o.csv").exists()


def _quaternion_files(tmp_path, pitch_deg=88.0):
    """Three tool-pose recordings (x, y, z, qw, qx, qy, qz) pitched near gimbal lock."""
    files = []
    for k in range(3):
        t, xy = _figure_eight(k=k)
        pitch = np.deg2rad(pitch_deg) * np.ones_like(t)
        q = np.column_stack([np.cos(pitch / 2), np.zeros_like(t), np.sin(pitch / 2),
                             np.zeros_like(t)])
        data = np.column_stack([xy, np.zeros_like(t), q])
        files.append(_write(tmp_path / f"q{k}.csv", t, ("x", "y", "z", "qw", "qx", "qy", "qz"),
                            data))
    return files


def test_no_orientation_warning_for_columns_that_are_not_learned(tmp_path):
    files = _quaternion_files(tmp_path)
    res = invoke(["learn", *files, "-o", tmp_path / "all.csv", "-q"])
    assert res.exit_code == 0, res.output
    assert res.stderr.count("gimbal lock") == 3    # learned: one line per file
    res = invoke(["learn", *files, "-o", tmp_path / "xyz.csv", "--columns", "x,y,z", "-q"])
    assert res.exit_code == 0, res.output
    assert "gimbal" not in res.stderr and "pitch" not in res.stderr


# ------------------------------------------------------------------- output rate
def _bursty_time(n, burst=8, inner=0.0003, gap=0.0046):
    """Time stamps of a tracker that sends ``burst`` samples ``inner`` s apart, then
    waits ``gap`` s: median step ``inner``, real rate burst / ((burst-1) inner + gap)."""
    steps = np.tile(np.r_[np.full(burst - 1, inner), gap], n // burst + 1)[:n - 1]
    return np.concatenate([[0.0], np.cumsum(steps)])


def test_output_rate_of_bursty_recordings_is_their_real_rate(tmp_path):
    files = []
    for k in range(3):
        t = _bursty_time(2400)
        s = t / t[-1]
        xy = np.column_stack([60 * np.sin(2 * np.pi * s) + k, 30 * np.sin(4 * np.pi * s)])
        files.append(_write(tmp_path / f"b{k}.csv", t, ("x", "y"), xy))
    real = (2400 - 1) / t[-1]            # samples over duration, about 1180 Hz
    assert 1.0 / np.median(np.diff(t)) > 3000   # the median step's rate is far off
    res = invoke(["learn", *files, "-o", tmp_path / "o.csv", "-q"])
    assert res.exit_code == 0, res.output
    out = np.loadtxt(tmp_path / "o.csv", delimiter=",", skiprows=1)
    rate = 1.0 / np.mean(np.diff(out[:, 0]))
    assert abs(rate - real) / real < 1e-3
    # about as many samples as a recording: its duration at its own rate
    assert abs(out.shape[0] - 2400) / 2400 < 0.02
    assert "warning" not in res.stderr


def test_recordings_at_very_different_rates_are_warned_about(tmp_path):
    files = []
    for k, rate in enumerate([100.0, 100.0, 400.0]):
        t = np.arange(int(4 * rate)) / rate
        s = t / t[-1]
        xy = np.column_stack([60 * np.sin(2 * np.pi * s) + k, 30 * np.sin(4 * np.pi * s)])
        files.append(_write(tmp_path / f"r{k}.csv", t, ("x", "y"), xy))
    res = invoke(["learn", *files, "-o", tmp_path / "o.csv", "-q"])
    assert res.exit_code == 0, res.output
    lines = [ln for ln in res.stderr.splitlines() if "rates differ" in ln]
    assert len(lines) == 1 and lines[0].startswith("keytraj: warning: ")
    assert "r2.csv" in lines[0] and "--rate" in lines[0]
    res = invoke(["learn", *files, "-o", tmp_path / "o.csv", "-q", "--rate", "200"])
    assert "rates differ" not in res.stderr      # the user chose the rate


@pytest.mark.skipif(not PEG.is_dir(), reason=f"real peg recordings not found at {PEG} "
                                             "(set KEYTRAJ_PEG_DATA)")
def test_peg_b_is_written_at_about_its_recording_rate(tmp_path):
    from keytraj.io import load_demonstrations

    files = sorted(PEG.glob("data_demo_b_*.dat"))
    demos = load_demonstrations(files)
    own = [(np.unique(d.time).size - 1) / (d.time.max() - d.time.min()) for d in demos]
    res = invoke(["learn", *files, "-o", tmp_path / "peg.csv", "--columns", "x,y,z", "-q"])
    assert res.exit_code == 0, res.output
    out = np.loadtxt(tmp_path / "peg.csv", delimiter=",", skiprows=1)
    rate = 1.0 / np.mean(np.diff(out[:, 0]))
    assert min(own) * 0.99 <= rate <= max(own) * 1.01       # 582-588 Hz, not 3333 Hz
    duration = np.mean([d.time.max() - d.time.min() for d in demos])
    assert abs(out.shape[0] / rate - duration) / duration < 0.15


# ----------------------------------------------------------------------- warnings
@pytest.mark.skipif(not CONTOUR.is_dir(), reason=f"real contour recordings not found at "
                                                 f"{CONTOUR} (set KEYTRAJ_CONTOUR_DATA)")
def test_learn_on_the_real_contour_set_prints_no_warning(tmp_path):
    files = sorted(CONTOUR.glob("data_demo_[c-f]_[12].dat"))
    res = invoke(["learn", *files, "-o", tmp_path / "c.csv", "--columns", "x,y,z", "-q"])
    assert res.exit_code == 0, res.output
    assert res.stderr == ""


def test_learn_on_the_demo_data_prints_no_warning(tmp_path):
    from keytraj.datasets import painting_panel, save_csv_set

    files = save_csv_set(painting_panel(random_state=3, duration_scale=0.3), tmp_path, "p")
    res = invoke(["learn", *files, "-o", tmp_path / "g.csv", "-q"])
    assert res.exit_code == 0, res.output
    assert res.stderr == ""


# ---------------------------------------------------------------------- Ctrl-C, help
def test_ctrl_c_exits_130_without_a_traceback(tmp_path):
    from keytraj.datasets import painting_panel, save_csv_set

    # a long task (several CPU seconds), interrupted once it has used 1.5 s of CPU: past
    # the imports (about 0.5 s), whatever the machine's load
    files = save_csv_set(painting_panel(random_state=4, duration_scale=2.0), tmp_path, "p")
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    proc = subprocess.Popen([sys.executable, "-m", "keytraj", "learn", *map(str, files),
                             "-o", str(tmp_path / "o.csv")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    while proc.poll() is None and _cpu_seconds(proc.pid) < 1.5:
        time.sleep(0.05)
    assert proc.poll() is None, "the task ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, (out, err)
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1] == "keytraj: interrupted"
    assert not (tmp_path / "o.csv").exists()


def _cpu_seconds(pid):
    """User + system CPU time of a running process (Linux /proc), 0 once it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_top_level_help_summaries_are_whole_sentences():
    res = invoke(["--help"])
    listed = re.findall(r"^  (\w+)\s+(.*)$", res.stdout.split("Commands:")[1], flags=re.M)
    assert {name for name, _ in listed} == set(cli.commands)
    for name, summary in listed:
        assert summary.endswith(".") and not summary.endswith("..."), (name, summary)
        assert summary.count("(") == summary.count(")"), (name, summary)


# ------------------------------------------------------------------------- README
def _readme_block(after):
    """The first fenced block after the heading ``after``."""
    text = README.read_text()
    return re.search(r"```\w*\n(.*?)```", text[text.index(after):], flags=re.S).group(1)


@pytest.mark.slow
def test_readme_quick_start_and_python_example_run_in_a_fresh_folder(tmp_path):
    """The README's first command (after its install step) and its Python example, as a
    newcomer runs them, in an empty folder: the outputs they document exist."""
    quick = _readme_block("## Quick start").strip()
    assert quick.endswith("keytraj demo")
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    proc = subprocess.run([sys.executable, "-m", "keytraj", "demo"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stderr
    demo = tmp_path / "keytraj-demo"
    for name in ("panel", "nonplanar"):
        assert len(list((demo / name).glob("*.csv"))) >= 5
        assert (demo / f"{name}_generalized.csv").is_file()
    assert "keytraj-demo/panel/" in README.read_text()     # the README says where
    example = re.search(r"```python\n(.*?)```", README.read_text(), flags=re.S).group(1)
    proc = subprocess.run([sys.executable, "-c", example], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "model.npz").is_file()


@pytest.mark.parametrize("command", sorted(cli.commands))
def test_help_reads_as_printed(command):
    """Every command's --help shows a percent sign as one (no "%%" of a format string)."""
    res = invoke([command, "--help"])
    assert res.exit_code == 0, res.output
    assert "%%" not in res.output
