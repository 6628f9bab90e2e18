"""Learn many tasks at once on dask.distributed (``keytraj batch``).

A *task* is a folder of demonstration files, learned exactly as ``keytraj learn
FILES`` would learn them (same loader, same options, same learner).  Each task's
results go to ``OUT_DIR/<task>/``:

* ``trajectory.csv``: the generalized trajectory, as ``keytraj learn -o`` writes it;
* ``model.npz``: the fitted model (:mod:`keytraj.model_io`);
* ``summary.json``: status, frames, seconds, warnings, the error if any, and the
  content hash of the inputs and options;

and ``OUT_DIR/batch.json`` holds one row per task (:data:`ROW_FIELDS`).

Scheduling
----------
Tasks are independent, so they are farmed out whole: by default a
:class:`distributed.LocalCluster` with one single-threaded worker *process* per
core (the learner is numba code that releases the GIL, but NumPy glue, file
reading and memory are per process, and a task that runs out of memory takes only
its own worker down).  Pass an existing :class:`distributed.Client`, or a scheduler
address ``tcp://HOST:PORT``, to use a running cluster.

Failures and re-runs
--------------------
* A task whose data are bad (or that raises anything, a ``MemoryError`` included)
  is recorded with ``status = "failed"`` and a one-line ``error``; the others go on.
* A worker that dies (killed, or over its memory limit) is replaced by the nanny
  and its task re-run elsewhere by the scheduler; a task that kills
  ``distributed.scheduler.allowed-failures`` (default 3) workers in a row is
  recorded as failed.
* A task whose ``summary.json`` records success with the same content hash (the
  bytes of every input file, their names, the options and the keytraj version) is
  skipped (``status = "skipped"``); ``force=True`` re-learns it.  A failed task is
  always re-learned.
* Ctrl-C (``KeyboardInterrupt``) cancels the tasks not yet finished, closes the
  cluster (its worker processes ignore the terminal's SIGINT, so that only this
  process handles it), writes ``batch.json`` with the finished tasks and the others
  as ``"interrupted"``, and raises :class:`BatchInterrupted` carrying those rows.
* :func:`exit_status` is 1 when any task failed: ``keytraj batch`` exits with it.

Without the ``batch`` extra (dask.distributed) only the serial path
(``client=False``, ``keytraj batch --serial``) runs; asking for a cluster raises
:class:`keytraj._runtime.extras.MissingExtraError` naming the install command.

The library entry point is :func:`learn_many`; :func:`learn_task` runs one task in
the calling process (the serial path, and what every worker runs).
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import signal
import threading
import time as _time
import traceback
import uuid
import warnings
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["learn_many", "learn_task", "task_files", "task_hash", "TaskSpec", "ROW_FIELDS",
           "DEMO_EXTENSIONS", "STATUSES", "BatchInterrupted", "exit_status", "format_table",
           "local_cluster"]

#: Extensions of demonstration files picked up in a task folder (any case); a
#: sub-folder with a ``metadata.yaml`` (a ROS 2 bag) counts too.
DEMO_EXTENSIONS = (".csv", ".txt", ".dat", ".npz", ".c3d", ".bag")

#: The fields of one row of ``batch.json`` (and of ``summary.json``).
ROW_FIELDS = ("task", "status", "frames", "n_demonstrations", "seconds", "warnings", "error",
              "hash", "source")

#: The statuses of a row: learned, skipped (unchanged since a successful run), failed,
#: and not run because the batch was interrupted.
STATUSES = ("ok", "skipped", "failed", "interrupted")

_SUMMARY = "summary.json"
_TRAJECTORY = "trajectory.csv"
_MODEL = "model.npz"


@dataclass
class TaskSpec:
    """One task: a name (its output folder) and its demonstration files."""

    name: str
    files: list
    source: str = ""
    hash: str = ""
    params: dict = field(default_factory=dict)


def task_files(task_dir) -> list[Path]:
    """Return the demonstration files of a task folder, sorted by name.

    Files with one of :data:`DEMO_EXTENSIONS` and ROS 2 bag folders directly in
    ``task_dir`` (not in sub-folders); hidden files are ignored.
    """
    task_dir = Path(task_dir)
    out = []
    for p in sorted(task_dir.iterdir()):
        if p.name.startswith("."):
            continue
        if p.is_file() and p.suffix.lower() in DEMO_EXTENSIONS:
            out.append(p)
        elif p.is_dir() and (p / "metadata.yaml").is_file():
            out.append(p)
    return out


def _file_digest(h, path: Path):
    if path.is_dir():
        for sub in sorted(path.rglob("*")):
            if sub.is_file():
                h.update(str(sub.relative_to(path)).encode())
                _file_digest(h, sub)
        return
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)


def task_hash(files, options: dict) -> str:
    """SHA-256 of the inputs and options of a task (hex).

    Covers the keytraj version, every option (``options``, JSON with sorted keys)
    and, for each file in order, its name and its bytes: a changed, added,
    removed or renamed file, or any changed option, changes the hash.
    """
    from . import __version__

    h = hashlib.sha256()
    h.update(f"keytraj {__version__}\n".encode())
    h.update(json.dumps(options, sort_keys=True, default=str).encode())
    for f in files:
        f = Path(f)
        h.update(b"\0" + f.name.encode() + b"\0")
        _file_digest(h, f)
    return h.hexdigest()


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, MemoryError):
        return "out of memory" + (f": {exc}" if str(exc) else "")
    text = str(exc).strip().splitlines()
    msg = text[0] if text else ""
    name = type(exc).__name__
    if name in ("InputError", "ValueError") and msg:
        return msg
    return f"{name}: {msg}" if msg else name


def _load(files, load_options):
    """Read the demonstrations of a task as ``keytraj learn`` reads them."""
    from .inputs import load_inputs, select_columns

    opts = dict(load_options)
    columns = opts.pop("columns", None)
    demos = load_inputs(files, **opts)
    return select_columns(demos, columns)


def _previous(out: Path, digest: str):
    """Return the summary of an earlier successful run with the same hash, else None."""
    try:
        prev = json.loads((out / _SUMMARY).read_text())
    except (OSError, ValueError):
        return None
    if prev.get("hash") == digest and prev.get("status") == "ok" \
            and (out / _TRAJECTORY).is_file() and (out / _MODEL).is_file():
        return prev
    return None


def _write_json(path: Path, obj):
    from ._runtime.files import atomic_write

    data = (json.dumps(obj, indent=2, default=str) + "\n").encode()
    atomic_write(path, lambda fh: fh.write(data))


def learn_task(spec: TaskSpec, out_dir=None, *, load_options=None, params=None,
               rate=None, force=False):
    """Learn one task in this process; never raises for a problem of the task.

    Parameters
    ----------
    spec : TaskSpec
        Name, files and content hash (see :func:`learn_many`).
    out_dir : path-like, optional
        The batch output folder; the task writes ``out_dir/<name>/``.  ``None``:
        nothing is written and the row carries the result (``time``, ``trajectory``,
        ``columns``).
    load_options : dict, optional
        Options of :func:`keytraj.inputs.load_inputs` (``fmt``, ``markers``, ...) and
        ``columns``.
    params : dict, optional
        :class:`~keytraj.learner.TrajectoryLearner` parameters.
    rate : float, optional
        The learner's ``rate`` (and the readers' rate for files without time).
    force : bool
        Re-learn even when an earlier run with the same hash succeeded.

    Returns
    -------
    dict
        A row with the fields :data:`ROW_FIELDS`; ``status`` is ``"ok"``,
        ``"skipped"`` or ``"failed"``.
    """
    from ._validation import KeytrajWarning

    params = dict(params or {})
    load_options = dict(load_options or {})
    row = _row(spec, "failed")
    out = None if out_dir is None else Path(out_dir) / spec.name
    if out is not None and not force:
        prev = _previous(out, spec.hash)
        if prev is not None:
            row.update({k: prev.get(k, row[k]) for k in ("frames", "n_demonstrations",
                                                          "seconds", "warnings")})
            row["status"] = "skipped"
            return row
    start = _time.perf_counter()
    caught = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", KeytrajWarning)
            from .learner import TrajectoryLearner

            if len(spec.files) < 2:
                from ._validation import InputError

                raise InputError(f"needs at least 2 demonstration files, found "
                                 f"{len(spec.files)}", path=spec.source or spec.name)
            demos = _load([str(f) for f in spec.files], {**load_options, "rate": rate})
            model = TrajectoryLearner(rate=rate, **params).fit(demos)
        row["frames"] = int(sum(int(d.data.shape[0]) for d in demos))
        if out is None:
            row.update(time=model.time_, trajectory=model.trajectory_,
                       columns=list(model.columns_))
        else:
            from . import __version__
            from .io import write_trajectory

            out.mkdir(parents=True, exist_ok=True)
            meta = {"keytraj_version": __version__, "method": "keytraj",
                    "params": model.get_params(), "sources": [str(f) for f in spec.files],
                    "units": getattr(demos[0], "units", None)}
            write_trajectory(out / _TRAJECTORY, model.time_, model.trajectory_,
                             model.columns_, format="csv", metadata=meta)
            model.save(out / _MODEL)
        row["status"] = "ok"
    except Exception as exc:  # a task's problem is recorded, never raised
        row["error"] = _one_line(exc)
        if not isinstance(exc, (ValueError, OSError, MemoryError)):
            row["traceback"] = traceback.format_exc(limit=8)
    row["warnings"] = [str(w.message) for w in caught
                       if issubclass(w.category, KeytrajWarning)]
    row["seconds"] = round(_time.perf_counter() - start, 3)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        _write_json(out / _SUMMARY, {k: row.get(k) for k in ROW_FIELDS}
                    | ({"traceback": row["traceback"]} if "traceback" in row else {}))
    return row


def _specs(tasks, load_options, params, rate):
    """TaskSpec for every task folder (unique names: ``name``, ``name-2``, ...)."""
    specs, used = [], set()
    options = {"load": {k: v for k, v in sorted(load_options.items())},
               "params": params, "rate": rate}
    for t in tasks:
        if isinstance(t, TaskSpec):
            spec = t
        else:
            p = Path(t)
            files = task_files(p) if p.is_dir() else []
            spec = TaskSpec(name=p.resolve().name or "task", files=files, source=str(p))
        name, k = spec.name, 2
        while name in used:
            name, k = f"{spec.name}-{k}", k + 1
        used.add(name)
        spec.name = name
        spec.hash = spec.hash or task_hash(spec.files, options)
        specs.append(spec)
    return specs


def _row(spec, status, error=None):
    """Return a row of ``spec`` for a task that produced none itself."""
    return {"task": spec.name, "status": status, "frames": 0,
            "n_demonstrations": len(spec.files), "seconds": 0.0, "warnings": [],
            "error": error, "hash": spec.hash, "source": spec.source}


def _killed_row(spec, exc):
    return _row(spec, "failed", f"worker died running this task ({type(exc).__name__}; "
                                "out of memory?)")


class BatchInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`learn_many`; ``rows`` holds every task's row.

    The finished tasks have their rows (and their outputs); the others have
    ``status = "interrupted"``.  ``batch.json`` was written with these rows.
    """

    def __init__(self, rows):
        super().__init__(f"interrupted: {sum(r['status'] == 'interrupted' for r in rows)} of "
                         f"{len(rows)} tasks not run")
        self.rows = rows


