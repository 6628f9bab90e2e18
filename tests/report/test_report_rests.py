"""The stops (``rests_``) as a user sees them: ``keytraj learn``'s JSON output, its
summary, the saved model and the HTML report (its table and the figures' markers).

The data are a pick-and-place whose truth is known (:func:`keytraj.datasets.pick_and_place`:
every demonstrator rests at the grasp and at the release), written to CSV files and
learned through the command line, as a user would.
"""
import json
import re

import numpy as np
import pytest

from .test_report import _run


@pytest.fixture(scope="module")
def pick_run(tmp_path_factory):
    from keytraj.datasets import pick_and_place, save_csv_set

    folder = tmp_path_factory.mktemp("rests")
    s = pick_and_place(random_state=0, demos_per_subject=2)
    files = [str(f) for f in save_csv_set(s, folder, "pick")]
    out, model, html = folder / "gen.json", folder / "model.npz", folder / "report.html"
    result = _run(["learn", *files, "-o", str(out), "--model", str(model),
                   "--report", str(html)])
    return {"set": s, "files": files, "json": json.loads(out.read_text()),
            "model": model, "html": html, "result": result}


def _samples(doc):
    cols = doc["columns"]
    X = np.array([[row[c] for c in cols] for row in doc["samples"]], dtype=float)
    return X[:, 0], X[:, 1:], cols[1:]


def test_learn_json_lists_every_stop_and_the_trajectory_holds_still_there(pick_run):
    s, doc = pick_run["set"], pick_run["json"]
    rests = doc["metadata"]["rests"]
    assert len(rests) == len(s.rests)          # the grasp and the release
    t, X, cols = _samples(doc)
    for truth, r in zip(s.rests, rests):
        assert set(r) == {"time", "duration", "end", "position", "n_demonstrations", "held"}
        assert r["end"] == pytest.approx(r["time"] + r["duration"])
        assert r["n_demonstrations"] > len(s) / 2
        assert r["held"] == cols                # positions and orientation
        # the tolerance on the duration, the truth's median hold
        assert abs(r["duration"] / truth.median_duration - 1.0) <= 0.2
        held = (t >= r["time"] + 1e-9) & (t <= r["end"] - 1e-9)
        assert held.sum() >= 0.9 * r["duration"] * (t.size - 1) / (t[-1] - t[0])
        # every column of the written file is the held pose during the stop
        pose = np.array([r["position"][c] for c in cols])
        np.testing.assert_allclose(X[held], np.broadcast_to(pose, X[held].shape),
                                   rtol=1e-9, atol=1e-9 * np.abs(pose).max())
        # at the place the demonstrators grasp (within their own spread, mm)
        assert np.linalg.norm(pose[:3] - truth.position) < 2.0


def test_learn_json_carries_the_saved_models_tube(pick_run):
    """The metadata's "std" is the model's std_ on its learned time axis."""
    from keytraj import TrajectoryLearner

    std = pick_run["json"]["metadata"]["std"]
    model = TrajectoryLearner.load(pick_run["model"])
    assert std["columns"] == list(model.columns_)
    np.testing.assert_array_equal(np.array(std["time"]), model.time_)
    np.testing.assert_array_equal(np.array(std["values"]), model.std_)
    assert np.all(np.array(std["values"]) >= 0)


def test_json_stops_are_the_saved_models_and_the_summary_names_them(pick_run):
    from keytraj import TrajectoryLearner

    model = TrajectoryLearner.load(pick_run["model"])
    rests = pick_run["json"]["metadata"]["rests"]
    assert [r.as_dict(model.columns_) for r in model.rests_] == rests
    line = [ln for ln in pick_run["result"].stdout.splitlines() if ln.startswith("stops:")]
    assert len(line) == 1 and line[0].startswith(f"stops: {len(rests)} (")
    for r in rests:
        assert f"{r['time']:.2f} s for {r['duration']:.2f} s" in line[0]


