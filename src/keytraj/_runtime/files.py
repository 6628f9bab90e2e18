"""Files: atomic writes, output targets checked before any work, inputs checked at once.

Atomic writes
    A file is written to a fresh temporary name in the target's folder, flushed to
    disk, given the usual permissions (``mkstemp`` would leave 0600), then renamed
    over the target with :func:`os.replace`, which is atomic on one file system: a
    reader sees the old file or the new one, never a partial one, and a failure
    leaves an existing target untouched.  A failure is reported with the *target's*
    path, never the temporary name.
Staged outputs
    Inside :func:`staged_outputs`, :func:`atomic_write` (and :func:`stage_commit`)
    leave every finished file at its temporary name; the renames all happen when
    the block ends without an error, and on an error every temporary file is
    removed.  A command that writes a trajectory, a model and figures either
    replaces all of them or none.
Output targets
    :func:`check_output_targets` refuses, before any fitting, a target whose folder
    is missing or not writable, a target that is a folder (or a folder target that
    is a file), a non-regular file, two targets that are the same file, and a
    target that is one of the inputs.
Inputs
    :func:`check_input_path` refuses FIFOs, sockets and devices at once (opening a
    FIFO would block for ever).
"""
from __future__ import annotations

import contextlib
import contextvars
import errno
import os
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .._validation import InputError

__all__ = ["atomic_write", "staged_outputs", "stage_commit", "OutputTarget",
           "check_output_targets", "check_input_path", "os_error_message"]

_STAGE: contextvars.ContextVar = contextvars.ContextVar("keytraj_staged_outputs",
                                                        default=None)


def os_error_message(err: OSError) -> str:
    """``strerror`` in lower case (``no space left on device``), else ``str(err)``."""
    if err.strerror:
        return err.strerror[0].lower() + err.strerror[1:]
    return str(err) or type(err).__name__


def _target_error(err: OSError, target) -> OSError:
    """Return the same OSError, naming the user's ``target`` instead of a temporary file."""
    new = OSError(err.errno, os_error_message(err))
    new.filename = os.fspath(target)
    return new


def stage_commit(commit, abort):
    """Run ``commit()`` now, or when the enclosing :func:`staged_outputs` block succeeds.

    ``abort()`` undoes the preparation (removes temporary files) if the block fails.
    """
    stage = _STAGE.get()
    if stage is None:
        try:
            commit()
        except BaseException:
            abort()
            raise
    else:
        stage.append((commit, abort))


@contextlib.contextmanager
def staged_outputs(new_folders=()):
    """Defer every :func:`atomic_write` rename until the block ends without an error.

    Parameters
    ----------
    new_folders : sequence of path-like
        Folders the block may create (``--plot``); removed again on an error if
        they did not exist before and are left empty.
    """
    missing = [Path(f) for f in new_folders if f is not None and not Path(f).exists()]
    stage = []
    token = _STAGE.set(stage)
    try:
        yield stage
    except BaseException:
        _STAGE.reset(token)
        for _, abort in reversed(stage):
            abort()
        for folder in missing:
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    _STAGE.reset(token)
    done = 0
    try:
        for commit, _ in stage:
            commit()
            done += 1
    except BaseException:
        for _, abort in stage[done:]:
            abort()
        raise


