"""The report on real recordings, every section rendered in Chromium, with and without JavaScript.

Data: the KU Leuven tool recordings of ``../shared/data/tool-demos`` (README there),
read in place, never copied: the 8 contour demonstrations c-f (``--columns x,y,z``)
from ``$KEYTRAJ_CONTOUR_DATA``, and the 12 peg-on-hole demonstrations, with and
without ``--drop-outliers``, from ``$KEYTRAJ_PEG_DATA``.

What a reader must be able to trust at a glance:

- the band of the demonstrations and X_gen share one time axis: X_gen lies inside
  the min-max band in at least 90 % of its samples in every column, read from the
  figure's own data in the page (on the reference's time axis, as the report drew
  it before, the contour x column had 41 % inside, peg without outliers x 41 %);
- what the screening flagged and what was dropped are said apart, and agree with
  the inputs table;
- nothing is escaped twice;
- with JavaScript off no figure leaves blank space: each shows a static image or a
  one-line note;
- files are named by their short names (here the file names: they are unique).
"""
import html
import json
import os
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from keytraj.cli import cli

TOOL_DEMOS = Path(__file__).resolve().parents[3] / "shared" / "data" / "tool-demos"
CONTOUR = Path(os.environ.get("KEYTRAJ_CONTOUR_DATA", TOOL_DEMOS / "contour"))
PEG = Path(os.environ.get("KEYTRAJ_PEG_DATA", TOOL_DEMOS / "peg"))
CONTOUR_FILES = [CONTOUR / f"data_demo_{g}_{i}.dat" for g in "cdef" for i in (1, 2)]
PEG_FILES = [PEG / f"data_demo_{g}_{i}.dat" for g, n in (("a", 7), ("b", 5))
             for i in range(1, n + 1)]

CASES = {
    "contour": (CONTOUR_FILES, ["--columns", "x,y,z"], "KEYTRAJ_CONTOUR_DATA"),
    "peg": (PEG_FILES, [], "KEYTRAJ_PEG_DATA"),
    "peg-drop-outliers": (PEG_FILES, ["--drop-outliers"], "KEYTRAJ_PEG_DATA"),
}


def _run(args):
    result = CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return result


@pytest.fixture(scope="module", params=list(CASES))
def case(request, tmp_path_factory):
    """One real data set: its report (keytraj report) and its screening (screen --json)."""
    files, options, variable = CASES[request.param]
    missing = [f for f in files if not f.is_file()]
    if missing:
        pytest.skip(f"real recordings not found: {missing[0]} (set {variable} to the "
                    f"folder holding {', '.join(f.name for f in files[:2])}, ...)")
    out = tmp_path_factory.mktemp(request.param) / "report.html"
    _run(["report", *files, "-o", out, "-q", *options])
    columns = options[options.index("--columns") + 1] if "--columns" in options else None
    screen = json.loads(_run(["screen", *files, "--json"]
                             + (["--columns", columns] if columns else [])).stdout)
    return {"name": request.param, "files": [str(f) for f in files], "html": out,
            "options": options, "screen": screen}


@pytest.fixture(scope="module")
def page(browser, case):
    """The report opened with JavaScript, once every plot is drawn."""
    p = browser.new_page(viewport={"width": 1280, "height": 900})
    p.set_default_timeout(300_000)  # a contended machine parses 6 MB of script slowly
    p.goto(case["html"].resolve().as_uri(), timeout=300_000)
    p.wait_for_function("document.querySelectorAll('.js-plotly-plot').length >= 8 && "
                        "Array.from(document.querySelectorAll('.js-plotly-plot'))"
                        ".every(gd => gd._fullData !== undefined)", timeout=300_000)
    yield p
    p.close()


@pytest.fixture(scope="module")
def static_page(browser, case):
    """The report opened with JavaScript disabled."""
    ctx = browser.new_context(java_script_enabled=False, viewport={"width": 1280,
                                                                   "height": 900})
    p = ctx.new_page()
    p.goto(case["html"].resolve().as_uri(), timeout=300_000)
    p.wait_for_load_state("load")
    yield p
    ctx.close()


