"""The ``keytraj`` command line: a thin layer that parses, calls the library and prints.

Every data problem is reported as one line, ``keytraj: error: <file>: <problem>``,
with exit status 2 and no traceback; usage errors exit with 2 too (click's rule).
Warnings about adapted defaults are printed as ``keytraj: warning: ...``.
"""
from __future__ import annotations

import contextvars
import functools
import sys
import warnings
from pathlib import Path

import click

from ._version import __version__
# NumPy (via keytraj._validation) and every other heavy module are imported inside
# the commands, so that `keytraj --help` starts in a fraction of a second.

__all__ = ["main", "cli"]


class DataError(click.ClickException):
    """A one-line data error with exit status 2."""

    exit_code = 2

    def show(self, file=None):
        click.echo(f"keytraj: error: {self.format_message()}", err=True)


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """One ``keytraj: warning:`` line per warning; never a source line or a file position.

    Foreign warnings (NumPy's ``RuntimeWarning: overflow encountered``, ...) say what
    they are; each distinct one is shown once per command.
    """
    from ._validation import KeytrajWarning

    text = " ".join(str(message).split())
    if not issubclass(category, KeytrajWarning):
        text = f"{category.__name__}: {text}"
        seen = _SHOWN.get()
        if seen is not None:
            if text in seen:
                return
            seen.add(text)
    click.echo(f"keytraj: warning: {text}", err=True)


#: The foreign warnings already shown by the running command.
_SHOWN = contextvars.ContextVar("keytraj_shown_warnings", default=None)


def _os_message(exc):
    from ._files import os_error_message

    if exc.filename is not None:
        return f"{exc.filename}: {os_error_message(exc)}"
    return os_error_message(exc)


def _inputs_named(kwargs):
    """``a.csv`` or ``a.csv (and 2 more files)``: the inputs of a command, for messages."""
    files = [str(f) for f in (kwargs.get("files") or ())]
    if not files:
        model = kwargs.get("model_path")
        return str(model) if model is not None else "keytraj"
    return files[0] + (f" (and {len(files) - 1} more files)" if len(files) > 1 else "")


def handle_errors(func):
    """Turn library input errors into :class:`DataError` (exit status 2).

    Also: ``MemoryError`` becomes a one-line error saying what to do, ``EOFError``
    (a truncated file deep in a reader) a data error, and warnings are one line each.
    """

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        from ._validation import InputError, KeytrajWarning

        with warnings.catch_warnings():
            warnings.simplefilter("always", KeytrajWarning)
            warnings.simplefilter("always", RuntimeWarning)
            old = warnings.showwarning
            warnings.showwarning = _show_warning
            token = _SHOWN.set(set())
            try:
                return func(*args, **kwargs)
            except InputError as exc:
                raise DataError(str(exc)) from None
            except ValueError as exc:  # the library's argument and data checks
                raise DataError(str(exc)) from None
            except OSError as exc:  # writing: missing folder, not a bag folder, disk full...
                raise DataError(_os_message(exc)) from None
            except MemoryError:
                from ._validation import out_of_memory_message

                raise DataError(f"{_inputs_named(kwargs)}: {out_of_memory_message()}") from None
            except (EOFError, FloatingPointError) as exc:
                text = " ".join(str(exc).split()) or type(exc).__name__
                raise DataError(f"{_inputs_named(kwargs)}: {text}") from None
            finally:
                _SHOWN.reset(token)
                warnings.showwarning = old
    return wrapper


def progress_wanted(quiet=False):
    """Progress bars only on a terminal, never with ``-q``."""
    return sys.stderr.isatty() and not quiet