def learn_many(tasks, client=None, *, out_dir=None, rate=None, load_options=None,
               force=False, n_workers=None, on_result=None, retries=1, **params):
    """Learn every task, in parallel on dask.distributed.

    Parameters
    ----------
    tasks : sequence of path-like or TaskSpec
        Task folders (their demonstration files: :func:`task_files`), or specs.
    client : distributed.Client, str, False or None
        A client, a scheduler address (``"tcp://HOST:PORT"``), ``False`` to run
        serially in this process (no Dask), or ``None``: a temporary
        :class:`~distributed.LocalCluster` of ``n_workers`` single-threaded worker
        processes (default one per core), closed at the end.
    out_dir : path-like, optional
        Output folder (``<task>/trajectory.csv``, ``model.npz``, ``summary.json`` and
        ``batch.json``).  ``None``: nothing written, the rows carry the results.
    rate : float, optional
        As ``keytraj learn --rate``.
    load_options : dict, optional
        Reader options as ``keytraj learn``'s (``fmt``, ``markers``, ``topic``,
        ``frame``, ``orientation``, ``units``, ``input_units``, ``columns``).
    force : bool
        Re-learn tasks that an earlier run already learned from the same inputs.
    n_workers : int, optional
        Worker processes of the temporary cluster (``client=None`` only).
    on_result : callable, optional
        Called with each row as its task finishes (progress reporting).
    retries : int, default 1
        Dask re-runs of a task whose *function* raised on the worker (the task
        function itself catches every error of the task; this covers e.g. a
        worker's lost connection).  Worker deaths are retried by the scheduler.
    **params
        :class:`~keytraj.learner.TrajectoryLearner` parameters.

    Returns
    -------
    list of dict
        One row per task, in the order of ``tasks`` (fields :data:`ROW_FIELDS`);
        :func:`exit_status` tells whether any failed.

    Raises
    ------
    BatchInterrupted
        On Ctrl-C, once the cluster is closed and ``batch.json`` written; its
        ``rows`` are the finished tasks' and ``"interrupted"`` ones.
    keytraj._runtime.extras.MissingExtraError
        When ``client`` is not False and dask.distributed is not installed.
    """
    opts = {"fmt": None, "markers": None, "topic": None, "frame": None,
            "orientation": "rpy", "units": None, "input_units": None, "columns": None}
    opts.update(load_options or {})
    specs = _specs(tasks, opts, params, rate)
    if out_dir is not None:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
    kwargs = dict(load_options=opts, params=params, rate=rate, force=force)
    rows = [None] * len(specs)
    started = _time.time()

    def done(i, row):
        rows[i] = row
        if on_result is not None:
            on_result(row)

    try:
        if client is False:
            for i, spec in enumerate(specs):
                done(i, learn_task(spec, out_dir, **kwargs))
        else:
            _learn_on_dask(specs, client, out_dir, kwargs, n_workers, retries, done)
    except KeyboardInterrupt:
        with _sigint_ignored():  # a second Ctrl-C must not break the cleanup either
            rows = [r if r is not None else _finished_meanwhile(spec, out_dir, started)
                    for r, spec in zip(rows, specs)]
            _write_batch_json(out_dir, rows)
        raise BatchInterrupted(rows) from None
    _write_batch_json(out_dir, rows)
    return rows