def _traces(page, fig_id):
    """name, x, y (decoded by plotly) and y-axis of every trace of a figure in the page."""
    return page.evaluate(
        """id => document.getElementById(id)._fullData.map(t => ({
             name: t.name, yaxis: t.yaxis,
             x: Array.from(t.x, Number), y: Array.from(t.y, Number)}))""", fig_id)


def test_x_gen_is_inside_the_band_on_one_time_axis(page, case):
    traces = _traces(page, "fig-dimensions")
    axes = sorted({t["yaxis"] for t in traces}, key=lambda a: int(a[1:] or 1))
    columns = page.eval_on_selector_all("#result tbody td:nth-child(5)",
                                        "c => c.map(e => e.textContent)")[0].split(", ")
    assert len(axes) == len(columns)
    fractions = []
    for axis in axes:
        band = next(t for t in traces if t["yaxis"] == axis and t["name"].startswith("min-max"))
        gen = next(t for t in traces if t["yaxis"] == axis and t["name"] == "X_gen")
        # the band's outline: the upper edge forward in time, the lower edge backward
        n = len(band["x"]) // 2
        t_up, hi = np.array(band["x"][:n]), np.array(band["y"][:n])
        t_lo, lo = np.array(band["x"][n:])[::-1], np.array(band["y"][n:])[::-1]
        np.testing.assert_array_equal(t_up, t_lo)
        assert np.all(np.diff(t_up) >= 0)
        t, x = np.array(gen["x"]), np.array(gen["y"])
        # one time axis: the band spans X_gen's time (float32 in the page)
        assert t_up[0] == t[0] == 0.0
        # both end at the mean duration, X_gen's within half of its sampling period
        assert abs(t_up[-1] - t[-1]) <= 0.5 * (t[1] - t[0]) + 1e-6 * t[-1]
        tol = 1e-6 * (np.abs(hi).max() + np.abs(lo).max())  # float32 rounding of both
        inside = (x >= np.interp(t, t_up, lo) - tol) & (x <= np.interp(t, t_up, hi) + tol)
        fractions.append(inside.mean())
    assert min(fractions) >= 0.9, dict(zip(columns, np.round(fractions, 3)))
    caption = page.locator("#dimensions-caption").inner_text()
    assert "warped onto X_gen's time axis" in caption


def test_flagged_and_dropped_are_said_apart_and_match_the_inputs_table(page, case):
    names = [Path(f).name for f in case["files"]]
    inputs = page.eval_on_selector_all(
        "#inputs tbody tr", "rows => rows.map(r => [r.cells[0].textContent, "
        "r.cells[0].title, r.cells[6].textContent])")
    assert [r[0] for r in inputs] == names and [r[1] for r in inputs] == case["files"]
    dropped_in_table = [r[0] for r in inputs if r[2] == "dropped by screening"]
    flagged = page.locator("#flagged").inner_text()
    dropped = page.locator("#dropped").inner_text()
    want_flagged = [Path(s).name for s in case["screen"]["outliers"]]
    assert flagged == (", ".join(want_flagged) or "none")
    if "--drop-outliers" in case["options"]:
        assert dropped_in_table == want_flagged
    else:
        assert dropped_in_table == []
    assert dropped == (", ".join(dropped_in_table) or "none")
    section = page.locator("#screening").inner_text()
    kept = len(names) - len(dropped_in_table)
    assert (f"learned from {kept} of {len(names)}" in section if dropped_in_table
            else f"learned from all {len(names)}" in section)
    if case["name"].startswith("peg"):  # the a_1..a_6 set is the one the screening flags
        assert want_flagged == [f"data_demo_a_{i}.dat" for i in range(1, 7)]


