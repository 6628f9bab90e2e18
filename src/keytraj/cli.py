"""The ``keytraj`` command line: it parses, makes one library call, and prints.

Every data problem is reported as one line, ``keytraj: error: <file>: <problem>``,
with exit status 2 and no traceback; usage errors exit with 2 too (click's rule), an
interrupted command (Ctrl-C) with 130.  Warnings are printed as one line each,
``keytraj: warning: ...``.
"""
from __future__ import annotations

import contextvars
import functools
import sys
import warnings
from pathlib import Path

import click

from ._version import __version__
from .baselines.methods import METHODS, needs_learner

# NumPy (via keytraj._validation) and every other heavy module are imported inside
# the commands, so that `keytraj --help` starts in a fraction of a second.

__all__ = ["main", "cli"]


class DataError(click.ClickException):
    """A one-line data error with exit status 2."""

    exit_code = 2

    def show(self, file=None):
        click.echo(f"keytraj: error: {self.format_message()}", err=True)


def warn(message):
    """Print one ``keytraj: warning:`` line on stderr."""
    click.echo(f"keytraj: warning: {' '.join(str(message).split())}", err=True)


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
    warn(text)


#: The foreign warnings already shown by the running command.
_SHOWN = contextvars.ContextVar("keytraj_shown_warnings", default=None)


def _inputs_named(kwargs):
    """``a.csv`` or ``a.csv (and 2 more files)``: the inputs of a command, for messages."""
    files = [str(f) for f in (kwargs.get("files") or ())]
    if not files:
        model = kwargs.get("model_path")
        return str(model) if model is not None else "keytraj"
    return files[0] + (f" (and {len(files) - 1} more files)" if len(files) > 1 else "")


def handle_errors(func):
    """Library input errors become :class:`DataError` (exit 2); warnings one line each.

    Also: ``MemoryError`` becomes a one-line error saying what to do, ``EOFError``
    (a truncated file deep in a reader) a data error.
    """

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        from ._runtime.files import os_error_message
        from ._validation import InputError, KeytrajWarning, out_of_memory_message

        with warnings.catch_warnings():
            warnings.simplefilter("always", KeytrajWarning)
            warnings.simplefilter("always", RuntimeWarning)
            old = warnings.showwarning
            warnings.showwarning = _show_warning
            token = _SHOWN.set(set())
            try:
                return func(*args, **kwargs)
            except (InputError, ValueError) as exc:  # the library's data and argument checks
                raise DataError(str(exc)) from None
            except OSError as exc:  # writing: missing folder, not a bag folder, disk full...
                text = os_error_message(exc)
                raise DataError(f"{exc.filename}: {text}" if exc.filename is not None
                                else text) from None
            except MemoryError:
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
    """Progress bars on stderr (:func:`progress_wanted`).

    Also records every warning of the run for ``--report``.
    """

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        from ._runtime.progress import enabled
        from .report import record_warnings

        with enabled(progress_wanted(kwargs.get("quiet", False))), record_warnings() as seen:
            click.get_current_context().meta["keytraj.warnings"] = seen
            return func(*args, **kwargs)
    return wrapper


def check_targets(targets, inputs=()):
    """Check every output target (``-o``, ``--model``, ``--plot``, ``--report``...) at once.

    ``targets``: ``(path, what, kind)`` tuples, kind ``"file"``, ``"folder"`` or
    ``"bag"`` (None paths are skipped); ``inputs``: the input FILES, which no target
    may be.  See :func:`keytraj._runtime.files.check_output_targets`; write the outputs
    afterwards inside ``staged_outputs()`` so that all are replaced or none.
    """
    from ._runtime.files import check_output_targets
    from ._validation import InputError

    try:
        return check_output_targets(targets, inputs=[Path(f) for f in inputs])
    except InputError as exc:
        raise DataError(str(exc)) from None


def check_output(output, output_format, *, inputs=(), extra=()):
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
                   *extra], inputs=inputs)
    if output_format == "rosbag2":
        from ._runtime.extras import require

        require("rosbags.rosbag2", "ros", "writing ROS 2 bags", path=str(output))
    return output_format


# ------------------------------------------------------------------------------ options
def _remember_max_frames(ctx, param, value):
    ctx.meta["keytraj.max_frames"] = value
    return value