def with_progress(func):
    """Progress bars on stderr (tqdm) when stderr is a terminal and ``-q`` is not given;
    also records every warning of the run for ``--report``."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        from ._progress import enabled
        from .report import record_warnings

        with enabled(progress_wanted(kwargs.get("quiet", False))), record_warnings() as seen:
            click.get_current_context().meta["keytraj.warnings"] = seen
            return func(*args, **kwargs)
    return wrapper


def _remember_max_frames(ctx, param, value):
    ctx.meta["keytraj.max_frames"] = value
    return value


def current_max_frames():
    """The ``--max-frames`` of the running command (None: the machine's default)."""
    ctx = click.get_current_context(silent=True)
    return None if ctx is None else ctx.meta.get("keytraj.max_frames")


def check_targets(targets, inputs=()):
    """Check every output target (``-o``, ``--model``, ``--plot``, ``--report``...) at once.

    ``targets``: ``(path, what, kind)`` tuples, kind ``"file"``, ``"folder"`` or
    ``"bag"`` (None paths are skipped); ``inputs``: the input FILES, which no target
    may be.  Raises :class:`DataError` naming the target; see
    :func:`keytraj._files.check_output_targets`.  Write the outputs afterwards
    inside ``keytraj._files.staged_outputs()`` so that all are replaced or none.
    """
    from ._files import check_output_targets
    from ._validation import InputError

    try:
        return check_output_targets(targets, inputs=[Path(f) for f in inputs])
    except InputError as exc:
        raise DataError(str(exc)) from None


_LEARNER_OPTIONS = (
    ("--preset", "preset", click.Choice(["keytraj", "paper"]), "keytraj",
     "keytraj: key points grouped through the DTW alignment to a DBA-refined reference, "
     "with key points at sharp turns (docs/quality.md); paper: the paper's pipeline, key "
     "points grouped by HMM state index."),
    ("--learning-rate", "learning_rate", float, 100.0,
     "Rate (Hz) the pipeline learns at; the paper's frame-based defaults are at 100 Hz. "
     "The result is sampled at --rate (default: the recordings' rate)."),
    ("--k", "n_clusters", int, 64, "LBG clusters for candidate key points (paper: 64)."),
    ("--q", "n_symbols", int, 256, "Vector-quantisation symbols Q (paper: 256)."),
    ("--delay", "delay", int, 20, "Velocity delay p in frames (paper: 20)."),
    ("--smoothing-window", "smoothing_window", int, 10,
     "Gaussian smoothing window in samples (paper: 10)."),
    ("--band", "band", float, 0.1, "DTW band half-width as a fraction of the length, for the "
     "paper's alignment to X_y,warped (--preset paper; the default preset's correspondence "
     "DTW uses 0.25)."),
    ("--smooth", "smooth", float, 0.975, "Spline smoothing p, MATLAB csaps sense (paper: 0.975)."),
    ("--min-separation", "min_key_point_separation", int, 20,
     "Prune key points of X_delta closer than this many frames (paper: 20)."),
    ("--n-iter", "n_iter", int, 100, "Maximum Baum-Welch iterations."),
)


def learner_options(func):
    for flag, dest, typ, default, help_ in reversed(_LEARNER_OPTIONS):
        func = click.option(flag, dest, type=typ, default=default, show_default=True,
                            help=help_)(func)
    return func


def input_options(func):
    opts = [
        click.option("--rate", type=float, default=None,
                     help="Sampling rate (Hz) for files without a time column (default 100); "
                          "also the rate of the generalized trajectory (default: the "
                          "recordings' median rate)."),
        click.option("--format", "fmt", default=None,
                     type=click.Choice(["csv", "text", "npz", "c3d", "rosbag"]),
                     help="Input format (default: from the extension)."),
        click.option("--markers", default=None,
                     help="C3D: comma-separated marker labels (1 marker: position; 3+: pose)."),
        click.option("--topic", default=None, help="ROS bag: the topic to read."),
        click.option("--frame", default=None, help="ROS bag with tf2_msgs/TFMessage: child frame."),
        click.option("--orientation", type=click.Choice(["rpy", "quat"]), default="rpy",
                     show_default=True, help="How quaternion orientation is learned and written."),
        click.option("--units", type=click.Choice(["mm", "m"]), default=None,
                     help="Convert x, y, z to these units (from the units the file states, "
                          "or --input-units)."),
        click.option("--input-units", type=click.Choice(["mm", "m"]), default=None,
                     help="Units of x, y, z in files that do not state them (CSV, text, NPZ "
                          "without 'units'); C3D and ROS bags state their own."),
        click.option("--max-frames", type=click.IntRange(min=1), default=None,
                     expose_value=False, callback=_remember_max_frames, is_eager=True,
                     help="Refuse inputs of more samples than this (all files together), "
                          "before reading them (default: sized to this machine's memory, "
                          "see docs/reliability.md)."),
    ]
    for o in reversed(opts):
        func = o(func)
    return func


def load_inputs(files, **options):
    """Read the demonstration FILES (:func:`keytraj.inputs.load_inputs`) with the
    running command's ``--max-frames``."""
    from .inputs import load_inputs as _load_inputs

    return _load_inputs(files, max_frames=current_max_frames(), **options)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="keytraj")
def cli():
    """Learn one generalized robot trajectory from a few human demonstrations.

    The method is Vakanski et al. (2012): LBG key points, a Bakis HMM, DTW alignment
    and a weighted smoothing spline.
    """


def select_columns(demos, columns):
    """Keep only the named columns (``--columns x,y,z``); see :mod:`keytraj.inputs`."""
    from .inputs import select_columns as _select_columns

    return _select_columns(demos, columns)


def limit_options(func):
    """The robot limits checked on the result, and retiming to meet them."""
    opts = [
        click.option("--max-speed", type=float, default=None,
                     help="Robot speed limit (position units/s) checked on the result."),
        click.option("--max-acc", type=float, default=None,
                     help="Robot acceleration limit (position units/s^2) checked on the "
                          "result."),
        click.option("--retime", is_flag=True,
                     help="Slow the result down along the same path until it meets the "
                          "limits."),
    ]
    for o in reversed(opts):
        func = o(func)
    return func


def check_retime(retime, max_speed, max_acc):
    """``--retime`` needs ``--max-speed`` or ``--max-acc`` (a usage error otherwise)."""
    if retime and max_speed is None and max_acc is None:
        raise click.UsageError("--retime needs a limit: --max-speed and/or --max-acc")


def limited_result(est, *, max_speed, max_acc, retime, unit="units", echo=None):
    """The estimator's ``(time, trajectory)`` checked against the robot limits.

    Retimed along the same path (:func:`keytraj.limits.retime`) when ``retime`` is
    set and a limit is exceeded; ``echo``, if given, prints the violations and the
    retiming.  Without limits the result is returned as it is.
    """
    time_, traj = est.time_, est.trajectory_
    if max_speed is None and max_acc is None:
        return time_, traj
    from .limits import check_limits, format_violations, retime as _retime

    violations = check_limits(time_, traj, est.columns_, max_speed=max_speed,
                              max_acc=max_acc, unit=unit)
    if echo is not None:
        echo(format_violations(violations))
    if violations and retime:
        time_, traj = _retime(time_, traj, max_speed=max_speed, max_acc=max_acc,
                              columns=est.columns_)
        if echo is not None:
            echo(f"retimed: {time_[-1] - time_[0]:.2f} s instead of "
                 f"{est.time_[-1] - est.time_[0]:.2f} s, same path")
    return time_, traj