def atomic_write(target, write, *, mode=0o644):
    """Call ``write(fh)`` on a temporary binary file, then move it onto ``target``.

    Parameters
    ----------
    target : str or path-like
    write : callable
        Receives the open binary file object.
    mode : int
        Permissions of the final file.

    Returns
    -------
    Path
        ``target``.

    Raises
    ------
    OSError
        Naming ``target`` (not the temporary file), e.g. on a full disk.
    """
    target = Path(target)
    folder = target.parent if str(target.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as err:
        raise _target_error(err, target) from None

    def abort():
        with contextlib.suppress(OSError):
            os.unlink(tmp)

    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
    except OSError as err:
        abort()
        raise _target_error(err, target) from None
    except BaseException:
        abort()
        raise

    def commit():
        try:
            os.replace(tmp, target)
        except OSError as err:
            raise _target_error(err, target) from None

    stage_commit(commit, abort)
    return target


@dataclass(frozen=True)
class OutputTarget:
    """One place a command will write.

    Attributes
    ----------
    path : Path
        As the user gave it.
    what : str
        How messages call it: ``"output"``, ``"model"``, ``"plot folder"``, ``"report"``.
    kind : {"file", "folder", "bag"}
        A file replaced atomically; a folder of files (created if missing); a ROS 2
        bag folder replaced as a whole.
    """

    path: Path
    what: str = "output"
    kind: str = "file"


def _same(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return os.path.abspath(a) == os.path.abspath(b)


def _probe_writable(folder: Path, target: Path, what: str):
    """Create and remove a temporary file in ``folder`` (works for root too)."""
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".keytraj-probe.", suffix=".tmp")
    except OSError as err:
        raise InputError(f"cannot write the {what} in {folder}: {os_error_message(err)}",
                         path=str(target)) from None
    os.close(fd)
    os.unlink(tmp)


def check_output_targets(targets, inputs=()):
    """Check every output target before any work is done.

    Parameters
    ----------
    targets : sequence of OutputTarget or (path, what[, kind]) tuples
        ``None`` paths are skipped.
    inputs : sequence of path-like
        The input files (and bag folders); no target may be one of them.

    Raises
    ------
    InputError
        Naming the target: a missing or unwritable folder, a folder where a file is
        expected (or a file where a folder is), a non-regular file, a target given
        twice, or a target that is one of the inputs.
    """
    norm = []
    for t in targets:
        if not isinstance(t, OutputTarget):
            t = OutputTarget(Path(t[0]), *t[1:]) if t[0] is not None else None
        if t is not None and t.path is not None:
            norm.append(OutputTarget(Path(t.path), t.what, t.kind))
    inputs = [Path(p) for p in inputs]
    for i, t in enumerate(norm):
        p = t.path
        for q in inputs:
            inside = t.kind == "bag" and Path(os.path.realpath(q)).is_relative_to(
                os.path.realpath(p))
            if _same(p, q) or inside:
                raise InputError(f"the {t.what} would overwrite the input {q}; choose "
                                 "another name", path=str(p))
        for other in norm[:i]:
            if _same(p, other.path):
                raise InputError(f"given as both the {other.what} and the {t.what}",
                                 path=str(p))
        parent = p.parent if str(p.parent) else Path(".")
        if t.kind == "folder":
            if p.exists() and not p.is_dir():
                raise InputError(f"exists and is not a folder; the {t.what} should be a "
                                 "folder", path=str(p))
            if p.is_dir():
                _probe_writable(p, p, t.what)
                continue
        if not parent.is_dir():
            raise InputError(f"the folder {parent} for the {t.what} does not exist",
                             path=str(p))
        if t.kind == "file":
            if p.is_dir():
                raise InputError(f"is a directory, expected a {t.what} file name",
                                 path=str(p))
            if p.exists() and not p.is_file():
                raise InputError(f"is not a regular file; not writing the {t.what} over it",
                                 path=str(p))
        if t.kind == "bag" and p.exists() and not (p / "metadata.yaml").is_file():
            raise InputError("exists and is not a ROS 2 bag folder (no metadata.yaml); not "
                             "overwriting it", path=str(p))
        _probe_writable(parent, p, t.what)
    return norm


def check_input_path(path, *, folder_ok=False):
    """Refuse a missing path, a FIFO, socket or device, and (unless allowed) a folder.

    Returns the ``os.stat`` result.
    """
    spath = os.fspath(path)
    try:
        st = os.stat(spath)
    except FileNotFoundError:
        raise InputError("no such file", path=spath) from None
    except OSError as err:
        raise InputError(f"cannot read file: {os_error_message(err)}", path=spath) from None
    mode = st.st_mode
    if stat.S_ISDIR(mode):
        if not folder_ok:
            raise InputError("is a directory, expected a file", path=spath)
    elif not stat.S_ISREG(mode):
        kind = ("a FIFO (named pipe)" if stat.S_ISFIFO(mode) else
                "a socket" if stat.S_ISSOCK(mode) else
                "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else
                "not a regular file")
        raise InputError(f"is {kind}, expected a regular file", path=spath)
    if not os.access(spath, os.R_OK):
        raise InputError(f"cannot read file: {os.strerror(errno.EACCES).lower()}",
                         path=spath)
    return st