_INPUT_NAMES = ("rate", "fmt", "markers", "topic", "frame", "orientation", "units",
                "input_units", "columns")


def input_options(func):
    """The options that say how to read the demonstration files.

    The command gets them as one :class:`keytraj.inputs.InputOptions`, ``inputs``.
    """
    opts = [
        click.option("--columns", default=None,
                     help="Use only these columns, in any order, e.g. x,y,z."),
        click.option("--rate", type=float, default=None,
                     help="Sampling rate (Hz) for files without a time column (default 100); "
                          "also the rate of the generalized trajectory (default: the "
                          "recordings' own rate, samples over duration)."),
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

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        from .inputs import InputOptions

        ctx = click.get_current_context()
        values = {name: kwargs.pop(name) for name in _INPUT_NAMES}
        return func(*args, inputs=InputOptions(**values,
                                               max_frames=ctx.meta.get("keytraj.max_frames")),
                    **kwargs)

    for o in reversed(opts):
        wrapper = o(wrapper)
    return wrapper


_LEARNER_OPTIONS = (
    ("--preset", "preset", click.Choice(["keytraj", "paper"]), "keytraj",
     "keytraj: key points grouped through the DTW alignment to a DBA-refined reference, "
     "with key points at sharp turns (docs/quality.md); paper: the paper's pipeline, key "
     "points grouped by HMM state index."),
    ("--learning-rate", "learning_rate", float, 100.0,
     "Rate (Hz) the pipeline learns at; the paper's frame-based defaults are at 100 Hz. "
     "The result is sampled at --rate (default: the recordings' rate)."),
    ("--k", "n_clusters", int, 64, "LBG clusters for candidate key points (paper: 64)."),
    ("--q", "n_symbols", int, None, "Vector-quantisation symbols Q (default: the paper's 256, "
     "fewer when the data support fewer)."),
    ("--delay", "delay", int, None, "Velocity delay p in frames (default: the paper's 20, "
     "shorter for very short demonstrations)."),
    ("--smoothing-window", "smoothing_window", int, 10,
     "Gaussian smoothing window in samples (paper: 10)."),
    ("--band", "band", float, None, "DTW band half-width as a fraction of the length, for "
     "the paper's alignment to X_y,warped with --preset paper (default: 0.1, widened where "
     "it admits no path)."),
    ("--smooth", "smooth", float, 0.975, "Spline smoothing p, MATLAB csaps sense (paper: 0.975)."),
    ("--min-separation", "min_key_point_separation", int, 20,
     "Prune key points of X_delta closer than this many frames (paper: 20)."),
    ("--n-iter", "n_iter", int, 100, "Maximum Baum-Welch iterations."),
)


def learner_options(func):
    """The learner's parameters; the command gets the ones given as ``params``."""
    names = [dest for _, dest, *_ in _LEARNER_OPTIONS]

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        params = {n: kwargs.pop(n) for n in names}
        return func(*args, params={k: v for k, v in params.items() if v is not None},
                    **kwargs)

    for flag, dest, typ, default, help_ in reversed(_LEARNER_OPTIONS):
        wrapper = click.option(flag, dest, type=typ, default=default,
                               show_default=default is not None, help=help_)(wrapper)
    return wrapper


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


def _check_retime(retime, max_speed, max_acc):
    if retime and max_speed is None and max_acc is None:
        raise click.UsageError("--retime needs a limit: --max-speed and/or --max-acc")


def group_option(func):
    return click.option(
        "--group", "group_regex", default=None,
        help=r"Regex on the file name whose first group names the subject, e.g. "
             r"'_s(\d+)_'; screens subjects instead of demonstrations.")(func)


def _groups(files, regex):
    from .screening import group_labels

    return None if regex is None else group_labels([str(f) for f in files], regex)


def _method_names(text, option="--methods"):
    names = [m.strip().lower() for m in text.split(",") if m.strip()]
    if not names or any(m not in METHODS for m in names):
        raise click.UsageError(f"{option} should name {', '.join(METHODS)}, got {text!r}")
    return names


def _check_report_path(path):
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


def _write_report(path, run):
    """The HTML report (:mod:`keytraj.report`) of the running command's ``run``."""
    from .report import RunRecord, write_report

    ctx = click.get_current_context()
    write_report(path, RunRecord.from_run(
        run, command=command_line(ctx), warnings=ctx.meta.get("keytraj.warnings", []),
        options={k: v for k, v in ctx.params.items() if k != "files"}))


def _echo_run(run, quiet):
    """What ``learn`` says about the screening and the limits of its run."""
    if run.dropped:
        names = [run.sources[i] for i in run.dropped]
        click.echo("dropped as inconsistent (keytraj screen): " + ", ".join(names), err=True)
        for src in names:
            click.echo(f"  {src}: " + "; ".join(run.screening.reasons.get(src, [])), err=True)
    elif run.screening is not None and not quiet:
        click.echo("screening: no inconsistent demonstration", err=True)
    _echo_limits(run.limits, run.estimator.time_, quiet)


def _echo_limits(lim, learned_time, quiet):
    """The limits' outcome: warnings where they are exceeded, or how the path was retimed.

    Without ``--retime`` each violation is a ``keytraj: warning: limit exceeded: ...``
    line; with it, the learned trajectory's violations are said as what the retiming
    removed (``before retiming: ...``), then ``retimed: ... s instead of ... s``.
    """
    from .limits import warn_violations

    if lim.retimed:
        for v in lim.violations:
            click.echo(f"before retiming: {v}", err=True)
        click.echo(f"retimed: {lim.time[-1] - lim.time[0]:.2f} s instead of "
                   f"{learned_time[-1] - learned_time[0]:.2f} s, same path, within limits",
                   err=True)
        return
    warn_violations(lim.violations)      # keytraj: warning: limit exceeded: ...
    if not lim.violations and not quiet and (lim.max_speed is not None or
                                             lim.max_acc is not None):
        click.echo("within limits")


def _echo_timings(run):
    from ._runtime.timings import format_timings

    if run.model is not None:
        click.echo("CPU times, keytraj (Table II):")
        click.echo(format_timings(run.model.timings_))
    if run.estimator is not run.model:
        table = " (Table III)" if run.method == "gmr" else ""
        click.echo(f"CPU times, {run.method}{table}:")
        click.echo(format_timings(run.estimator.timings_))


# ------------------------------------------------------------------------------ commands
@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="keytraj")
def cli():
    """Learn one generalized robot trajectory from a few human demonstrations.

    The method is Vakanski et al. (2012): LBG key points, a Bakis HMM, DTW alignment
    and a weighted smoothing spline.
    """