def screen_options(func):
    opts = [
        click.option("--group", "group_regex", default=None,
                     help=r"Regex on the file name whose first group names the subject, "
                          r"e.g. '_s(\d+)_'; screens subjects instead of demonstrations."),
    ]
    for o in reversed(opts):
        func = o(func)
    return func


def _groups(files, regex):
    from .screening import group_labels

    return None if regex is None else group_labels([str(f) for f in files], regex)


@cli.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path),
              help="Output trajectory: .csv, .json, .npz, or a ROS 2 bag folder "
                   "(--output-format rosbag2).")
@click.option("--output-format", default=None,
              type=click.Choice(["csv", "json", "npz", "rosbag2"]),
              help="Output format (default: from the extension).")
@click.option("--method", default="keytraj", show_default=True,
              type=click.Choice(["keytraj", "calinon", "asfour", "gmr", "dba"]),
              help="The paper's method, a baseline of Section VI, or DBA (DTW barycenter "
                   "averaging).")
@click.option("--gmr-components", type=int, default=None,
              help="GMM components for --method gmr (default: BIC over 5..40).")
@click.option("--columns", default=None, help="Learn only these columns, e.g. x,y,z.")
@click.option("--model", "model_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Also save the fitted model (keytraj-model .npz).")
@click.option("--drop-outliers", is_flag=True,
              help="Screen the demonstrations first (keytraj screen) and learn from the rest.")
@click.option("--repair-spikes", is_flag=True,
              help="Interpolate over tracking glitches (a few frames off the path and back) "
                   "before learning, with a warning naming the files.")
@click.option("--task-frames", "task_frames_path", default=None,
              type=click.Path(dir_okay=False, path_type=Path),
              help="CSV of task-frame poses per demonstration (demo,frame,x,y,z,roll,pitch,"
                   "yaw), for 'keytraj adapt'; see docs/adaptation.md.")
