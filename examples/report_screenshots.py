"""The screenshots of the report in the README and docs/real-data.md.

Writes the report of the 8 contour demonstrations (``--columns x,y,z``), of the 12
peg-on-hole demonstrations (``--columns x,y,z --drop-outliers``) and of ``keytraj
demo``'s panel set with ``keytraj report``, opens each in Debian's headless Chromium
(Playwright) and saves the per-dimension figure (the band of the demonstrations
around X_gen on X_gen's time) or the whole trajectory section::

    python examples/report_screenshots.py [--out docs/img]

The data folders default to ``$KEYTRAJ_CONTOUR_DATA`` and ``$KEYTRAJ_PEG_DATA``, or
``../shared/data/tool-demos/{contour,peg}`` beside the repository (read in place,
never copied).
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

TOOL_DEMOS = Path(__file__).resolve().parents[2] / "shared" / "data" / "tool-demos"


def sets(tmp: Path):
    """``{png name: (files, options of keytraj report, element)}`` of the screenshots."""
    contour = Path(os.environ.get("KEYTRAJ_CONTOUR_DATA", TOOL_DEMOS / "contour"))
    peg = Path(os.environ.get("KEYTRAJ_PEG_DATA", TOOL_DEMOS / "peg"))
    contour_files = [contour / f"data_demo_{g}_{i}.dat" for g in "cdef" for i in (1, 2)]
    subprocess.run([sys.executable, "-m", "keytraj", "demo", "--quick", "--out",
                    str(tmp / "demo")], check=True, capture_output=True)
    return {
        "report_contour_band.png": (contour_files, ["--columns", "x,y,z"], "#fig-dimensions"),
        "report_peg_band.png": (sorted(peg.glob("data_demo_*.dat")),
                                ["--columns", "x,y,z", "--drop-outliers"], "#fig-dimensions"),
        "real_contour_report.png": (contour_files, ["--columns", "x,y,z"], "#trajectory"),
        "report.png": (sorted((tmp / "demo" / "panel").glob("*.csv")),
                       ["--drop-outliers", "--group", r"_s(\d+)_", "--max-speed", "300",
                        "--retime"], "#trajectory"),
    }


def screenshot(html: Path, png: Path, chromium: str, element: str) -> None:
    """Save the ``element`` (a CSS selector) of the report ``html`` as ``png``."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=[
            "--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"])
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.set_default_timeout(300_000)
        page.goto(html.resolve().as_uri(), timeout=300_000)
        page.wait_for_function("document.querySelector('#fig-dimensions .main-svg') !== null")
        page.wait_for_timeout(1000)
        page.locator(element).screenshot(path=str(png))
        browser.close()


def main(argv=None):
    """Write every screenshot into ``--out``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img"))
    args = parser.parse_args(argv)
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        sys.exit("report_screenshots: no chromium on PATH (apt-get install chromium)")
    with tempfile.TemporaryDirectory() as tmp:
        for name, (files, options, element) in sets(Path(tmp)).items():
            if not files or not all(f.is_file() for f in files):
                sys.exit(f"report_screenshots: recordings for {name} not found "
                         "(set KEYTRAJ_CONTOUR_DATA / KEYTRAJ_PEG_DATA)")
            html = Path(tmp) / (Path(name).stem + ".html")
            subprocess.run([sys.executable, "-m", "keytraj", "report", *map(str, files),
                            *options, "-o", str(html), "-q"], check=True)
            screenshot(html, args.out / name, chromium, element)
            print(f"wrote {args.out / name}")


if __name__ == "__main__":
    main()
