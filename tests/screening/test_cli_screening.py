"""The screening parts of the CLI: reasons in the table, --json and
learn --drop-outliers; learn --repair-spikes; the shared-path warning of learn."""
import json
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from keytraj.cli import cli
from keytraj.datasets import faulty_panel, save_csv_set

from .cases import PEG_MISSING, peg_files


def invoke(args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def _faulty_csv_files(tmp_path_factory, kind, prefix, demos_per_subject, seed):
    """A severe ``kind`` faulty panel of 3 subjects as CSV files, and the bad one's path."""
    fs = faulty_panel(kind, "severe", n_subjects=3, demos_per_subject=demos_per_subject,
                      duration_scale=0.3, random_state=seed)
    folder = tmp_path_factory.mktemp(kind)
    files = [str(p) for p in save_csv_set(fs.set, folder, prefix)]
    return files, files[fs.bad[0]]


@pytest.fixture(scope="module")
def stopped(tmp_path_factory):
    """3 subjects x 2 demonstrations at natural length; one stops at 40 %."""
    return _faulty_csv_files(tmp_path_factory, "stopped", "stop", 2, seed=1)


@pytest.fixture(scope="module")
def glitchy(tmp_path_factory):
    return _faulty_csv_files(tmp_path_factory, "glitch", "gl", 1, seed=2)


def test_screen_json_reasons_keyed_by_the_paths_as_given(stopped, monkeypatch):
    files, bad = stopped
    folder = Path(files[0]).parent
    monkeypatch.chdir(folder)
    given = [Path(f).name for f in files]
    res = invoke(["screen", *given, "--json", "--input-units", "mm"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["outliers"] == [Path(bad).name]
    assert list(doc["reasons"]) == [Path(bad).name]
    assert any("path ends" in r and "mm" in r for r in doc["reasons"][Path(bad).name])
    assert set(doc["stats"]) == set(given)
    assert doc["stats"][given[0]]["position"]["jerk"]["p99"] > 0


def test_screen_table_lists_the_reasons(stopped):
    files, bad = stopped
    res = invoke(["screen", *files])
    assert res.exit_code == 0, res.output
    lines = res.stdout.splitlines()
    # the table names each file by its short name; the reasons by its whole path
    name = Path(bad).name
    assert sum(ln.split()[0] == name for ln in lines if ln.strip()) == 1
    assert any(ln.rstrip().endswith("OUTLIER") and ln.startswith(name + " ") for ln in lines)
    why = [ln for ln in lines if ln.startswith(f"  {bad}: ")]
    assert len(why) == 1 and "path length" in why[0]


def test_learn_drop_outliers_says_why(stopped, tmp_path):
    files, bad = stopped
    res = invoke(["learn", *files, "-o", tmp_path / "out.csv", "--drop-outliers", "-q",
                  "--plot", tmp_path / "figs"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "figs" / "fig10_screening.png").stat().st_size > 0  # flagged in red
    err = res.stderr.splitlines()
    assert any(ln.startswith("dropped as inconsistent") and bad in ln for ln in err)
    assert any(ln.startswith(f"  {bad}: ") and "path length" in ln for ln in err)


def test_learn_repair_spikes_warns_and_keeps_the_demonstration(glitchy, tmp_path):
    files, bad = glitchy
    out = tmp_path / "out.json"
    res = invoke(["learn", *files, "-o", out, "--repair-spikes", "--drop-outliers", "-q"])
    assert res.exit_code == 0, res.output
    warn = [ln for ln in res.stderr.splitlines() if "repaired tracking glitches" in ln]
    assert len(warn) == 1 and Path(bad).name in warn[0]
    assert json.loads(out.read_text())["metadata"]["sources"] == files  # nothing dropped
    # without the repair the glitch is reported by screen, but not as an outlier
    doc = json.loads(invoke(["screen", *files, "--json"]).stdout)
    assert doc["outliers"] == [] and list(doc["reasons"]) == [bad]
    assert doc["reasons"][bad][0].startswith("tracking glitch:")


def test_screen_plot_whiskers_reach_p1_and_p99(stopped, tmp_path, monkeypatch):
    from matplotlib.axes import Axes

    seen = []
    original = Axes.boxplot

    def spy(self, *args, **kwargs):
        seen.append(kwargs.get("whis"))
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Axes, "boxplot", spy)
    files, _ = stopped
    res = invoke(["screen", *files, "--plot", tmp_path / "box.png"])
    assert res.exit_code == 0, res.output
    assert seen == [(1, 99)] * 3 and (tmp_path / "box.png").stat().st_size > 0


def test_learn_warns_in_one_line_before_fitting_on_the_peg_set(monkeypatch, tmp_path):
    files = peg_files()
    if not files:
        pytest.skip(PEG_MISSING)
    import keytraj.baselines.methods

    def no_fit(*args, **kwargs):  # the warning must come before the (slow) fit
        raise click.ClickException("stopped before fitting")

    monkeypatch.setattr(keytraj.baselines.methods, "fit_method", no_fit)
    res = invoke(["learn", *files, "-o", tmp_path / "peg.csv", "--columns", "x,y,z"])
    assert "stopped before fitting" in res.stderr
    lines = [ln for ln in res.stderr.splitlines() if "do not share one path" in ln]
    assert len(lines) == 1
    named = {f"data_demo_a_{k}.dat" for k in range(1, 7)}
    assert all(n in lines[0] for n in named)
    assert "a_7" not in lines[0] and "data_demo_b" not in lines[0]


def test_screen_by_two_groups_on_the_peg_set_says_one_thing():
    """`keytraj screen peg/*.dat --group '_([ab])_'`: one warning that the groups cannot
    be compared but the demonstrations are still checked, and a table that lists what
    those checks flagged as such, not "nothing was flagged" then a list of outliers."""
    files = peg_files()
    if not files:
        pytest.skip(PEG_MISSING)
    res = invoke(["screen", *files, "--group", "_([ab])_"])
    assert res.exit_code == 0, res.output
    warns = [ln for ln in res.stderr.splitlines() if ln.startswith("keytraj: warning:")]
    assert len(warns) == 1 and "nothing was flagged" not in warns[0]
    assert "got 2 (a, b): no group is flagged for its motion" in warns[0]
    out = res.stdout.splitlines()
    flagged = [ln for ln in out if ln.startswith("flagged as inconsistent: ")]
    assert len(flagged) == 1 and flagged[0].endswith("(by the per-demonstration checks)")
    assert [Path(f).name for f in files if f"{Path(f).name}" in flagged[0]] == [
        f"data_demo_a_{k}.dat" for k in range(1, 7)]
    assert not any(ln.startswith("outliers:") for ln in out)
    assert any(ln.startswith("rule: ") and ln.endswith("not applied: 2 groups, it needs "
                                                       "at least 3") for ln in out)