@screen_options
@limit_options
@click.option("--plot", "plot_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="Write the paper's figures (PNG) into this folder.")
@click.option("--timings", is_flag=True, help="Print the CPU time of each step (Table II).")
@click.option("--report", "report_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Also write the HTML report of this run (keytraj report).")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing but errors and warnings.")
@input_options
@learner_options
@handle_errors
@with_progress
def learn(files, output, output_format, method, gmr_components, columns, model_path,
          drop_outliers, repair_spikes, group_regex, max_speed, max_acc, retime, plot_dir,
          timings, quiet, rate, fmt, markers, topic, frame, orientation, units, input_units,
          **params):
    """Learn a generalized trajectory from demonstration FILES (one per demonstration).

    \b
    Example:
      keytraj learn demos/*.csv -o generalized.csv --max-speed 250 --report run.html
    """
    from . import __version__
    from .io import write_trajectory

    report_path = params.pop("report_path")
    task_frames = load_task_frames(params.pop("task_frames_path"), files)
    output_format = check_output(output, output_format, model_path, plot_dir=plot_dir,
                                 inputs=files)
    check_report_path(report_path)
    if group_regex is not None and not drop_outliers:
        raise click.UsageError("--group is used by --drop-outliers; add --drop-outliers "
                               "(or run 'keytraj screen --group')")
    check_retime(retime, max_speed, max_acc)
    if method in ("keytraj", "calinon", "asfour"):
        from . import _warmup

        _warmup.start()     # first run only: the HMM kernels compile in a second process
    demos = load_inputs(files, rate=rate, fmt=fmt, markers=markers, topic=topic, frame=frame,
                        orientation=orientation, units=units,
                        input_units=input_units)
    demos = select_columns(demos, columns)
    loaded = demos
    sources = [str(f) for f in files]
    if repair_spikes:
        from .screening import repair_demonstrations

        demos = repair_demonstrations(demos)
    if drop_outliers:
        from .screening import screen

        result = screen(demos, groups=_groups(files, group_regex), rate=rate,
                        smoothing_window=params["smoothing_window"])
        if result.outliers:
            kept = [i for i in result.kept()]
            click.echo("dropped as inconsistent (keytraj screen): "
                       + ", ".join(result.outliers), err=True)
            for src in result.outliers:
                click.echo(f"  {src}: " + "; ".join(result.reasons.get(src, [])), err=True)
            demos = [demos[i] for i in kept]
            sources = [sources[i] for i in kept]
        elif not quiet:
            click.echo("screening: no inconsistent demonstration", err=True)
    else:
        from .screening import warn_if_paths_differ

        warn_if_paths_differ(demos)
    model, est = fit_method(method, demos, rate=rate, gmr_components=gmr_components, **params)
    if task_frames is not None:
        fit_task_frames(model, task_frames, files, sources)
    time_, traj = limited_result(est, max_speed=max_speed, max_acc=max_acc, retime=retime,
                                 unit=getattr(demos[0], "units", None) or "units",
                                 echo=click.echo)
    meta = {"keytraj_version": __version__, "method": method,
            "params": model.get_params(), "sources": sources,
            "units": getattr(demos[0], "units", None)}
    from ._files import staged_outputs

    with staged_outputs(new_folders=[plot_dir]):  # every output, or none
        write_trajectory(output, time_, traj, est.columns_, format=output_format,
                         metadata=meta)
        if model_path is not None:
            model.save(model_path)
        if plot_dir is not None:
            from .plotting import plot_all

            plot_all(model, plot_dir, screening=result if drop_outliers else None)
    if not quiet:
        click.echo(model.summary())
        click.echo(f"wrote {output}")
    if timings:
        click.echo("CPU times, keytraj (Table II):")
        click.echo(format_timings(model.timings_))
        if est is not model:
            table = " (Table III)" if method == "gmr" else ""
            click.echo(f"CPU times, {method}{table}:")
            click.echo(format_timings(est.timings_))
    if report_path is not None:
        write_run_report(report_path, demos=loaded, model=model, estimator=est, method=method,
                         screening=result if drop_outliers else None,
                         kept=result.kept() if drop_outliers else None, files=files,
                         group_regex=group_regex, rate=rate, max_speed=max_speed,
                         max_acc=max_acc, result=(time_, traj), retimed=time_ is not est.time_,
                         smoothing_window=params["smoothing_window"])
        if not quiet:
            click.echo(f"wrote {report_path}")


def check_output(output, output_format, model_path=None, *, plot_dir=None, inputs=(),
                 extra=()):
    """Check before fitting that every output can be written; return the output format.

    Fitting takes seconds to minutes, so an unknown extension, a missing or read-only
    folder, a folder in the way of a file, an output that is one of the ``inputs``
    or a missing ``rosbags`` is reported first.  ``extra``: more ``(path, what,
    kind)`` targets (see :func:`check_targets`).
    """
    from .io import WRITE_FORMATS

    output = Path(output)
    if output_format is None:
        output_format = {".csv": "csv", ".json": "json", ".npz": "npz"}.get(
            output.suffix.lower())
        if output_format is None:
            raise click.BadParameter(
                f"cannot tell the format from the extension {output.suffix or '(none)'!r} of "
                f"{output}; use .csv, .json or .npz, or --output-format one of "
                f"{', '.join(WRITE_FORMATS)}", param_hint="'-o' / '--output'")
    check_targets([(output, "output", "bag" if output_format == "rosbag2" else "file"),
                   (model_path, "model", "file"), (plot_dir, "plot folder", "folder"),
                   *extra], inputs=inputs)
    if output_format == "rosbag2":
        try:
            import rosbags.rosbag2  # noqa: F401
        except ImportError:
            raise DataError(f"{output}: writing ROS 2 bags needs the rosbags package: "
                            "pip install keytraj[ros]") from None
    return output_format


def fit_methods(demos, names, *, rate=None, gmr_components=None, random_state=0,
                params=None):
    """See :func:`keytraj.methods.fit_methods`."""
    from .methods import fit_methods as _fit_methods

    return _fit_methods(demos, names, rate=rate, gmr_components=gmr_components,
                        random_state=random_state, params=params)


def fit_method(method, demos, *, rate=None, gmr_components=None, **params):
    """Fit the learner, then the baseline ``method`` from it; return (learner, estimator)."""
    model, fitted = fit_methods(demos, [method], rate=rate, gmr_components=gmr_components,
                                params=params)
    return model, fitted[method]


def format_timings(timings):
    """Table II as text; see :func:`keytraj._timings.format_timings`."""
    from ._timings import format_timings as _format_timings

    return _format_timings(timings)


@cli.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@screen_options
@click.option("--json", "as_json", is_flag=True, help="Print a JSON object instead of a table.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Write the box plots (Figs. 5 and 10) to this PNG file.")
@click.option("--columns", default=None, help="Screen only these columns, e.g. x,y,z.")
@click.option("--smoothing-window", type=int, default=10, show_default=True,
              help="Gaussian smoothing window in samples, as in learn.")
@input_options
@handle_errors
@with_progress
def screen(files, group_regex, as_json, plot_path, columns, smoothing_window, rate, fmt,
           markers, topic, frame, orientation, units, input_units):
    """Screen demonstrators by speed, acceleration and jerk (Section V-A, Fig. 5).

    \b
    Example:
      keytraj screen demos/*.csv --group '_s(\\d+)_' --plot screening.png
    """
    import json

    from .screening import screen as _screen

    check_targets([(plot_path, "plot", "file")], inputs=files)
    demos = load_inputs(files, rate=rate, fmt=fmt, markers=markers, topic=topic, frame=frame,
                        orientation=orientation, units=units,
                        input_units=input_units)
    demos = select_columns(demos, columns)
    result = _screen(demos, groups=_groups(files, group_regex), rate=rate,
                     smoothing_window=smoothing_window)
    if as_json:
        click.echo(json.dumps(result.to_dict(), indent=2))
    else:
        click.echo(result.format_table())
    if plot_path is not None:
        from .plotting import plot_screening

        plot_screening(result, plot_path)


@cli.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--methods", default="keytraj,calinon,asfour,gmr", show_default=True,
              help="Comma-separated generalized trajectories to compare.")
@click.option("--ref", "refs", multiple=True, type=click.Path(path_type=Path),
              help="A demonstration (one of FILES) to DTW-scale against; repeatable. "
                   "Default: three demonstrations at the 25/50/75 %% ranks of their "
                   "eq. (8) sums.")