@cli.command(short_help="Learn a generalized trajectory from demonstration files.")
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path),
              help="Output trajectory: .csv, .json, .npz, or a ROS 2 bag folder "
                   "(--output-format rosbag2).")
@click.option("--output-format", default=None,
              type=click.Choice(["csv", "json", "npz", "rosbag2"]),
              help="Output format (default: from the extension).")
@click.option("--method", default="keytraj", show_default=True, type=click.Choice(METHODS),
              help="The paper's method, a baseline of Section VI, or DBA (DTW barycenter "
                   "averaging).")
@click.option("--gmr-components", type=int, default=None,
              help="GMM components for --method gmr (default: BIC over 5..40).")
@click.option("--model", "model_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Also save the fitted keytraj model (keytraj-model .npz).")
@click.option("--drop-outliers", is_flag=True,
              help="Screen the demonstrations first (keytraj screen) and learn from the rest.")
@click.option("--repair-spikes", is_flag=True,
              help="Interpolate over tracking glitches (a few frames off the path and back) "
                   "before learning, with a warning naming the files.")
@click.option("--task-frames", "task_frames_path", default=None,
              type=click.Path(dir_okay=False, path_type=Path),
              help="CSV of task-frame poses per demonstration (demo,frame,x,y,z,roll,pitch,"
                   "yaw), for 'keytraj adapt'; see docs/adaptation.md.")
