"""RunRecord.from_run: a keytraj.run.Run becomes what the report shows; the templates ship."""
import html
import re
from pathlib import Path

import numpy as np
import pytest

from keytraj.io import Demonstration
from keytraj.limits import apply_limits
from keytraj.report import RunRecord, render_report
from keytraj.run import Run

ROOT = Path(__file__).resolve().parents[2]


def _demos(small_set):
    return [Demonstration(time=t, data=X, columns=tuple(small_set.columns),
                          source=f"/data/set/X{m + 1}.csv", units="mm")
            for m, (t, X) in enumerate(zip(small_set.times, small_set.demonstrations))]


def _cells(text, table_id):
    """The text of every cell of the table, row by row, entities decoded once."""
    body = text.split(f'id="{table_id}"')[1].split("</table>")[0]
    return [[html.unescape(re.sub(r"<[^>]+>", "", c))
             for c in re.findall(r"<td[^>]*>(.*?)</td>", row)]
            for row in re.findall(r"<tr>(.*?)</tr>", body.split("<tbody>")[1])]


@pytest.fixture(scope="module")
def run(small_set, small_model):
    demos = _demos(small_set)
    est = small_model
    # a limit the learned trajectory exceeds, so that it is retimed
    speed = np.linalg.norm(np.gradient(est.trajectory_[:, :3], est.time_, axis=0), axis=1)
    limit = float(np.percentile(speed, 90))
    lim = apply_limits(est.time_, est.trajectory_, est.columns_, max_speed=limit,
                       retime=True, unit="mm")
    assert lim.retimed and lim.violations
    kept = [m for m in range(len(demos)) if m != 1]
    return Run(demonstrations=demos, sources=[d.source for d in demos], kept=kept,
               screening=None, method="keytraj", estimator=est, limits=lim,
               model=small_model, dropped=[1], units="mm")


def test_from_run_takes_every_field_of_the_run(run):
    rec = RunRecord.from_run(run, command="keytraj report a b", warnings=("w1", "w2"),
                             options={"max_speed": 3.0, "output": Path("r.html")})
    assert rec.model is run.model and rec.estimator is run.estimator
    assert rec.demos == run.demonstrations and rec.kept == run.kept
    assert rec.screening is None and rec.method == "keytraj" and rec.comparison is None
    assert rec.result_time is run.limits.time and rec.result_trajectory is run.limits.trajectory
    assert rec.limits == {"max_speed": run.limits.max_speed, "max_acc": None, "unit": "mm",
                          "violations": run.limits.violations, "retimed": True}
    assert rec.warnings == ["w1", "w2"] and rec.command == "keytraj report a b"


def test_the_report_of_a_run_shows_what_the_run_did(run):
    rec = RunRecord.from_run(run, command="keytraj report a b", warnings=["a <warning>"],
                             options={"output": Path("r.html")})
    text = render_report(rec)
    used = [row[-1] for row in _cells(text, "inputs")]
    assert used == ["dropped by screening" if m == 1 else "learned from"
                    for m in range(len(run.demonstrations))]
    result = _cells(text, "result")[0]
    assert result[1] == str(run.time.size) and result[-1] == "yes (see Robot limits)"
    limits = text.split('id="limits"')[1].split("</section>")[0]
    listed = [html.unescape(v) for v in re.findall(r"<li>(.*?)</li>", limits)]
    assert listed == [str(v) for v in run.limits.violations]
    t = run.time
    assert (f"--retime: {t[-1] - t[0]:.2f} s instead of "
            f"{run.estimator.time_[-1] - run.estimator.time_[0]:.2f} s") in limits
    assert html.unescape(re.search(r'<pre id="command">(.*?)</pre>', text).group(1)) == \
        "keytraj report a b"
    assert "<li>a &lt;warning&gt;</li>" in text
    assert '<section id="screening"><h2>3. Screening</h2><p>Not run.</p>' in text


def test_without_limits_the_report_says_none_was_given(run):
    est = run.estimator
    plain = Run(**{**run.__dict__, "limits": apply_limits(est.time_, est.trajectory_)})
    text = render_report(RunRecord.from_run(plain))
    assert "No limit given" in text and 'id="violations"' not in text
    assert _cells(text, "result")[0][-1] == "no"


def test_the_templates_ship_in_the_wheel():
    """Every file of report/templates matches a package-data pattern of pyproject.toml."""
    import fnmatch

    tomllib = pytest.importorskip("tomllib", reason="tomllib is in the standard library "
                                  "from Python 3.11")
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    patterns = cfg["tool"]["setuptools"]["package-data"]["keytraj.report"]
    folder = ROOT / "src" / "keytraj" / "report"
    files = [p.relative_to(folder).as_posix() for p in (folder / "templates").rglob("*")
             if p.is_file()]
    assert "templates/report.html" in files
    assert [f for f in files if not any(fnmatch.fnmatch(f, p) for p in patterns)] == []
    assert any(d.startswith("jinja2") for d in cfg["project"]["dependencies"])