@click.option("--gmr-components", type=int, default=None,
              help="GMM components for gmr (default: BIC over 5..40).")
@click.option("--columns", default=None, help="Learn only these columns, e.g. x,y,z.")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON object instead of tables.")
@click.option("--plot", "plot_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="Write the heat map (Fig. 14) and bars (Fig. 15) here.")
@click.option("--timings", is_flag=True,
              help="Print the CPU time of each step (Tables II and III).")
@input_options
@learner_options
@handle_errors
@with_progress
def compare(files, methods, refs, gmr_components, columns, as_json, plot_dir, timings, rate,
            fmt, markers, topic, frame, orientation, units, input_units, **params):
    """Compare keytraj with the baselines and the demonstrations by eq. (8) (Figs. 14-15).

    \b
    Example:
      keytraj compare demos/*.csv --methods keytraj,calinon,asfour --json
    """
    names = [m.strip().lower() for m in methods.split(",") if m.strip()]
    unknown = [m for m in names if m not in ("keytraj", "calinon", "asfour", "gmr", "dba")]
    if unknown or not names:
        raise click.UsageError(f"--methods should name keytraj, calinon, asfour, gmr or dba, "
                               f"got {methods!r}")
    references = None
    if refs:
        resolved = [Path(f).resolve() for f in files]
        references = []
        for r in refs:
            if Path(r).resolve() not in resolved:
                raise click.BadParameter(f"{r} is not one of the FILES", param_hint="'--ref'")
            references.append(resolved.index(Path(r).resolve()))
    check_targets([(plot_dir, "plot folder", "folder")], inputs=files)
    demos = load_inputs(files, rate=rate, fmt=fmt, markers=markers, topic=topic, frame=frame,
                        orientation=orientation, units=units, input_units=input_units)
    demos = select_columns(demos, columns)
    report = run_comparison(demos, names, references=references, rate=rate,
                            gmr_components=gmr_components, params=params)
    emit_comparison(report, as_json=as_json, plot_dir=plot_dir, timings=timings)


def run_comparison(demos, names, *, references=None, rate=None, gmr_components=None,
                   params=None, random_state=0):
    """See :func:`keytraj.methods.run_comparison`."""
    from .methods import run_comparison as _run_comparison

    return _run_comparison(demos, names, references=references, rate=rate,
                           gmr_components=gmr_components, params=params,
                           random_state=random_state)


def emit_comparison(report, *, as_json=False, plot_dir=None, timings=False, echo=click.echo):
    """Print (or write) the outcome of :func:`run_comparison`."""
    import json

    from .methods import comparison_to_dict, format_comparison

    if as_json:
        echo(json.dumps(comparison_to_dict(report, timings=timings), indent=2))
    else:
        echo(format_comparison(report, timings=timings))
    if plot_dir is not None:
        from ._files import staged_outputs
        from .plotting import plot_comparison

        plot_dir = Path(plot_dir)
        with staged_outputs(new_folders=[plot_dir]):
            plot_dir.mkdir(parents=True, exist_ok=True)
            plot_comparison(report["results"], plot_dir)


@cli.command()
@click.argument("files", nargs=-1, type=click.Path(path_type=Path))
@click.option("--model", "model_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="A model saved by 'keytraj learn --model' (instead of FILES).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              default=Path("keytraj-plots"), show_default=True, help="Folder for the PNGs.")
@screen_options
@click.option("--columns", default=None, help="Learn only these columns, e.g. x,y,z.")
@input_options
@learner_options
@handle_errors
@with_progress
def plot(files, model_path, out, group_regex, columns, rate, fmt, markers, topic, frame,
         orientation, units, input_units, **params):
    """Write the paper's figures (Figs. 2, 5-10) as PNG files, from FILES or a saved model.

    \b
    Example:
      keytraj plot --model model.npz --out figures
    """
    from .learner import TrajectoryLearner
    from .plotting import plot_all

    from ._files import staged_outputs

    if (model_path is None) == (not files):
        raise click.UsageError("give either demonstration FILES or --model, not both")
    check_targets([(out, "plot folder", "folder")],
                  inputs=list(files) + ([model_path] if model_path is not None else []))
    screening = None
    if model_path is not None:
        model = TrajectoryLearner.load(model_path)
    else:
        from .screening import screen as _screen

        demos = load_inputs(files, rate=rate, fmt=fmt, markers=markers, topic=topic,
                            frame=frame, orientation=orientation, units=units,
                        input_units=input_units)
        demos = select_columns(demos, columns)
        model = TrajectoryLearner(rate=rate, **params).fit(demos)
        screening = _screen(demos, groups=_groups(files, group_regex), rate=rate,
                            smoothing_window=params["smoothing_window"])
    try:
        with staged_outputs(new_folders=[out]):  # every figure, or none
            written = plot_all(model, out, screening=screening)
    except (ValueError, IndexError, TypeError, KeyError, AttributeError) as exc:
        if model_path is None:
            raise
        from ._validation import InputError

        text = " ".join(str(exc).split())[:200]
        raise InputError(f"the model's arrays do not fit together ({type(exc).__name__}: "
                         f"{text})", path=str(model_path)) from None
    for name, path in written.items():
        click.echo(f"{name}: {path}")


@cli.command()
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              default=Path("keytraj-demo"), show_default=True,
              help="Folder for the demonstrations and generalized trajectories (CSV).")
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed of the data.")
@click.option("--quick", is_flag=True,
              help="Shorter demonstrations (30%% of the length), no GMM/GMR baseline.")