def _finished_meanwhile(spec, out_dir, started):
    """Return the row of a task whose worker finished it while the batch was interrupted.

    Its ``summary.json`` was written during this batch, with this task's hash; any
    other task gets an ``"interrupted"`` row.
    """
    if out_dir is not None:
        path = Path(out_dir) / spec.name / _SUMMARY
        try:
            if path.stat().st_mtime >= started:
                prev = json.loads(path.read_text())
                if prev.get("hash") == spec.hash and prev.get("status") in ("ok", "failed"):
                    return {k: prev.get(k) for k in ROW_FIELDS}
        except (OSError, ValueError):
            pass
    return _row(spec, "interrupted")


def _write_batch_json(out_dir, rows):
    if out_dir is not None:
        table = [{k: r.get(k) for k in ROW_FIELDS} for r in rows]
        _write_json(Path(out_dir) / "batch.json", {"tasks": table})


@contextlib.contextmanager
def _sigint_ignored():
    """Ignore SIGINT inside the block (in the main thread; elsewhere do nothing).

    Processes started inside it inherit the ignored signal (an ignored signal stays
    ignored across ``exec``, and Python keeps it so), which is how the worker
    processes of :func:`local_cluster` leave Ctrl-C to the process that owns them.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def local_cluster(n_workers=None):
    """Start the cluster of :func:`learn_many`: single-threaded worker processes.

    Parameters
    ----------
    n_workers : int, optional
        Worker processes; default one per core.

    Returns
    -------
    distributed.LocalCluster
        No fixed port: the scheduler, the workers and the scheduler's HTTP server
        (its dashboard is off) listen on free ports of 127.0.0.1 chosen by the
        system, so that several batches (or test runs) can run side by side.  The
        workers' sampling profiler is off (nothing reads it without a dashboard)
        and they ignore SIGINT (Ctrl-C is the owner's to handle).

    Raises
    ------
    keytraj._runtime.extras.MissingExtraError
        Without the ``batch`` extra.
    """
    dask = _require_distributed()
    from distributed import LocalCluster

    n = n_workers or os.cpu_count() or 1
    with dask.config.set({"distributed.worker.profile.enabled": False}), _sigint_ignored():
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                            host="127.0.0.1", dashboard_address="127.0.0.1:0",
                            scheduler_kwargs={"dashboard": False},
                            silence_logs=logging.ERROR)


def _ignore_sigint_in_new_workers(client):
    """Make the workers that replace dead ones ignore SIGINT too (a worker plugin).

    The first workers of :func:`local_cluster` inherit the ignored signal; a
    replacement is started later, by the nanny, with Python's default handler.
    """
    from distributed import WorkerPlugin

    class IgnoreSigint(WorkerPlugin):  # defined here: pickled by value, never imported
        name = "keytraj-ignore-sigint"

        def setup(self, worker):
            import signal
            import threading

            if threading.current_thread() is threading.main_thread():
                signal.signal(signal.SIGINT, signal.SIG_IGN)

    register = getattr(client, "register_plugin", None) or client.register_worker_plugin
    register(IgnoreSigint())


def _require_distributed():
    """Return the ``dask`` module once ``distributed`` is known to import."""
    from ._runtime.extras import require

    what = "learning tasks on a Dask cluster (keytraj batch)"
    alternative = ("learn them one after another in this process: keytraj batch --serial "
                   "(client=False)")
    dask = require("dask", "batch", what, alternative=alternative)
    require("distributed", "batch", what, alternative=alternative)
    return dask


def _learn_on_dask(specs, client, out_dir, kwargs, n_workers, retries, done):
    """Run every task on ``client`` (None: a :func:`local_cluster`), ``done(i, row)`` each."""
    _require_distributed()
    from distributed import Client, as_completed

    own_cluster = own_client = futures = None
    interrupted = False
    try:
        if client is None:
            own_cluster = local_cluster(n_workers)
            client = own_client = Client(own_cluster)
            _ignore_sigint_in_new_workers(client)
        elif isinstance(client, str):
            client = own_client = Client(client)
        futures = {}
        for i, spec in enumerate(specs):
            # a fresh key per run: a finished key still known to the scheduler
            # would hand back the previous run's row
            fut = client.submit(learn_task, spec, out_dir, **kwargs, pure=False,
                                retries=retries,
                                key=f"keytraj-{spec.name}-{uuid.uuid4().hex[:12]}")
            futures[fut] = i
        # the results come with the futures: no blocking Future.result() call, inside
        # which a Ctrl-C would reach dask's own event-loop machinery
        for fut, row in as_completed(futures, with_results=True, raise_errors=False):
            i = futures[fut]
            if fut.status == "error":  # KilledWorker and other scheduler failures
                # the exception, or (type, exception, traceback) in recent versions
                exc = row[1] if isinstance(row, tuple) else row
                row = _killed_row(specs[i], exc)
                if out_dir is not None:
                    out = Path(out_dir) / specs[i].name
                    out.mkdir(parents=True, exist_ok=True)
                    _write_json(out / _SUMMARY, row)
            done(i, row)
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        with _quiet_logs() if interrupted else contextlib.nullcontext():
            _close(client, futures, own_client, own_cluster)


def _close(client, futures, own_client, own_cluster):
    """Cancel what is left of ``futures``, close the client and the cluster we started."""
    with _sigint_ignored():
        if futures and client is not None:
            with contextlib.suppress(Exception):
                client.cancel(list(futures))
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()


@contextlib.contextmanager
def _quiet_logs():
    """Silence tornado's and dask's loggers.

    After a Ctrl-C they report the cancelled calls, whose tracebacks the user of
    ``keytraj batch`` should not see.
    """
    loggers = [logging.getLogger(name) for name in ("tornado.application", "distributed")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)


def exit_status(rows) -> int:
    """Return the exit status of ``keytraj batch`` for ``rows``: 1 if any task failed, else 0."""
    return int(any(r["status"] == "failed" for r in rows))


def format_table(rows) -> str:
    """Return the final table of ``keytraj batch``: one line per task, then the counts.

    The last line names the failed tasks when there are any (``keytraj batch``
    then exits with status 1, :func:`exit_status`), and says how many were not run
    when the batch was interrupted.
    """
    head = f"{'task':<24}{'status':<12}{'frames':>9}{'seconds':>9}  warnings / error"
    lines = [head]
    for r in rows:
        note = r.get("error") or (f"{len(r['warnings'])} warning(s): {r['warnings'][0]}"
                                  if r.get("warnings") else "")
        lines.append(f"{r['task'][:23]:<24}{r['status']:<12}{r['frames']:>9}"
                     f"{r['seconds']:>9.2f}  {note}".rstrip())
    n = {s: sum(r["status"] == s for r in rows) for s in STATUSES}
    counts = (f"{len(rows)} tasks: {n['ok']} learned, {n['skipped']} skipped (unchanged), "
              f"{n['failed']} failed")
    if n["interrupted"]:
        counts += f", {n['interrupted']} not run (interrupted)"
    lines.append(counts)
    failed = [r["task"] for r in rows if r["status"] == "failed"]
    if failed:
        shown = ", ".join(failed[:10]) + (f" and {len(failed) - 10} more" if len(failed) > 10
                                          else "")
        lines.append(f"FAILED: {len(failed)} of {len(rows)} tasks ({shown}); the errors are in "
                     "each task's summary.json")
    return "\n".join(lines)
