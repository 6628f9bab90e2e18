"""The HTML report (keytraj report / learn --report), checked in a real browser.

One report is made once per session from the built-in synthetic data, with the
comparison and the robot limits, and loaded in Debian's headless Chromium through
Playwright (pointed at the system browser, never a browser build of its own).
"""
import json
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from keytraj.cli import cli

METHODS = "keytraj,calinon"


def _run(args):
    result = CliRunner().invoke(cli, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return result


@pytest.fixture(scope="session")
def report_case(tmp_path_factory):
    """CSV files of the short built-in panel, their report, and the --json outputs."""
    from keytraj.datasets import painting_panel, save_csv_set

    folder = tmp_path_factory.mktemp("report")
    s = painting_panel(random_state=1, duration_scale=0.3)
    files = [str(f) for f in save_csv_set(s, folder, "panel")]
    html_path = folder / "report.html"
    _run(["report", *files, "-o", str(html_path), "--compare", "--methods", METHODS,
          "--max-speed", "300", "--retime", "-q"])
    screen_json = json.loads(_run(["screen", *files, "--json"]).stdout)
    compare_json = json.loads(_run(["compare", *files, "--json", "--methods", METHODS]).stdout)
    return {"files": files, "html": html_path, "screen": screen_json, "compare": compare_json}


@pytest.fixture(scope="session")
def loaded(browser, report_case):
    """The report opened once, with every request routed (and counted) and the console kept."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    console, requests = [], []
    page.on("console", lambda m: console.append((m.type, m.text)))
    page.on("pageerror", lambda e: console.append(("pageerror", str(e))))
    url = report_case["html"].resolve().as_uri()

    def route(r):
        requests.append(r.request.url)
        if r.request.url == url:
            r.continue_()
        else:
            r.abort()

    page.route("**/*", route)
    page.set_default_timeout(240_000)  # a contended machine parses 5 MB of script slowly
    page.goto(url, timeout=240_000)
    page.wait_for_function("document.querySelectorAll('.js-plotly-plot').length >= 8 && "
                           "document.querySelector('#fig-trajectory-3d canvas') !== null",
                           timeout=120_000)
    page.wait_for_timeout(1500)  # let WebGL draw the scene
    yield {"page": page, "console": console, "requests": requests, "url": url}
    page.close()


def test_report_is_one_file_under_10_mb(report_case):
    text = report_case["html"].read_text(encoding="utf-8")
    assert report_case["html"].stat().st_size < 10e6
    # everything inline: no external script, style sheet or image (images are data URIs)
    assert not re.search(r"<(script|img|link)[^>]+(src|href)=(?![\"']data:)", text)
    assert re.search(r"<img [^>]*src=\"data:image/png;base64,", text)
    assert "<section id=\"summary\">" in text and text.index("id=\"summary\"") < text.index(
        "id=\"trajectory\"") < text.index("id=\"screening\"") < text.index(
        "id=\"learned\"") < text.index("id=\"comparison\"") < text.index(
        "id=\"limits\"") < text.index("id=\"timings\"")


def test_no_console_error(loaded):
    errors = [(t, m) for t, m in loaded["console"] if t in ("error", "pageerror")]
    assert errors == []


def test_no_network_request(loaded):
    others = [u for u in loaded["requests"] if u != loaded["url"]]
    assert others == []
    assert loaded["requests"] == [loaded["url"]]  # the routing saw the page itself


def test_3d_plot_draws_pixels(loaded, tmp_path):
    from PIL import Image

    canvas = loaded["page"].locator("#fig-trajectory-3d canvas").first  # the WebGL scene
    shot = tmp_path / "scene.png"
    canvas.screenshot(path=str(shot))
    rgb = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    background = rgb[0, 0]
    differs = np.abs(rgb - background).sum(axis=2) > 60
    assert differs.mean() > 0.01, f"only {differs.mean():.4f} of the scene's pixels drawn"
    dark = rgb.sum(axis=2) < 150  # the black X_gen line
    assert dark.sum() > 200


def _values(page, table_id):
    return page.eval_on_selector_all(
        f"#{table_id} tbody tr",
        "rows => rows.map(r => Array.from(r.cells).map(c => "
        "c.dataset.value !== undefined ? Number(c.dataset.value) : (c.title || c.textContent)))")


def test_screening_table_matches_screen_json(loaded, report_case):
    rows = _values(loaded["page"], "screening-table")
    js = report_case["screen"]
    assert [r[0] for r in rows] == report_case["files"]  # the path, in the cell's title
    shown = loaded["page"].eval_on_selector_all("#screening-table tbody tr td:first-child",
                                                "cells => cells.map(c => c.textContent)")
    assert shown == [Path(f).name for f in report_case["files"]]
    crit = js["rule"]["criteria"]
    for r in rows:
        st = js["statistics"][r[0]]["position"]
        np.testing.assert_array_equal(
            r[2:5], [st["speed"]["median"], st["acceleration"]["median"],
                     st["jerk"]["median"]])
        np.testing.assert_array_equal(r[6:6 + len(crit)],
                                      [js["scores"][r[0]][c]["z"] for c in crit])
        assert (r[6 + len(crit)] == "flagged") == (r[0] in js["flagged"])


def test_comparison_table_matches_compare_json(loaded, report_case):
    rows = _values(loaded["page"], "comparison-table")
    cases = report_case["compare"]["cases"]
    assert [r[0] for r in rows] == cases[0]["names"]
    got = np.array([r[1:] for r in rows], dtype=float)
    want = np.array([c["cumulative"] for c in cases]).T
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_summary_without_javascript(browser, report_case):
    ctx = browser.new_context(java_script_enabled=False)
    page = ctx.new_page()
    page.goto(report_case["html"].resolve().as_uri(), timeout=240_000)
    assert page.locator("#summary").is_visible()
    text = page.locator("#summary").inner_text()
    assert "keytraj report" in page.locator("#command").inner_text()
    assert page.locator("#inputs tbody tr").count() == len(report_case["files"])
    from keytraj import __version__
    assert __version__ in text
    assert "JavaScript" in text  # the noscript note
    ctx.close()


# ----------------------------------------------------------------------------- no browser
def test_learn_report_records_every_warning(report_case, tmp_path):
    out = tmp_path / "run.html"
    result = CliRunner().invoke(cli, ["learn", *report_case["files"], "-o",
                                      str(tmp_path / "gen.csv"), "--report", str(out),
                                      "--q", "256"])
    assert result.exit_code == 0, result.output
    assert f"wrote {out}" in result.stdout
    shown = [ln.removeprefix("keytraj: warning: ") for ln in result.stderr.splitlines()
             if ln.startswith("keytraj: warning: ")]
    assert shown, "an explicit Q = 256 on the short panel is adapted with a warning"
    import html as _html

    text = out.read_text(encoding="utf-8")
    listed = [_html.unescape(m) for m in re.findall(r"<li>(.*?)</li>",
                                                    text.split('id="warnings"')[1]
                                                    .split("</ul>")[0])]
    assert listed == shown
    command = _html.unescape(re.search(r'<pre id="command">(.*?)</pre>', text).group(1))
    assert command.startswith("keytraj learn --output ")
    assert "--report" in command and command.endswith(report_case["files"][-1])


def test_report_folder_checked_before_fitting(report_case, tmp_path):
    result = CliRunner().invoke(cli, ["report", *report_case["files"][:2], "-o",
                                      str(tmp_path / "missing" / "r.html")])
    assert result.exit_code == 2
    assert result.stderr.strip().count("\n") == 0
    assert result.stderr.startswith("keytraj: error: ") and "does not exist" in result.stderr


def test_paper_size_report_under_10_mb(panel_set, panel_model):
    from keytraj.io import Demonstration
    from keytraj.report import RunRecord, render_report
    from keytraj.screening import screen

    demos = [Demonstration(time=t, data=X, columns=tuple(panel_set.columns),
                           source=f"X{m + 1}.csv", units="mm")
             for m, (t, X) in enumerate(zip(panel_set.times, panel_set.demonstrations))]
    assert sum(d.data.shape[0] for d in demos) > 60_000  # the paper's size
    text = render_report(RunRecord(model=panel_model, demos=demos, command="keytraj report",
                                   screening=screen(demos),
                                   limits={"max_speed": 200.0, "max_acc": None,
                                           "unit": "mm", "violations": []}))
    assert len(text.encode("utf-8")) < 10e6
    for fig in ("fig-trajectory-3d", "fig-dimensions", "fig-screening", "fig-key-points",
                "fig-clusters", "fig-dtw", "fig-weights", "fig-limits"):
        assert f'id="{fig}"' in text


def test_missing_learner_attribute_skips_its_panel(small_set, small_model):
    import copy

    from keytraj.io import Demonstration
    from keytraj.report import RunRecord, render_report

    model = copy.copy(small_model)
    del model.dtw_paths_
    demos = [Demonstration(time=t, data=X, columns=tuple(small_set.columns), source=f"X{m}",
                           units=None)
             for m, (t, X) in enumerate(zip(small_set.times, small_set.demonstrations))]
    text = render_report(RunRecord(model=model, demos=demos))
    assert 'id="fig-dtw"' not in text and 'id="fig-dimensions"' not in text
    assert "has no dtw_paths_" in text
    assert 'id="fig-trajectory-3d"' in text and 'id="fig-weights"' in text


def test_aligned_band_follows_the_dtw_paths(small_model):
    from keytraj.report import aligned_band

    t, aligned = aligned_band(small_model)
    L = int(small_model.reference_length_)
    assert t.shape == (L,) and aligned.shape == (len(small_model.demonstrations_), L,
                                                 len(small_model.columns_))
    # by hand for one demonstration: the mean of the samples matched to each frame u
    X, path = small_model.demonstrations_[0], np.asarray(small_model.dtw_paths_[0])
    for u in (0, L // 2, L - 1):
        np.testing.assert_allclose(aligned[0, u], X[path[path[:, 0] == u, 1]].mean(axis=0))


def test_screening_reasons_are_shown_when_the_result_has_them(small_set, small_model):
    from keytraj.io import Demonstration
    from keytraj.report import RunRecord, render_report
    from keytraj.screening import screen

    demos = [Demonstration(time=t, data=X, columns=tuple(small_set.columns), source=f"X{m}",
                           units="mm")
             for m, (t, X) in enumerate(zip(small_set.times, small_set.demonstrations))]
    res = screen(demos)
    text = render_report(RunRecord(model=small_model, demos=demos, screening=res))
    assert "jerk 9.9 x the median" not in text
    res.reasons = {res.units[1]: ["jerk 9.9 x the median", "roughness"]}
    text = render_report(RunRecord(model=small_model, demos=demos, screening=res))
    row = text.split('id="screening-table"')[1].split("</tr>")[2]  # header, unit 0, unit 1
    assert res.units[1] in row and "jerk 9.9 x the median; roughness" in row