@click.option("--plot", "plot_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="Also write the paper's figures for both experiments here.")
@click.option("--preset", type=click.Choice(["keytraj", "paper"]), default="keytraj",
              show_default=True,
              help="The learner's preset; 'paper' reproduces the paper's pipeline exactly "
                   "(docs/experiments.md).")
@handle_errors
@with_progress
def demo(out, seed, quick, plot_dir, preset):
    """Generate the paper's two painting experiments, learn each, compare, and write CSVs.

    \b
    Example:
      keytraj demo --quick --out keytraj-demo
    """
    from . import _warmup
    from .demo import run_demo

    _warmup.start()         # first run only: the HMM kernels compile in a second process
    run_demo(out, seed=seed, duration_scale=0.3 if quick else 1.0, echo=click.echo,
             preset=preset,
             with_gmr=not quick, plot_dir=plot_dir)


def check_report_path(path):
    """Before fitting: the report's folder exists and the name is not a folder."""
    if path is None:
        return
    path = Path(path)
    if not path.parent.is_dir():
        raise DataError(f"{path}: the folder {path.parent} for the report does not exist")
    if path.is_dir():
        raise DataError(f"{path}: is a directory, expected a report file name (.html)")


def command_line(ctx=None):
    """The command line that reproduces this run: every option that differs from its default."""
    import shlex

    ctx = ctx or click.get_current_context()
    words = ["keytraj"] + ctx.command_path.split()[1:]
    args = []
    for param in ctx.command.params:
        value = ctx.params.get(param.name)
        if isinstance(param, click.Argument):
            args += [str(v) for v in (value if isinstance(value, (tuple, list)) else [value])]
            continue
        if value is None or value is False or value == param.default or param.name == "quiet":
            continue
        flag = max(param.opts, key=len)
        if param.is_flag:
            words.append(flag)
        else:
            for v in (value if param.multiple else [value]):
                words += [flag, str(v)]
    return shlex.join(words + args)


def write_run_report(path, *, demos, model, files, estimator=None, method="keytraj",
                     screening=None, kept=None, group_regex=None, rate=None, max_speed=None, max_acc=None,
                     result=None, retimed=False, comparison=None, smoothing_window=10):
    """Write the HTML report (:mod:`keytraj.report`) of the run of this command."""
    from .report import RunRecord, write_report

    ctx = click.get_current_context()
    if screening is None:
        from .screening import screen as _screen

        screening = _screen(demos, groups=_groups(files, group_regex), rate=rate,
                            smoothing_window=smoothing_window)
    est = estimator if estimator is not None else model
    unit = getattr(demos[0], "units", None) or "units"
    limits = {"max_speed": max_speed, "max_acc": max_acc, "unit": unit, "violations": [],
              "retimed": bool(retimed)}
    if max_speed is not None or max_acc is not None:
        from .limits import check_limits

        limits["violations"] = check_limits(est.time_, est.trajectory_, est.columns_,
                                            max_speed=max_speed, max_acc=max_acc, unit=unit)
    t, X = result if result is not None else (est.time_, est.trajectory_)
    options = {k: (str(v) if isinstance(v, Path) else
                   [str(x) for x in v] if isinstance(v, tuple) else v)
               for k, v in ctx.params.items() if k != "files"}
    rec = RunRecord(model=model, demos=demos, command=command_line(ctx), kept=kept,
                    screening=screening, method=method, estimator=est, result_time=t,
                    result_trajectory=X, limits=limits, comparison=comparison,
                    warnings=list(ctx.meta.get("keytraj.warnings", [])), options=options)
    write_report(path, rec)


@cli.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="The HTML report to write (one self-contained file).")
@click.option("--method", default="keytraj", show_default=True,
              type=click.Choice(["keytraj", "calinon", "asfour", "gmr"]),
              help="The generalized trajectory the report is about, as in learn.")
@click.option("--gmr-components", type=int, default=None,
              help="GMM components for gmr (default: BIC over 5..40).")
@click.option("--columns", default=None, help="Learn only these columns, e.g. x,y,z.")
@click.option("--drop-outliers", is_flag=True,
              help="Learn only from the demonstrations the screening keeps.")
@screen_options
@limit_options
@click.option("--compare", "with_compare", is_flag=True,
              help="Add the eq. (8) comparison with the baselines (slow with gmr).")
@click.option("--methods", default="keytraj,calinon,asfour,gmr", show_default=True,
              help="With --compare: the generalized trajectories to compare.")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing but errors and warnings.")