def test_nothing_is_escaped_twice(page, case):
    text = page.locator("body").inner_text()
    for entity in ("&quot;", "&#34;", "&#39;", "&amp;", "&lt;", "&gt;"):
        assert entity not in text, entity
    params = dict(page.eval_on_selector_all(
        "#params-table tbody tr", "rows => rows.map(r => [r.cells[0].textContent, "
        "r.cells[1].textContent])"))
    assert params["preset"] == '"keytraj"'
    options = dict(page.eval_on_selector_all(
        "#options-table tbody tr", "rows => rows.map(r => [r.cells[0].textContent, "
        "r.cells[1].textContent])"))
    assert json.loads(options["output"]) == str(case["html"])
    raw = case["html"].read_text(encoding="utf-8")
    assert not re.search(r"&amp;(quot|#34|#39|lt|gt|amp);", raw)


def test_files_are_labelled_by_their_short_names(page, case):
    names = [Path(f).name for f in case["files"]]
    boxes = [t["x"] for t in page.evaluate(
        "() => document.getElementById('fig-screening')._fullData.map(t => ({x: t.x[0]}))")]
    assert list(dict.fromkeys(boxes)) == names + ["X_gen"]
    ticks = page.eval_on_selector_all("#fig-screening .xaxislayer-above text",
                                      "ts => ts.map(t => t.textContent)")
    assert ticks and set(ticks) <= set(names + ["X_gen"])
    legend = [t["name"] for t in _traces(page, "fig-trajectory-3d")]
    learned = [n for n, r in zip(names, page.eval_on_selector_all(
        "#inputs tbody tr td:nth-child(7)", "c => c.map(e => e.textContent)"))
        if r == "learned from"]
    assert legend[:len(learned)] == [f"X{m + 1} ({n})" for m, n in enumerate(learned)]
    screening = page.eval_on_selector_all("#screening-table tbody td:first-child",
                                          "c => c.map(e => e.textContent)")
    assert screening == names
    assert "/" not in "".join(boxes + ticks + screening)


def test_without_javascript_every_figure_is_an_image_or_a_note(static_page, case):
    page = static_page
    figures = page.eval_on_selector_all(
        ".figure", """fs => fs.map(f => {
            const img = f.querySelector('img.static');
            return {height: f.getBoundingClientRect().height,
                    image: img ? [img.naturalWidth, img.naturalHeight,
                                  img.getBoundingClientRect().height] : null,
                    text: f.innerText.trim()}; })""")
    assert len(figures) >= 8
    for f in figures:
        if f["image"] is not None:
            w, h, shown = f["image"]
            assert w > 300 and h > 200 and shown > 150  # decoded and drawn
            assert f["height"] <= shown + 80  # the image and one note line
            assert "needs JavaScript" in f["text"]
        else:
            assert f["height"] <= 60, f  # one line of note, not the plot's height
            assert "needs JavaScript" in f["text"]
    images = [f for f in figures if f["image"] is not None]
    assert len(images) == 3  # the path, every dimension against time, the box plots
    hidden = page.eval_on_selector_all(
        ".js-figure", "ds => ds.map(d => d.getBoundingClientRect().height)")
    assert hidden and max(hidden) == 0
    assert page.locator("#summary").is_visible()
    assert page.locator("#inputs tbody tr").count() == len(case["files"])


def test_the_static_band_image_is_not_blank(static_page):
    """The per-dimension image: the demonstrations' band (blue) and X_gen (black) drawn."""
    import base64
    import io

    from PIL import Image

    src = static_page.eval_on_selector(
        ".figure:has(#fig-dimensions) img.static", "img => img.src")
    png = base64.b64decode(src.split(",", 1)[1])
    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    blue = (rgb[..., 2] - rgb[..., 0] > 40) & (rgb[..., 2] > 150)
    black = rgb.sum(axis=2) < 120
    assert blue.mean() > 0.02 and black.mean() > 0.002
    assert html.unescape(static_page.eval_on_selector(
        ".figure:has(#fig-dimensions) img.static", "img => img.alt")).startswith(
        "Each dimension against time")