@group_option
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
def learn(files, output, output_format, method, gmr_components, model_path, drop_outliers,
          repair_spikes, task_frames_path, group_regex, max_speed, max_acc, retime, plot_dir,
          timings, report_path, quiet, inputs, params):
    """Learn a generalized trajectory from demonstration FILES (one per demonstration).

    \b
    Example:
      keytraj learn demos/*.csv -o generalized.csv --max-speed 250 --report run.html
    """
    from ._runtime import warmup
    from ._runtime.files import staged_outputs
    from .io import write_trajectory
    from .run import output_metadata, rests_metadata, tube_metadata

    output_format = check_output(output, output_format, inputs=files,
                                 extra=[(model_path, "model", "file"),
                                        (plot_dir, "plot folder", "folder")])
    _check_report_path(report_path)
    if group_regex is not None and not drop_outliers:
        raise click.UsageError("--group is used by --drop-outliers; add --drop-outliers "
                               "(or run 'keytraj screen --group')")
    _check_retime(retime, max_speed, max_acc)
    frames = None
    if task_frames_path is not None:    # read before fitting: a bad file is said at once
        from .adaptation import read_task_frames

        frames = read_task_frames(task_frames_path, [str(f) for f in files])
    if not needs_learner(method):
        for given, flag in ((model_path, "--model"), (plot_dir, "--plot"),
                            (task_frames_path, "--task-frames")):
            if given is not None:
                raise click.UsageError(f"{flag} needs the keytraj learner, which --method "
                                       f"{method} does not fit")
    if needs_learner(method) or report_path is not None:
        warmup.start()      # first run only: the HMM kernels compile in a second process
    run = learn_run_for(files, inputs, group_regex=group_regex, screen=report_path is not None,
                        method=method, params=params, gmr_components=gmr_components,
                        repair_spikes=repair_spikes, drop_outliers=drop_outliers,
                        max_speed=max_speed, max_acc=max_acc, retime=retime, frames=frames)
    _echo_run(run, quiet)
    est = run.estimator
    meta = output_metadata(method=method, params=(run.model or est).get_params(),
                           sources=[run.sources[i] for i in run.kept], units=run.units,
                           # the learner's tube and stops describe its own trajectory only
                           **(tube_metadata(run.model) | rests_metadata(run.model)
                              if method == "keytraj" else {}))
    with staged_outputs(new_folders=[plot_dir]):  # every output, or none
        write_trajectory(output, run.time, run.trajectory, est.columns_, format=output_format,
                         metadata=meta)
        if model_path is not None:
            run.model.save(model_path)
        if plot_dir is not None:
            from .report.plotting import plot_all

            plot_all(run.model, plot_dir, screening=run.screening if drop_outliers else None)
    if not quiet:
        click.echo((run.model or est).summary())
        click.echo(f"wrote {output}")
    if timings:
        _echo_timings(run)
    if report_path is not None:
        _write_report(report_path, run)
        if not quiet:
            click.echo(f"wrote {report_path}")


@cli.command(short_help="Screen demonstrators by speed, acceleration and jerk.")
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@group_option
@click.option("--json", "as_json", is_flag=True, help="Print a JSON object instead of a table.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Write the box plots (Figs. 5 and 10) to this PNG file.")
@click.option("--smoothing-window", type=int, default=10, show_default=True,
              help="Gaussian smoothing window in samples, as in learn.")
@input_options
@handle_errors
@with_progress
def screen(files, group_regex, as_json, plot_path, smoothing_window, inputs):
    """Screen demonstrators by speed, acceleration and jerk (Section V-A, Fig. 5).

    \b
    Example:
      keytraj screen demos/*.csv --group '_s(\\d+)_' --plot screening.png
    """
    import json

    from .screening import screen as _screen

    check_targets([(plot_path, "plot", "file")], inputs=files)
    result = _screen(inputs.read(files), groups=_groups(files, group_regex), rate=inputs.rate,
                     smoothing_window=smoothing_window)
    if as_json:
        click.echo(json.dumps(result.to_dict(), indent=2))
    else:
        click.echo(result.format_table())
    if plot_path is not None:
        from .report.plotting import plot_screening

        plot_screening(result, plot_path)


@cli.command(short_help="Compare keytraj with the baselines and the demonstrations.")
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--methods", default="keytraj,calinon,asfour,gmr", show_default=True,
              help="Comma-separated generalized trajectories to compare.")
@click.option("--ref", "refs", multiple=True, type=click.Path(path_type=Path),
              help="A demonstration (one of FILES) to DTW-scale against; repeatable. "
                   "Default: three demonstrations at the 25/50/75 % ranks of their "
                   "eq. (8) sums.")