def test_report_table_matches_the_json(pick_run):
    import html as _html

    text = pick_run["html"].read_text(encoding="utf-8")
    table = text.split('id="rests-table"')[1].split("</table>")[0]
    rows = re.findall(r"<tr>(.*?)</tr>", table.split("<tbody>")[1], flags=re.S)
    rests = pick_run["json"]["metadata"]["rests"]
    assert len(rows) == len(rests)
    cols = pick_run["json"]["columns"][1:]
    for row, r in zip(rows, rests):
        values = [float(v) for v in re.findall(r'data-value="([^"]+)"', row)]
        want = [None, r["time"], r["duration"], r["end"]] + [r["position"][c] for c in cols]
        assert values[1:len(want)] == want[1:]      # repr round-trips the float
        cells = [_html.unescape(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", row)]
        assert cells[-2] == f"{r['n_demonstrations']} of {len(pick_run['files'])}"
        assert cells[-1] == ", ".join(r["held"])


def test_report_says_when_there_is_no_stop(tmp_path):
    from keytraj.datasets import pick_and_place
    from keytraj.io import Demonstration
    from keytraj.learner import TrajectoryLearner
    from keytraj.report import RunRecord, render_report

    s = pick_and_place(random_state=1, demos_per_subject=1)
    demos = [Demonstration(time=t, data=X, columns=tuple(s.columns), source=f"X{m}",
                           units="mm") for m, (t, X) in enumerate(zip(s.times,
                                                                      s.demonstrations))]
    for params, said in (({"rest_speed": 0.0}, "Rests were not"),
                         ({"preset": "paper"}, "Rests were not")):
        model = TrajectoryLearner(**params).fit(s.demonstrations, times=s.times,
                                                columns=s.columns)
        text = render_report(RunRecord(model=model, demos=demos))
        assert 'id="rests-table"' not in text and said in text


def test_report_figures_mark_the_stops(browser, pick_run):
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    page.set_default_timeout(240_000)
    page.goto(pick_run["html"].resolve().as_uri(), timeout=240_000)
    page.wait_for_function("document.getElementById('fig-dimensions') && "
                           "document.getElementById('fig-dimensions').layout", timeout=120_000)
    rests = pick_run["json"]["metadata"]["rests"]
    shapes = page.evaluate("document.getElementById('fig-dimensions').layout.shapes"
                           ".map(s => [s.x0, s.x1])")
    D = len(pick_run["json"]["columns"]) - 1
    assert len(shapes) == D * len(rests)        # one span per stop in every panel
    assert sorted({tuple(s) for s in shapes}) == sorted((r["time"], r["end"]) for r in rests)
    marker = page.evaluate("document.getElementById('fig-trajectory-3d').data"
                           ".filter(d => d.name === 'stops (shared rests)')"
                           ".map(d => [Array.from(d.x), Array.from(d.y), Array.from(d.z)])")
    assert len(marker) == 1
    cols = pick_run["json"]["columns"][1:4]
    want = np.array([[r["position"][c] for c in cols] for r in rests]).T
    np.testing.assert_allclose(np.array(marker[0]), want, rtol=1e-12)
    page.close()


def test_static_figures_mark_the_stops(pick_run):
    """The PNGs shown without JavaScript (and by ``keytraj learn --plot``) mark them too."""
    import matplotlib.pyplot as plt

    from keytraj import TrajectoryLearner
    from keytraj.report.plotting import dimensions_figure, generalized_figure

    model = TrajectoryLearner.load(pick_run["model"])
    fig = generalized_figure(model)
    stops = [ln for ln in fig.axes[0].get_lines() if ln.get_label() == "stops"]
    assert len(stops) == 1
    np.testing.assert_array_equal(stops[0].get_data_3d()[2],
                                  [r.position[2] for r in model.rests_])
    plt.close(fig)
    fig = dimensions_figure(model)
    for ax in fig.axes:
        spans = [p for p in ax.patches if p.get_facecolor()[:3] == pytest.approx(
            (0.839, 0.153, 0.157), abs=1e-3)]                # tab:red
        xs = sorted((p.get_x(), p.get_x() + p.get_width()) for p in spans)
        np.testing.assert_allclose(xs, [(r.time, r.end) for r in model.rests_])
    plt.close(fig)
