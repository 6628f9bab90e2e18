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
  skipped (``status = "skipped"``); ``force=True`` re-learns it.

The library entry point is :func:`learn_many`; :func:`learn_task` runs one task in
the calling process (the serial path, and what every worker runs).
"""
from __future__ import annotations

import hashlib
import json
import logging
import os
import time as _time
import traceback
import uuid
import warnings
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["learn_many", "learn_task", "task_files", "task_hash", "TaskSpec", "ROW_FIELDS",
           "DEMO_EXTENSIONS"]

#: Extensions of demonstration files picked up in a task folder (any case); a
#: sub-folder with a ``metadata.yaml`` (a ROS 2 bag) counts too.
DEMO_EXTENSIONS = (".csv", ".txt", ".dat", ".npz", ".c3d", ".bag")

#: The fields of one row of ``batch.json`` (and of ``summary.json``).
ROW_FIELDS = ("task", "status", "frames", "n_demonstrations", "seconds", "warnings", "error",
              "hash", "source")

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
    row = {"task": spec.name, "status": "failed", "frames": 0,
           "n_demonstrations": len(spec.files), "seconds": 0.0, "warnings": [],
           "error": None, "hash": spec.hash, "source": spec.source}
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


def _killed_row(spec, exc):
    return {"task": spec.name, "status": "failed", "frames": 0,
            "n_demonstrations": len(spec.files), "seconds": 0.0, "warnings": [],
            "error": f"worker died running this task ({type(exc).__name__}; out of "
                     "memory?)", "hash": spec.hash, "source": spec.source}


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
        One row per task, in the order of ``tasks`` (fields :data:`ROW_FIELDS`).
    """
    opts = {"fmt": None, "markers": None, "topic": None, "frame": None,
            "orientation": "rpy", "units": None, "input_units": None, "columns": None}
    opts.update(load_options or {})
    specs = _specs(tasks, opts, params, rate)
    if out_dir is not None:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
    kwargs = dict(load_options=opts, params=params, rate=rate, force=force)
    rows = [None] * len(specs)

    def done(i, row):
        rows[i] = row
        if on_result is not None:
            on_result(row)

    if client is False:
        for i, spec in enumerate(specs):
            done(i, learn_task(spec, out_dir, **kwargs))
    else:
        from distributed import Client, LocalCluster, as_completed

        own_cluster = own_client = None
        if client is None:
            import dask

            n = n_workers or os.cpu_count() or 1
            # no dashboard, so nothing reads the workers' sampling profiler (a thread
            # that takes the GIL every 10 ms): off (gain in benchmarks/README.md)
            with dask.config.set({"distributed.worker.profile.enabled": False}):
                own_cluster = LocalCluster(n_workers=n, threads_per_worker=1,
                                           processes=True, dashboard_address=None,
                                           silence_logs=logging.ERROR)
            client = own_client = Client(own_cluster)
        elif isinstance(client, str):
            client = own_client = Client(client)
        try:
            futures = {}
            for i, spec in enumerate(specs):
                # a fresh key per run: a finished key still known to the scheduler
                # would hand back the previous run's row
                fut = client.submit(learn_task, spec, out_dir, **kwargs, pure=False,
                                    retries=retries,
                                    key=f"keytraj-{spec.name}-{uuid.uuid4().hex[:12]}")
                futures[fut] = i
            for fut in as_completed(futures):
                i = futures[fut]
                try:
                    row = fut.result()
                except Exception as exc:  # KilledWorker and other scheduler failures
                    row = _killed_row(specs[i], exc)
                    if out_dir is not None:
                        out = Path(out_dir) / specs[i].name
                        out.mkdir(parents=True, exist_ok=True)
                        _write_json(out / _SUMMARY, row)
                done(i, row)
        finally:
            if own_client is not None:
                own_client.close()
            if own_cluster is not None:
                own_cluster.close()
    if out_dir is not None:
        table = [{k: r.get(k) for k in ROW_FIELDS} for r in rows]
        _write_json(Path(out_dir) / "batch.json", {"tasks": table})
    return rows


def format_table(rows) -> str:
    """Return the final table of ``keytraj batch``: one line per task."""
    head = f"{'task':<24}{'status':<9}{'frames':>9}{'seconds':>9}  warnings / error"
    lines = [head]
    for r in rows:
        note = r.get("error") or (f"{len(r['warnings'])} warning(s): {r['warnings'][0]}"
                                  if r.get("warnings") else "")
        lines.append(f"{r['task'][:23]:<24}{r['status']:<9}{r['frames']:>9}"
                     f"{r['seconds']:>9.2f}  {note}")
    n = {s: sum(r["status"] == s for r in rows) for s in ("ok", "skipped", "failed")}
    lines.append(f"{len(rows)} tasks: {n['ok']} learned, {n['skipped']} skipped (unchanged), "
                 f"{n['failed']} failed")
    return "\n".join(lines)