@input_options
@learner_options
@handle_errors
@with_progress
def report(files, output, method, gmr_components, columns, drop_outliers, group_regex,
           max_speed, max_acc, retime, with_compare, methods, quiet, rate, fmt, markers, topic,
           frame, orientation, units, input_units, **params):
    """Learn from FILES and write one self-contained HTML report of the run.

    The report shows the inputs and warnings, the trajectory in 3-D with the
    demonstrations' variability, the screening, how it was learned (key points,
    HMM, DTW, weights), the robot limits, the timings and every parameter; with
    --compare also the eq. (8) comparison (Figs. 14 and 15).

    \b
    Example:
      keytraj report demos/*.csv -o report.html --max-speed 250 --retime
    """
    from .screening import screen as _screen

    check_report_path(output)
    if group_regex is not None and not drop_outliers:
        raise click.UsageError("--group is used by --drop-outliers; add --drop-outliers")
    check_retime(retime, max_speed, max_acc)
    names = [m.strip().lower() for m in methods.split(",") if m.strip()]
    if with_compare and (not names or any(m not in ("keytraj", "calinon", "asfour", "gmr")
                                          for m in names)):
        raise click.UsageError(f"--methods should name keytraj, calinon, asfour or gmr, "
                               f"got {methods!r}")
    demos = load_inputs(files, rate=rate, fmt=fmt, markers=markers, topic=topic, frame=frame,
                        orientation=orientation, units=units, input_units=input_units)
    demos = select_columns(demos, columns)
    screening = _screen(demos, groups=_groups(files, group_regex), rate=rate,
                        smoothing_window=params["smoothing_window"])
    kept = screening.kept() if drop_outliers else list(range(len(demos)))
    learn_from = [demos[i] for i in kept]
    comparison = None
    if with_compare:
        wanted = list(dict.fromkeys(["keytraj"] + names + [method]))
        comparison = run_comparison(learn_from, wanted, rate=rate,
                                    gmr_components=gmr_components, params=params)
        model = comparison["model"]
        est = model if method == "keytraj" else comparison["estimators"][method]
    else:
        model, est = fit_method(method, learn_from, rate=rate, gmr_components=gmr_components,
                                **params)
    time_, traj = limited_result(est, max_speed=max_speed, max_acc=max_acc, retime=retime)
    write_run_report(output, demos=demos, model=model, estimator=est, method=method,
                     screening=screening, kept=kept, files=files,
                     group_regex=group_regex, rate=rate, max_speed=max_speed, max_acc=max_acc,
                     result=(time_, traj), retimed=time_ is not est.time_,
                     comparison=comparison, smoothing_window=params["smoothing_window"])
    if not quiet:
        click.echo(f"wrote {output}")


@cli.command()
@click.argument("task_dirs", nargs=-1, required=True,
                type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("-o", "--output", "out_dir", required=True,
              type=click.Path(file_okay=False, path_type=Path),
              help="Output folder: <task>/trajectory.csv, model.npz, summary.json, and "
                   "batch.json.")
@click.option("--scheduler", default=None,
              help="Address of a running Dask scheduler (tcp://HOST:PORT); default: a "
                   "local cluster.")
@click.option("--workers", type=int, default=None,
              help="Worker processes of the local cluster (default: one per core).")
@click.option("--serial", is_flag=True, help="Learn the tasks one after another, without Dask.")
@click.option("--force", is_flag=True, help="Re-learn tasks whose inputs have not changed.")
@click.option("--columns", default=None, help="Learn only these columns, e.g. x,y,z.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar and no table.")
@input_options
@learner_options
@handle_errors
def batch(task_dirs, out_dir, scheduler, workers, serial, force, columns, quiet, rate, fmt,
          markers, topic, frame, orientation, units, input_units, **params):
    """Learn one task per TASK_DIR (its demonstration files), many at once on Dask.

    Each task gets OUT_DIR/<task>/trajectory.csv, model.npz and summary.json;
    OUT_DIR/batch.json has one row per task. Tasks whose inputs and options have
    not changed since the last run are skipped (--force re-learns them).

    \b
    Example:
      keytraj batch cell/program_* -o learned/ --workers 2
    """
    from .batch import format_table, learn_many

    if workers is not None and workers < 1:
        raise click.BadParameter(f"should be >= 1, got {workers}", param_hint="'--workers'")
    if serial and scheduler is not None:
        raise click.UsageError("--serial and --scheduler exclude each other")
    if not out_dir.parent.is_dir():
        raise DataError(f"{out_dir}: the folder {out_dir.parent} does not exist")
    load = {"fmt": fmt, "markers": markers, "topic": topic, "frame": frame,
            "orientation": orientation, "units": units, "input_units": input_units,
            "columns": columns}
    show = not quiet and sys.stderr.isatty()
    bar = click.progressbar(length=len(task_dirs), label="learning", file=sys.stderr) \
        if show else None
    client = False if serial else scheduler
    if bar is not None:
        bar.__enter__()
    try:
        rows = learn_many(list(task_dirs), client, out_dir=out_dir, rate=rate,
                          load_options=load, force=force, n_workers=workers,
                          on_result=(lambda row: bar.update(1)) if bar else None, **params)
    finally:
        if bar is not None:
            bar.__exit__(None, None, None)
    if not quiet:
        click.echo(format_table(rows))
        click.echo(f"wrote {out_dir / 'batch.json'}")


# ------------------------------------------------------------------------- adapt
def load_task_frames(path, files):
    """``--task-frames``: the poses of every frame for every FILE (None without the option).

    Read before fitting, so that a bad file is reported at once.
    """
    if path is None:
        return None
    from .adaptation import read_task_frames

    return read_task_frames(path, [str(f) for f in files])


def fit_task_frames(model, frames, files, sources):
    """The frame model of ``model`` for the demonstrations it learned from (``sources``)."""
    from .adaptation import fit_frame_model

    index = [[str(f) for f in files].index(s) for s in sources]
    fit_frame_model(model, {k: v[index] for k, v in frames.items()})


def _adapt_arguments(set_frames, start, goal, vias):
    """``--set-frame``, ``--start``, ``--goal`` and ``--via`` as ``adapt``'s arguments."""
    from .adaptation import parse_pose

    sizes = tuple(range(1, 8))
    frames = {}
    for item in set_frames:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise click.BadParameter(f"should be NAME=x,y,z,roll,pitch,yaw, got {item!r}",
                                     param_hint="'--set-frame'")
        frames[name.strip()] = parse_pose(value, f"--set-frame {name.strip()}", sizes=(3, 6, 7))
    via = []
    for item in vias:
        t, sep, value = item.partition(":")
        try:
            t = float(t)
        except ValueError:
            t = None
        if not sep or t is None:
            raise click.BadParameter(f"should be T:x,y,z[,roll,pitch,yaw] with T in seconds, "
                                     f"got {item!r}", param_hint="'--via'")
        via.append((t, parse_pose(value, f"--via {item}", sizes=sizes)))
    return (frames, None if start is None else parse_pose(start, "--start", sizes=sizes),
            None if goal is None else parse_pose(goal, "--goal", sizes=sizes), via)


@cli.command()
@click.argument("model_path", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--set-frame", "set_frames", multiple=True,
              help="The pose of a task frame in the new scene, NAME=x,y,z,roll,pitch,yaw "
                   "(or x,y,z,qw,qx,qy,qz); repeatable. Frames not given keep their "
                   "demonstrated mean pose.")
@click.option("--start", default=None, help="Start pose x,y,z[,roll,pitch,yaw], met exactly.")
@click.option("--goal", default=None, help="Goal pose x,y,z[,roll,pitch,yaw], met exactly.")
@click.option("--via", "vias", multiple=True,
              help="T:x,y,z[,roll,pitch,yaw]: a pose met exactly at T seconds of the learned "
                   "trajectory; repeatable.")
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path),
              help="The adapted trajectory: .csv, .json, .npz (the columns of learn's).")
