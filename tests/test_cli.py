"""The command line: learning from CSV files, and one-line errors with exit status 2."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from keytraj.cli import cli


@pytest.fixture(scope="module")
def csv_files(tmp_path_factory):
    from keytraj.datasets import painting_panel, save_csv_set

    s = painting_panel(n_subjects=2, demos_per_subject=2, duration_scale=0.3, random_state=5)
    folder = tmp_path_factory.mktemp("demos")
    return [str(p) for p in save_csv_set(s, folder, "panel")]


def run(args):
    runner = CliRunner()
    return runner.invoke(cli, args, catch_exceptions=False)


def test_learn_writes_csv_with_t_first(csv_files, tmp_path):
    out = tmp_path / "gen.csv"
    res = run(["learn", *csv_files, "-o", str(out), "--model", str(tmp_path / "m.npz")])
    assert res.exit_code == 0, res.output
    header = out.read_text().splitlines()[0].split(",")
    assert header == ["t", "x", "y", "z", "roll", "pitch", "yaw"]
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert np.allclose(np.diff(data[:, 0]), 0.01, atol=1e-6)
    lengths = [len(Path(f).read_text().splitlines()) - 1 for f in csv_files]
    assert abs(data.shape[0] - np.mean(lengths)) / np.mean(lengths) < 0.1
    assert (tmp_path / "m.npz").is_file()


def test_learn_without_time_column_uses_rate(tmp_path):
    rng = np.random.default_rng(0)
    files = []
    for i in range(3):
        t = np.linspace(0, 1, 400)
        x = np.column_stack([np.sin(2 * np.pi * t) * 10, t * 20]) + rng.normal(0, 0.05, (400, 2))
        p = tmp_path / f"d{i}.csv"
        np.savetxt(p, x, delimiter=",", header="a,b", comments="")
        files.append(str(p))
    out = tmp_path / "g.csv"
    res = run(["learn", *files, "-o", str(out), "--rate", "200", "-q"])
    assert res.exit_code == 0, res.output
    lines = out.read_text().splitlines()
    assert lines[0] == "t,a,b"
    t = np.loadtxt(out, delimiter=",", skiprows=1)[:, 0]
    assert np.allclose(np.diff(t), 1 / 200, atol=1e-6)


def _bad(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


@pytest.mark.parametrize("case", ["missing", "empty", "no_header", "header_only",
                                  "non_numeric", "one_demo", "different_columns", "backwards",
                                  "inf", "short", "directory", "constant_t", "time_glitch"])
def test_bad_input_exit_2_one_line_and_output_untouched(case, csv_files, tmp_path):
    good = csv_files[0]
    if case == "missing":
        files, culprit = [str(tmp_path / "nope.csv"), good], "nope.csv"
    elif case == "empty":
        files, culprit = [_bad(tmp_path, "empty.csv", ""), good], "empty.csv"
    elif case == "header_only":
        files, culprit = [_bad(tmp_path, "ho.csv", "t,x,y,z,roll,pitch,yaw\n"), good], "ho.csv"
    elif case == "constant_t":
        body = "t,x\n" + "".join(f"0.5,{i}\n" for i in range(30))
        files, culprit = [_bad(tmp_path, "ct.csv", body), good], "ct.csv"
    elif case == "time_glitch":
        body = "t,x\n" + "".join(f"{i / 100},{i}\n" for i in range(30)) + "1e9,30\n"
        files, culprit = [_bad(tmp_path, "tg.csv", body), good], "tg.csv"
    elif case == "no_header":
        files, culprit = [_bad(tmp_path, "nh.csv", "1,2\n3,4\n" * 20), good], "nh.csv"
    elif case == "non_numeric":
        body = "t,x\n" + "".join(f"{i / 100},{i}\n" for i in range(30)) + "0.3,abc\n"
        files, culprit = [_bad(tmp_path, "nn.csv", body), good], "nn.csv"
    elif case == "one_demo":
        files, culprit = [good], "2 demonstrations"
    elif case == "different_columns":
        body = "t,a,b\n" + "".join(f"{i / 100},{i},{i}\n" for i in range(100))
        files, culprit = [good, _bad(tmp_path, "dc.csv", body)], "dc.csv"
    elif case == "backwards":
        body = "t,x\n" + "".join(f"{(i if i != 50 else 10) / 100},{i}\n" for i in range(100))
        files, culprit = [_bad(tmp_path, "bw.csv", body), good], "bw.csv"
    elif case == "inf":
        body = "t,x\n" + "".join(f"{i / 100},{'inf' if i == 7 else i}\n" for i in range(100))
        files, culprit = [_bad(tmp_path, "inf.csv", body), good], "inf.csv"
    elif case == "short":
        files, culprit = [_bad(tmp_path, "s.csv", "t,x\n0,1\n0.01,2\n"), good], "s.csv"
    else:
        d = tmp_path / "adir.csv"
        d.mkdir()
        files, culprit = [str(d), good], "adir.csv"
    out = tmp_path / "out.csv"
    out.write_text("precious\n")
    proc = subprocess.run([sys.executable, "-m", "keytraj", "learn", *files, "-o", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    err = proc.stderr.strip().splitlines()
    errors = [e for e in err if e.startswith("keytraj: error:")]
    assert len(errors) == 1, proc.stderr
    # nothing else but adapted-default warnings
    assert all(e.startswith(("keytraj: error:", "keytraj: warning:")) for e in err), err
    assert culprit in errors[0]
    assert "Traceback" not in proc.stderr
    assert out.read_text() == "precious\n"


def test_usage_errors_exit_2():
    res = CliRunner().invoke(cli, ["learn"])
    assert res.exit_code == 2
    res = CliRunner().invoke(cli, ["nonsense"])
    assert res.exit_code == 2


def test_python_dash_m_and_help():
    proc = subprocess.run([sys.executable, "-m", "keytraj", "--help"], capture_output=True,
                          text=True)
    assert proc.returncode == 0
    for command in ("learn", "demo"):
        assert command in proc.stdout


def test_demo_quick_writes_csvs(tmp_path):
    res = run(["demo", "--out", str(tmp_path / "d"), "--quick"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "d" / "panel_generalized.csv").is_file()
    assert (tmp_path / "d" / "nonplanar_generalized.csv").is_file()
    # 4 subjects are written; the jerky subject 4 is screened out, as in the paper
    assert len(list((tmp_path / "d" / "panel").glob("*.csv"))) == 16
    assert "inconsistent demonstrators: subject 4" in res.output
    assert "learning from the other 12 demonstrations" in res.output
    assert "corner errors" in res.output
    assert "cumulative eq. (8)" in res.output and "CPU times" in res.output


def test_version_option():
    from keytraj import __version__

    result = CliRunner().invoke(cli, ["--version"])
    assert result.exit_code == 0
    assert result.output.strip() == f"keytraj, version {__version__}"


def test_every_subcommand_help_has_an_example():
    for name in cli.commands:
        result = CliRunner().invoke(cli, [name, "--help"])
        assert result.exit_code == 0, name
        example = result.output.split("Example:")
        assert len(example) == 2, f"keytraj {name} --help has no example"
        assert example[1].strip().startswith(f"keytraj {name}"), name


def test_package_imports_have_no_cycle():
    """No module of keytraj imports one that imports it back, even lazily (inside a
    function): the CLI and the demo, the learner and model_io, depend one way."""
    import ast
    import graphlib

    root = Path(__file__).resolve().parents[1] / "src" / "keytraj"
    mods = {}
    for p in root.rglob("*.py"):
        parts = list(p.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = p
    graph = {}
    for name, p in mods.items():
        pkg = name.split(".") if p.name == "__init__.py" else name.split(".")[:-1]
        deps = set()
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = ".".join(pkg[:len(pkg) - node.level + 1]
                                + ([node.module] if node.module else []))
                subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in mods]
                deps.update(subs)
                if base in mods and len(subs) < len(node.names):
                    deps.add(base)
        graph[name] = deps
    assert graph["keytraj.demo"] and "keytraj.cli" not in graph["keytraj.demo"]
    assert "keytraj.learner" not in graph["keytraj.model_io"]
    graphlib.TopologicalSorter(graph).prepare()  # raises CycleError on any cycle


def test_the_command_line_module_holds_no_numpy():
    """``import keytraj.cli`` (what ``keytraj --help`` pays) imports neither NumPy nor
    any stage module: each command imports the library it calls when it runs."""
    import json
    import subprocess
    import sys

    code = ("import json, sys, keytraj.cli; "
            "print(json.dumps(sorted(m for m in sys.modules "
            "if m == 'numpy' or m.startswith('keytraj.'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    loaded = json.loads(out)
    assert "numpy" not in loaded
    assert not {"keytraj.learner", "keytraj.hmm", "keytraj.dtw", "keytraj.spline"} & set(loaded)


def test_progress_goes_to_stderr_only(monkeypatch, tmp_path):
    import json

    import keytraj.cli as cli_module
    from keytraj.datasets import painting_panel, save_csv_set

    files = [str(f) for f in save_csv_set(painting_panel(random_state=2, duration_scale=0.1),
                                          tmp_path, "p")]
    monkeypatch.setattr(cli_module, "progress_wanted", lambda quiet=False: not quiet)
    result = CliRunner().invoke(cli, ["screen", *files, "--json"])
    assert result.exit_code == 0, result.output
    json.loads(result.stdout)  # nothing but the JSON on stdout
    assert "reading" in result.stderr  # the bar over the files


def test_progress_only_on_a_terminal_and_never_with_quiet(monkeypatch):
    import io

    import keytraj.cli as cli_module

    class Tty(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr(cli_module.sys, "stderr", Tty())
    assert cli_module.progress_wanted() and not cli_module.progress_wanted(quiet=True)
    monkeypatch.setattr(cli_module.sys, "stderr", io.StringIO())
    assert not cli_module.progress_wanted()