@click.option("--gmr-components", type=int, default=None,
              help="GMM components for gmr (default: BIC over 5..40).")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON object instead of tables.")
@click.option("--plot", "plot_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="Write the heat map (Fig. 14) and bars (Fig. 15) here.")
@click.option("--timings", is_flag=True,
              help="Print the CPU time of each step (Tables II and III).")
@input_options
@learner_options
@handle_errors
@with_progress
def compare(files, methods, refs, gmr_components, as_json, plot_dir, timings, inputs,
            params):
    """Compare keytraj with the baselines and the demonstrations by eq. (8) (Figs. 14-15).

    \b
    Example:
      keytraj compare demos/*.csv --methods keytraj,calinon,asfour --json
    """
    import json

    from ._runtime.files import staged_outputs
    from .baselines.methods import comparison_to_dict, format_comparison, run_comparison

    names = _method_names(methods)
    references = None
    if refs:
        resolved = [Path(f).resolve() for f in files]
        references = []
        for r in refs:
            if Path(r).resolve() not in resolved:
                raise click.BadParameter(f"{r} is not one of the FILES", param_hint="'--ref'")
            references.append(resolved.index(Path(r).resolve()))
    check_targets([(plot_dir, "plot folder", "folder")], inputs=files)
    report = run_comparison(inputs.read(files), names, references=references, rate=inputs.rate,
                            gmr_components=gmr_components, params=params)
    if as_json:
        click.echo(json.dumps(comparison_to_dict(report, timings=timings), indent=2))
    else:
        click.echo(format_comparison(report, timings=timings))
    if plot_dir is not None:
        from .report.plotting import plot_comparison

        with staged_outputs(new_folders=[plot_dir]):
            Path(plot_dir).mkdir(parents=True, exist_ok=True)
            plot_comparison(report["results"], plot_dir)


@cli.command(short_help="Write the paper's figures from files or a saved model.")
@click.argument("files", nargs=-1, type=click.Path(path_type=Path))
@click.option("--model", "model_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="A model saved by 'keytraj learn --model' (instead of FILES).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              default=Path("keytraj-plots"), show_default=True, help="Folder for the PNGs.")
@group_option
@input_options
@learner_options
@handle_errors
@with_progress
def plot(files, model_path, out, group_regex, inputs, params):
    """Write the paper's figures (Figs. 2, 5-10) as PNG files, from FILES or a saved model.

    \b
    Example:
      keytraj plot --model model.npz --out figures
    """
    from ._runtime.files import staged_outputs
    from .learner import TrajectoryLearner
    from .model_io import model_file_errors
    from .report.plotting import plot_all

    if (model_path is None) == (not files):
        raise click.UsageError("give either demonstration FILES or --model, not both")
    check_targets([(out, "plot folder", "folder")],
                  inputs=list(files) + ([model_path] if model_path is not None else []))
    screening = None
    if model_path is not None:
        model = TrajectoryLearner.load(model_path)
    else:
        from .screening import screen as _screen

        demos = inputs.read(files)
        model = TrajectoryLearner(rate=inputs.rate, **params).fit(demos)
        screening = _screen(demos, groups=_groups(files, group_regex), rate=inputs.rate,
                            smoothing_window=model.smoothing_window)
    with model_file_errors(model_path), staged_outputs(new_folders=[out]):
        written = plot_all(model, out, screening=screening)  # every figure, or none
    for name, path in written.items():
        click.echo(f"{name}: {path}")


@cli.command(short_help="Run the paper's two painting experiments on synthetic data.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              default=Path("keytraj-demo"), show_default=True,
              help="Folder for the demonstrations and generalized trajectories (CSV).")
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed of the data.")
@click.option("--quick", is_flag=True,
              help="Shorter demonstrations (30 % of the length), no GMM/GMR baseline.")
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

    The demonstrations go to OUT/panel/*.csv and OUT/nonplanar/*.csv (a set to try
    ``keytraj learn`` on), the generalized trajectories to OUT/<set>_generalized.csv.

    \b
    Example:
      keytraj demo --quick --out keytraj-demo
    """
    from ._runtime import warmup
    from .demo import run_demo

    warmup.start()          # first run only: the HMM kernels compile in a second process
    run_demo(out, seed=seed, duration_scale=0.3 if quick else 1.0, echo=click.echo,
             preset=preset, with_gmr=not quick, plot_dir=plot_dir)


@cli.command(short_help="Learn from files and write one self-contained HTML report.")
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="The HTML report to write (one self-contained file).")
@click.option("--method", default="keytraj", show_default=True, type=click.Choice(METHODS),
              help="The generalized trajectory the report is about, as in learn.")
@click.option("--gmr-components", type=int, default=None,
              help="GMM components for gmr (default: BIC over 5..40).")
@click.option("--drop-outliers", is_flag=True,
              help="Learn only from the demonstrations the screening keeps.")
@group_option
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
def report(files, output, method, gmr_components, drop_outliers, group_regex, max_speed,
           max_acc, retime, with_compare, methods, quiet, inputs, params):
    """Learn from FILES and write one self-contained HTML report of the run.

    The report shows the inputs and warnings, the trajectory in 3-D with the
    demonstrations' variability, the screening, how it was learned (key points,
    HMM, DTW, weights), the robot limits, the timings and every parameter; with
    --compare also the eq. (8) comparison (Figs. 14 and 15).

    \b
    Example:
      keytraj report demos/*.csv -o report.html --max-speed 250 --retime
    """
    _check_report_path(output)
    if group_regex is not None and not drop_outliers:
        raise click.UsageError("--group is used by --drop-outliers; add --drop-outliers")
    _check_retime(retime, max_speed, max_acc)
    names = _method_names(methods) if with_compare else None
    run = learn_run_for(files, inputs, group_regex=group_regex, screen=True, method=method,
                        params=params, gmr_components=gmr_components,
                        drop_outliers=drop_outliers, max_speed=max_speed, max_acc=max_acc,
                        retime=retime, compare=names)
    _write_report(output, run)
    if not quiet:
        click.echo(f"wrote {output}")


def learn_run_for(files, inputs, *, group_regex=None, **kwargs):
    """:func:`keytraj.run.learn_run` on FILES read with ``inputs``."""
    from .run import learn_run

    return learn_run(inputs.read(files), rate=inputs.rate, groups=_groups(files, group_regex),
                     **kwargs)


@cli.command(short_help="Learn one task per folder, many at once on Dask.")
@click.argument("task_dirs", nargs=-1, required=True,
                type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("-o", "--output", "out_dir", required=True,
              type=click.Path(file_okay=False, path_type=Path),
              help="Output folder: <task>/trajectory.csv, model.npz, summary.json, and "
                   "batch.json.")
@click.option("--scheduler", default=None,
              help="Address of a running Dask scheduler (tcp://HOST:PORT); default: a "
                   "local cluster.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Worker processes of the local cluster (default: one per core).")
@click.option("--serial", is_flag=True, help="Learn the tasks one after another, without Dask.")
@click.option("--force", is_flag=True, help="Re-learn tasks whose inputs have not changed.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar and no table.")
@input_options
@learner_options
@handle_errors
def batch(task_dirs, out_dir, scheduler, workers, serial, force, quiet, inputs, params):
    """Learn one task per TASK_DIR (its demonstration files), many at once on Dask.

    Each task gets OUT_DIR/<task>/trajectory.csv, model.npz and summary.json;
    OUT_DIR/batch.json has one row per task. Tasks whose inputs and options have
    not changed since the last run are skipped (--force re-learns them).

    \b
    Example:
      keytraj batch cell/program_* -o learned/ --workers 2
    """
    from .batch import BatchInterrupted, exit_status, format_table, learn_many

    if serial and scheduler is not None:
        raise click.UsageError("--serial and --scheduler exclude each other")
    if not out_dir.parent.is_dir():
        raise DataError(f"{out_dir}: the folder {out_dir.parent} does not exist")
    load = {"fmt": inputs.fmt, "markers": inputs.markers, "topic": inputs.topic,
            "frame": inputs.frame, "orientation": inputs.orientation, "units": inputs.units,
            "input_units": inputs.input_units, "columns": inputs.columns}
    show = not quiet and sys.stderr.isatty()
    bar = click.progressbar(length=len(task_dirs), label="learning", file=sys.stderr) \
        if show else None
    if bar is not None:
        bar.__enter__()
    interrupted = False
    try:
        rows = learn_many(list(task_dirs), False if serial else scheduler, out_dir=out_dir,
                          rate=inputs.rate, load_options=load, force=force, n_workers=workers,
                          on_result=(lambda row: bar.update(1)) if bar else None, **params)
    except BatchInterrupted as stop:  # Ctrl-C: the cluster is closed, batch.json written
        rows, interrupted = stop.rows, True
    finally:
        if bar is not None:
            bar.__exit__(None, None, None)
    if not quiet:
        click.echo(format_table(rows))
        click.echo(f"wrote {out_dir / 'batch.json'}")
    if interrupted:
        click.echo("keytraj: interrupted: the finished tasks are kept", err=True)
    click.get_current_context().exit(130 if interrupted else exit_status(rows))


@cli.command(short_help="Turn a trajectory into the checked joint trajectory of a robot.")
@click.argument("input_path", metavar="INPUT", type=click.Path(path_type=Path))
@click.option("--robot", default="ur5", show_default=True,
              type=click.Choice(["ur5", "ur10", "panda", "xarm7"]),
              help="A robot description of example-robot-data (the name shown with --urdf).")
@click.option("--urdf", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Any URDF file instead (needs --tool-frame).")
@click.option("--tool-frame", default=None,
              help="The frame --tcp is given in (default: the flange: tool0, panda_link8, "
                   "link_eef).")
@click.option("--base", default=None,
              help="The robot's root frame in the trajectory's frame: x,y,z,roll,pitch,yaw "
                   "(trajectory units, degrees); default 0,0,0,0,0,0.")
@click.option("--tcp", default=None,
              help="The tool centre point in the tool frame: x,y,z,roll,pitch,yaw "
                   "(trajectory units, degrees); default the flange.")
@click.option("--units", type=click.Choice(["mm", "m"]), default=None,
              help="Units of the trajectory when the file does not state them (CSV, model).")
@click.option("--tool-orientation", default=None,
              help="roll,pitch,yaw (degrees) of the TCP for every sample, instead of the "
                   "trajectory's; default for positions only: 180,0,0 (pointing down).")
@click.option("--free-tool-axis", is_flag=True,
              help="Leave the rotation about the tool axis free (a symmetric tool); it "
                   "is used to stay away from joint limits.")
@click.option("--tool-axis", type=click.Choice(["z", "x", "y"]), default="z",
              show_default=True,
              help="The TCP frame's axis that is the tool's axis, for --free-tool-axis.")
@click.option("--retime", is_flag=True,
              help="Slow the path down until the joint speed and acceleration limits hold.")
@click.option("--max-joint-acc", default=None,
              help="Joint acceleration limits (rad/s^2): one value, or one per joint "
                   "(default: the Panda's published limits; none for the others).")
@click.option("--min-singular-value", type=float, default=0.01, show_default=True,
              help="Singularity margin below which a sample fails (docs/robot.md).")
@click.option("--place-base", "region", default=None,
              help="Search the base in x0:x1,y0:y1,z0:z1[,yaw0:yaw1] (trajectory units, "
                   "degrees), with the roll and pitch of --base; prints the pose found.")
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path),
              help="The joint trajectory: CSV (t and one column per joint, radians) or a "
                   "ROS 2 bag folder (--output-format rosbag2).")
@click.option("--output-format", default="csv", show_default=True,
              type=click.Choice(["csv", "rosbag2"]),
              help="rosbag2: one trajectory_msgs/JointTrajectory on /keytraj/joint_trajectory.")
@click.option("--json", "json_path", default=None,
              help="Write the feasibility summary (every violation with its span) to this "
                   "JSON file ('-': print it).")
@click.option("--report", "report_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Write an HTML report: the robot along the path, joints "
                                 "against limits, margins.")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing but errors and warnings.")
@handle_errors
def robot(input_path, robot, urdf, tool_frame, base, tcp, units, tool_orientation,
          free_tool_axis, tool_axis, retime, max_joint_acc, min_singular_value, region, output,
          output_format, json_path, report_path, quiet):
    """Turn a trajectory (INPUT: keytraj learn's output or model) into robot joints.

    Inverse kinematics on Pinocchio with a description of example-robot-data (or
    --urdf), checked for reach, joint limits, speed and acceleration, singularities,
    continuity and self-collision. An infeasible path exits with status 2 and the
    first violation; --json lists them all. Needs: pip install 'keytraj[robot]'.

    \b
    Example:
      keytraj robot gen.csv --units mm --robot ur5 --base=230,733,-2,0,0,137 \\
          --tcp 0,0,100,180,0,0 -o joints.csv --json summary.json --report robot.html
    """
    from .robot._run import run_robot

    run = run_robot(input_path, output, robot=robot, urdf=urdf, tool_frame=tool_frame,
                    base=base, tcp=tcp, units=units, tool_orientation=tool_orientation,
                    free_tool_axis=free_tool_axis, tool_axis=tool_axis, retime=retime,
                    max_joint_acc=max_joint_acc, min_singular_value=min_singular_value,
                    region=region, output_format=output_format, json_path=json_path,
                    report_path=report_path, command=command_line())
    for line in run.lines(quiet):
        click.echo(line)
    if run.error:
        raise DataError(run.error)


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


@cli.command(short_help="Adapt a learned model to a new scene: frames, start, goal, via.")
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
@click.option("--timing", default="scaled", show_default=True,
              type=click.Choice(["scaled", "learned"]),
              help="With task frames: 'scaled' times every stretch whose length changed "
                   "by the demonstrations' own law of time against length; 'learned' keeps "
                   "the learned time axis.")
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
def adapt(model_path, set_frames, start, goal, vias, timing, output, output_format,
          adapted_model, as_json, report_path, max_speed, max_acc, retime, quiet):
    """Adapt a learned model to a new scene: frame poses, start, goal and via poses.

    The shape is kept in the frame each part of the task belongs to; start, goal
    and via poses are met exactly (docs/adaptation.md).

    \b
    Example:
      keytraj adapt m.npz --set-frame part=650,40,0,0,0,0.5 --start 150,-450,450 \\
          --via 12.5:640,20,30 -o new.csv --json
    """
    import json

    from ._runtime.files import staged_outputs
    from .io import write_trajectory
    from .learner import TrajectoryLearner
    from .limits import apply_limits
    from .run import output_metadata, tube_metadata

    output_format = check_output(output, output_format, inputs=[model_path],
                                 extra=[(adapted_model, "model", "file"),
                                        (report_path, "report", "file")])
    _check_report_path(report_path)
    _check_retime(retime, max_speed, max_acc)
    frames, start_pose, goal_pose, via = _adapt_arguments(set_frames, start, goal, vias)
    model = TrajectoryLearner.load(model_path)
    new = model.adapt(frames=frames, start=start_pose, goal=goal_pose, via=via, timing=timing)
    limits = apply_limits(new.time_, new.trajectory_, new.columns_, max_speed=max_speed,
                          max_acc=max_acc, retime=retime)
    _echo_limits(limits, new.time_, quiet or as_json)
    info = new.adaptation_
    meta = output_metadata(method="keytraj adapt", params=new.get_params(),
                           sources=[str(model_path)], model=str(model_path), adaptation=info,
                           **tube_metadata(new))
    with staged_outputs():
        write_trajectory(output, limits.time, limits.trajectory, new.columns_,
                         format=output_format, metadata=meta)
        if adapted_model is not None:
            new.save(adapted_model)
        if report_path is not None:
            from .adaptation.report import write_adaptation_report

            write_adaptation_report(report_path, model, new, command=command_line(),
                                    result=(limits.time, limits.trajectory))
    if as_json:
        click.echo(json.dumps({"output": str(output), "samples": int(limits.time.size),
                               "duration": float(limits.time[-1] - limits.time[0]),
                               "retimed": limits.retimed,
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
    """Console-script entry point: exit 0, 1 (failures), 2 (bad input) or 130 (Ctrl-C)."""
    try:
        rv = cli.main(args=argv, prog_name="keytraj", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("keytraj: interrupted", err=True)
        sys.exit(130)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    sys.exit(rv if isinstance(rv, int) else 0)


if __name__ == "__main__":  # pragma: no cover
    main()