@click.option("--output-format", default=None,
              type=click.Choice(["csv", "json", "npz", "rosbag2"]),
              help="Output format (default: from the extension).")
@click.option("--model", "adapted_model", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Also save the adapted model (keytraj-model .npz).")
@click.option("--json", "as_json", is_flag=True,
              help="Print the frame distances, constraint errors and warnings as JSON.")
@click.option("--report", "report_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Also write an HTML report of the adaptation (the tube as "
                                 "a band).")
@limit_options
@click.option("-q", "--quiet", is_flag=True, help="Print nothing but errors and warnings.")
@handle_errors
@with_progress
def adapt(model_path, set_frames, start, goal, vias, output, output_format, adapted_model,
          as_json, report_path, max_speed, max_acc, retime, quiet):
    """Adapt a learned model to a new scene: frame poses, start, goal and via poses.

    The shape is kept in the frame each part of the task belongs to; start, goal
    and via poses are met exactly (docs/adaptation.md).

    \b
    Example:
      keytraj adapt m.npz --set-frame part=650,40,0,0,0,0.5 --start 150,-450,450 \\
          --via 12.5:640,20,30 -o new.csv --json
    """
    import json

    from . import __version__
    from .io import write_trajectory
    from .learner import TrajectoryLearner

    output_format = check_output(output, output_format, adapted_model, inputs=[model_path],
                                 extra=[(report_path, "report", "file")])
    check_report_path(report_path)
    check_retime(retime, max_speed, max_acc)
    frames, start_pose, goal_pose, via = _adapt_arguments(set_frames, start, goal, vias)
    model = TrajectoryLearner.load(model_path)
    new = model.adapt(frames=frames, start=start_pose, goal=goal_pose, via=via)
    time_, traj = limited_result(new, max_speed=max_speed, max_acc=max_acc, retime=retime,
                                 echo=None if as_json else click.echo)
    info = new.adaptation_
    meta = {"keytraj_version": __version__, "method": "keytraj adapt",
            "model": str(model_path), "adaptation": info,
            "std": {"columns": list(new.columns_), "values": new.std_.tolist()}}
    from ._files import staged_outputs

    with staged_outputs():
        write_trajectory(output, time_, traj, new.columns_, format=output_format,
                         metadata=meta)
        if adapted_model is not None:
            new.save(adapted_model)
        if report_path is not None:
            from .adaptation.report import write_adaptation_report

            write_adaptation_report(report_path, model, new, command=command_line(),
                                    result=(time_, traj))
    if as_json:
        click.echo(json.dumps({"output": str(output), "samples": int(time_.size),
                               "duration": float(time_[-1] - time_[0]),
                               "retimed": time_ is not new.time_,
                               "frame_distances": info["frame_distances"],
                               "constraint_errors": info["constraint_errors"],
                               "warnings": info["warnings"]}, indent=2))
    elif not quiet:
        for err in info["constraint_errors"]:
            click.echo(f"constraint at {err['t']:.3f} s: position error {err['position']:.2e}"
                       + (f", orientation {err['orientation_deg']:.2e} deg"
                          if "orientation_deg" in err else ""))
        click.echo(f"wrote {output}")


def main(argv=None):
    """Console-script entry point."""
    try:
        cli.main(args=argv, prog_name="keytraj", standalone_mode=True)
    except SystemExit as exc:
        code = exc.code
        sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    main()
