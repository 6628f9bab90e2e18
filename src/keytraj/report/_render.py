"""The report as one HTML page: ``templates/report.html`` filled by :mod:`._sections`."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from .._runtime.files import atomic_write
from ._record import RunRecord

#: The section anchors and titles of the navigation bar, in page order.
NAV = (("summary", "Summary"), ("trajectory", "Trajectory"), ("screening", "Screening"),
       ("learned", "How it was learned"), ("comparison", "Comparison"),
       ("limits", "Robot limits"), ("timings", "Timings"))


@lru_cache(maxsize=1)
def _environment():
    """The Jinja2 environment of the package's templates (every value escaped once)."""
    import base64

    import jinja2

    env = jinja2.Environment(loader=jinja2.PackageLoader("keytraj.report", "templates"),
                             autoescape=jinja2.select_autoescape(["html"]),
                             undefined=jinja2.StrictUndefined)
    env.filters["b64"] = lambda data: base64.b64encode(data).decode("ascii")
    return env


def render_report(rec: RunRecord) -> str:
    """The report of ``rec`` as one HTML string (see :mod:`keytraj.report`).

    Parameters
    ----------
    rec : RunRecord
        Its ``model`` must be fitted.

    Returns
    -------
    str
        A complete HTML document; plotly.js is inlined once, in its head.

    Raises
    ------
    ValueError
        If ``rec.model`` is not fitted.
    """
    from markupsafe import Markup
    from plotly.offline import get_plotlyjs

    from .._version import __version__
    from . import _sections
    from ._figures import Figures

    if not hasattr(rec.model, "trajectory_"):
        raise ValueError("model should be a fitted TrajectoryLearner (call fit first).")
    figs = Figures()
    context = {
        "version": __version__, "nav": NAV, "plotlyjs": Markup(get_plotlyjs()),
        "summary": _sections.summary(rec),
        "trajectory": _sections.trajectory(figs, rec),
        "screening": _sections.screening(figs, rec),
        "learned": _sections.learned(figs, rec),
        "comparison": _sections.comparison(figs, rec),
        "limits": _sections.limits(figs, rec),
        "timings": _sections.timings(rec),
    }
    return _environment().get_template("report.html").render(context)


def write_report(path, rec: RunRecord) -> Path:
    """Write the report of ``rec`` to ``path`` atomically (temp file + rename).

    Parameters
    ----------
    path : str or path-like
        The HTML file; its folder must exist.
    rec : RunRecord

    Returns
    -------
    Path
    """
    text = render_report(rec).encode("utf-8")
    return atomic_write(Path(path), lambda fh: fh.write(text))
