"""Regressions of the fuzzing suite for the outputs and inputs through the CLI: FIFOs,
read-only folders, late write failures, a full disk, an output that is an input
(the unit tests of keytraj._runtime.files are in test_files.py)."""
import contextlib
import errno
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from fuzz import fuzzlib
from fuzz import conftest as fuzz_conftest
from fuzz.fuzzlib import SRC, assert_clean, outcome

corpus = fuzz_conftest.corpus   # the seed-corpus fixture of tests/fuzz


# ------------------------------------------------------------------------- hangs
def test_fifo_input_is_refused_at_once(corpus, tmp_path):
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    env = dict(os.environ, PYTHONPATH=SRC)
    res = subprocess.run([sys.executable, "-m", "keytraj", "learn", str(corpus["csv"][0]),
                          str(fifo), "-o", str(tmp_path / "o.csv")], capture_output=True,
                         text=True, timeout=120, env=env)
    assert res.returncode == 2
    assert res.stderr.strip() == (f"keytraj: error: {fifo}: is a FIFO (named pipe), expected "
                                  "a regular file")


# ----------------------------------------------------------------------- outputs
@contextlib.contextmanager
def read_only(folder):
    """Make ``folder`` unwritable, for root too (chattr +i) when the file system allows."""
    folder.mkdir(exist_ok=True)
    if os.geteuid() != 0:
        folder.chmod(0o555)
        try:
            yield
        finally:
            folder.chmod(0o755)
        return
    if shutil.which("chattr") is None or subprocess.run(
            ["chattr", "+i", str(folder)], capture_output=True).returncode != 0:
        pytest.skip("running as root without chattr +i: no folder is read-only")
    try:
        yield
    finally:
        subprocess.run(["chattr", "-i", str(folder)], check=True)


@pytest.mark.parametrize("flag", ["--model", "--plot"])
def test_read_only_target_is_refused_before_the_output_is_replaced(corpus, tmp_path, flag):
    ro = tmp_path / "ro"
    target = ro / ("model.npz" if flag == "--model" else "figs")
    out = tmp_path / "out.csv"
    out.write_bytes(fuzzlib.SENTINEL)
    with read_only(ro):
        got = outcome(["learn", *corpus["csv"], "-o", out, flag, target],
                      [out], corpus["csv"], names=[target])
    assert_clean(got, f"keytraj: error: {target}: cannot write the ")
    assert ".tmp" not in got[2]
    assert out.read_bytes() == fuzzlib.SENTINEL


def test_late_write_failure_leaves_every_output_untouched(corpus, tmp_path, monkeypatch):
    """The model or a figure failing after the trajectory was written: nothing replaced."""
    from keytraj.report import plotting

    out, model = tmp_path / "out.csv", tmp_path / "model.npz"

    def fail(model, folder, **kw):  # one figure written, then the next one fails
        Path(folder).mkdir()
        plotting.plot_generalized.__globals__["atomic_write"](
            Path(folder) / "a.png", lambda fh: fh.write(b"png"))
        raise OSError(errno.EACCES, "Permission denied", str(Path(folder) / "b.png"))

    monkeypatch.setattr(plotting, "plot_all", fail)
    for p in (out, model):
        p.write_bytes(fuzzlib.SENTINEL)
    figs = tmp_path / "figs"
    got = outcome(["learn", *corpus["csv"], "-o", out, "--model", model, "--plot", figs, "-q"],
                  [out, model], corpus["csv"], names=[figs / "b.png"])
    assert_clean(got, f"{figs / 'b.png'}: permission denied")
    assert not figs.exists()


def test_disk_full_names_the_output(corpus, tmp_path, monkeypatch):
    """Was: ``[Errno 28] No space left on device`` naming nothing."""
    from keytraj._runtime import files as _files

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    out = tmp_path / "out.csv"
    monkeypatch.setattr(_files.os, "fsync", full)
    got = outcome(["learn", *corpus["csv"], "-o", out], [], corpus["csv"],
                  names=[out])
    assert_clean(got, f"keytraj: error: {out}: no space left on device")
    assert not list(tmp_path.glob(".*.tmp"))


def test_output_that_is_an_input_is_refused(corpus, tmp_path):
    demo = tmp_path / "demo1.csv"
    shutil.copy(corpus["csv"][1], demo)
    got = outcome(["learn", corpus["csv"][0], demo, "-o", demo], [demo], [corpus["csv"][0]])
    assert_clean(got, "the output would overwrite the input")
    model = tmp_path / "m.npz"
    got = outcome(["learn", corpus["csv"][0], demo, "-o", tmp_path / "o.csv", "--model",
                   tmp_path / "." / "demo1.csv"], [demo], [corpus["csv"][0]])
    assert_clean(got, "the model would overwrite the input")
    assert not model.exists()


def test_check_output_targets_refuses_duplicates_and_non_regular(tmp_path):
    from keytraj._runtime.files import check_output_targets
    from keytraj._validation import InputError

    with pytest.raises(InputError, match="given as both the output and the report"):
        check_output_targets([(tmp_path / "a.csv", "output"), (tmp_path / "a.csv", "report")])
    os.mkfifo(tmp_path / "p.csv")
    with pytest.raises(InputError, match="is not a regular file"):
        check_output_targets([(tmp_path / "p.csv", "output")])
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="exists and is not a folder"):
        check_output_targets([(tmp_path / "f", "plot folder", "folder")])
    assert check_output_targets([(None, "model"), (tmp_path / "ok.csv", "output")])
