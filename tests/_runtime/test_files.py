"""keytraj._runtime.files: atomic writes, staged outputs, output targets and input paths.

Every guard is pinned at its boundary: the exact permission bits of a written file,
no temporary file after any failure (in the write, the chmod or the rename), the
message naming the user's target, and each refusal of check_output_targets beside
the case that is accepted.
"""
import errno
import os
import stat

import pytest

from keytraj._runtime import files
from keytraj._runtime.files import (OutputTarget, atomic_write, check_input_path,
                                    check_output_targets, os_error_message, stage_commit,
                                    staged_outputs)
from keytraj._validation import InputError


def _leftovers(folder):
    """Temporary files of atomic_write (``.<name>.*.tmp``) left in ``folder``."""
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def _mode(path):
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.fixture
def umask_077():
    """A strict umask: the mode of a written file must not depend on it."""
    old = os.umask(0o077)
    yield
    os.umask(old)


# ------------------------------------------------------------------ atomic_write
def test_atomic_write_gives_mode_0644_whatever_the_umask(tmp_path, umask_077):
    target = atomic_write(tmp_path / "a.csv", lambda fh: fh.write(b"abc"))
    assert target == tmp_path / "a.csv"
    assert target.read_bytes() == b"abc"
    # mkstemp creates 0600; the file a user gets must have the usual 0644
    assert _mode(target) == 0o644
    assert _leftovers(tmp_path) == []


def test_atomic_write_mode_argument_is_the_final_mode(tmp_path):
    assert _mode(atomic_write(tmp_path / "a", lambda fh: fh.write(b"x"), mode=0o600)) == 0o600
    assert _mode(atomic_write(tmp_path / "b", lambda fh: fh.write(b"x"), mode=0o640)) == 0o640


def test_atomic_write_replaces_an_existing_file_and_its_mode(tmp_path):
    target = tmp_path / "a.csv"
    target.write_bytes(b"old")
    target.chmod(0o600)
    atomic_write(target, lambda fh: fh.write(b"new"))
    assert target.read_bytes() == b"new" and _mode(target) == 0o644


def test_failed_rename_leaves_no_temporary_and_names_the_target(tmp_path, monkeypatch):
    target = tmp_path / "a.csv"
    target.write_bytes(b"old")

    def refuse(src, dst):
        raise OSError(errno.EXDEV, os.strerror(errno.EXDEV), src)

    monkeypatch.setattr(files.os, "replace", refuse)
    with pytest.raises(OSError) as err:
        atomic_write(target, lambda fh: fh.write(b"new"))
    assert err.value.filename == str(target) and err.value.errno == errno.EXDEV
    assert err.value.strerror == "invalid cross-device link"
    assert ".tmp" not in str(err.value)
    assert target.read_bytes() == b"old"
    assert _leftovers(tmp_path) == []


def test_failed_write_leaves_no_temporary_and_the_old_file(tmp_path):
    target = tmp_path / "a.csv"
    target.write_bytes(b"old")

    def boom(fh):
        fh.write(b"partial")
        raise RuntimeError("serialiser failed")

    with pytest.raises(RuntimeError, match="serialiser failed"):
        atomic_write(target, boom)
    assert target.read_bytes() == b"old" and _leftovers(tmp_path) == []


def test_os_error_while_writing_names_the_target_not_the_temporary(tmp_path, monkeypatch):
    target = tmp_path / "a.csv"

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(files.os, "fsync", full)
    with pytest.raises(OSError) as err:
        atomic_write(target, lambda fh: fh.write(b"x"))
    assert err.value.filename == str(target) and err.value.errno == errno.ENOSPC
    assert err.value.strerror == "no space left on device"
    assert not target.exists() and _leftovers(tmp_path) == []


def test_failed_chmod_leaves_no_temporary(tmp_path, monkeypatch):
    def refuse(path, mode):
        raise OSError(errno.EPERM, os.strerror(errno.EPERM), path)

    monkeypatch.setattr(files.os, "chmod", refuse)
    with pytest.raises(OSError) as err:
        atomic_write(tmp_path / "a.csv", lambda fh: fh.write(b"x"))
    assert err.value.filename == str(tmp_path / "a.csv")
    assert os.listdir(tmp_path) == []


def test_missing_folder_names_the_target(tmp_path):
    target = tmp_path / "nope" / "a.csv"
    with pytest.raises(OSError) as err:
        atomic_write(target, lambda fh: fh.write(b"x"))
    assert err.value.filename == str(target) and err.value.errno == errno.ENOENT
    assert err.value.strerror == "no such file or directory"


def test_relative_target_is_written_in_the_current_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    atomic_write("a.csv", lambda fh: fh.write(b"x"))
    assert (tmp_path / "a.csv").read_bytes() == b"x" and _leftovers(tmp_path) == []


def test_os_error_message():
    assert os_error_message(OSError(errno.ENOSPC, "No space left on device")) == \
        "no space left on device"
    # only the first letter is lowered
    assert os_error_message(OSError(errno.EACCES, "Permission Denied")) == "permission Denied"
    assert os_error_message(OSError("plain text")) == "plain text"
    assert os_error_message(OSError()) == "OSError"
    assert os_error_message(FileNotFoundError()) == "FileNotFoundError"


# ---------------------------------------------------------------- staged outputs
def test_staged_writes_are_renamed_only_when_the_block_ends(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.npz"
    with staged_outputs() as stage:
        atomic_write(a, lambda fh: fh.write(b"A"))
        atomic_write(b, lambda fh: fh.write(b"B"))
        assert not a.exists() and not b.exists()
        assert len(stage) == 2 and len(_leftovers(tmp_path)) == 2
    assert a.read_bytes() == b"A" and b.read_bytes() == b"B"
    assert _leftovers(tmp_path) == []


def test_error_in_the_block_replaces_nothing_and_removes_new_empty_folders(tmp_path):
    a = tmp_path / "a.csv"
    a.write_bytes(b"old")
    new, old = tmp_path / "figs", tmp_path / "kept"
    old.mkdir()
    with pytest.raises(KeyError):
        with staged_outputs(new_folders=[new, old, None]):
            new.mkdir()
            atomic_write(a, lambda fh: fh.write(b"new"))
            atomic_write(new / "f.png", lambda fh: fh.write(b"png"))
            raise KeyError("later step failed")
    assert a.read_bytes() == b"old"
    assert not new.exists()          # created by the block, left empty: removed
    assert old.is_dir()              # existed before: kept
    assert _leftovers(tmp_path) == []


def test_new_folder_that_is_not_empty_is_kept_on_error(tmp_path):
    new = tmp_path / "figs"
    with pytest.raises(RuntimeError):
        with staged_outputs(new_folders=[new]):
            new.mkdir()
            (new / "user.txt").write_text("not ours")
            raise RuntimeError
    assert (new / "user.txt").is_file()


def test_failed_rename_at_the_end_aborts_the_rest(tmp_path, monkeypatch):
    a, b, c = (tmp_path / n for n in ("a", "b", "c"))
    real = os.replace
    calls = []

    def second_fails(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(errno.EIO, "I/O error")
        return real(src, dst)

    monkeypatch.setattr(files.os, "replace", second_fails)
    with pytest.raises(OSError) as err:
        with staged_outputs():
            for p in (a, b, c):
                atomic_write(p, lambda fh: fh.write(b"x"))
    assert err.value.filename == str(b)
    assert a.exists() and not b.exists() and not c.exists()
    assert calls == [a, b]                 # c was never renamed
    assert _leftovers(tmp_path) == []      # b's and c's temporaries removed


def test_stage_commit_outside_a_block_commits_now_and_aborts_on_failure():
    log = []
    stage_commit(lambda: log.append("commit"), lambda: log.append("abort"))
    assert log == ["commit"]

    def fail():
        log.append("commit2")
        raise ValueError("no")

    with pytest.raises(ValueError):
        stage_commit(fail, lambda: log.append("abort2"))
    assert log == ["commit", "commit2", "abort2"]


def test_stage_is_reset_after_the_block(tmp_path):
    with staged_outputs():
        pass
    atomic_write(tmp_path / "a", lambda fh: fh.write(b"x"))   # not staged any more
    assert (tmp_path / "a").exists()
    with pytest.raises(ValueError):
        with staged_outputs():
            raise ValueError
    atomic_write(tmp_path / "b", lambda fh: fh.write(b"x"))
    assert (tmp_path / "b").exists()


# ------------------------------------------------------------ check_output_targets
def _bag(folder):
    folder.mkdir(parents=True)
    (folder / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    return folder


def test_input_inside_the_output_bag_folder_is_refused(tmp_path):
    """Replacing a bag folder deletes it: an input inside it would be lost."""
    bag = _bag(tmp_path / "out_bag")
    inner = bag / "out_bag_0.db3"
    inner.write_bytes(b"sqlite")
    with pytest.raises(InputError) as err:
        check_output_targets([(bag, "output", "bag")], inputs=[inner])
    assert str(err.value) == (f"{bag}: the output would overwrite the input {inner}; choose "
                              "another name")
    deep = bag / "sub" / "x.csv"
    with pytest.raises(InputError, match="would overwrite the input"):
        check_output_targets([(bag, "output", "bag")], inputs=[deep])
    # through a different spelling of the same folder
    with pytest.raises(InputError, match="would overwrite the input"):
        check_output_targets([(tmp_path / "." / "out_bag", "output", "bag")], inputs=[inner])


def test_input_beside_the_output_bag_folder_is_accepted(tmp_path):
    bag = _bag(tmp_path / "out_bag")
    sibling = _bag(tmp_path / "out_bag2")          # shares a prefix, not a folder
    (tmp_path / "demo.csv").write_text("t,x\n")
    got = check_output_targets([(bag, "output", "bag")],
                               inputs=[sibling, tmp_path / "demo.csv"])
    assert got == [OutputTarget(bag, "output", "bag")]
    # a file target is refused only when it *is* an input, not for a file inside it
    with pytest.raises(InputError, match="the output would overwrite the input"):
        check_output_targets([(tmp_path / "demo.csv", "output")],
                             inputs=[tmp_path / "demo.csv"])


def test_file_target_equal_to_an_input_through_another_path(tmp_path):
    demo = tmp_path / "demo.csv"
    demo.write_text("t,x\n")
    link = tmp_path / "link.csv"
    link.symlink_to(demo)
    with pytest.raises(InputError, match=f"the model would overwrite the input {demo}"):
        check_output_targets([(link, "model")], inputs=[demo])
    with pytest.raises(InputError, match="the output would overwrite"):
        check_output_targets([(tmp_path / "sub" / ".." / "demo.csv", "output")], inputs=[demo])


def test_duplicate_targets_name_both_roles(tmp_path):
    with pytest.raises(InputError) as err:
        check_output_targets([(tmp_path / "a.csv", "output"), (tmp_path / "b.csv", "model"),
                              (tmp_path / "a.csv", "report")])
    assert str(err.value) == f"{tmp_path / 'a.csv'}: given as both the output and the report"


def test_targets_normalised_and_none_skipped(tmp_path):
    got = check_output_targets([(None, "model"), (tmp_path / "o.csv", "output"),
                                OutputTarget(str(tmp_path / "figs"), "plot folder", "folder"),
                                (tmp_path / "b", "output", "bag")])
    assert got == [OutputTarget(tmp_path / "o.csv", "output", "file"),
                   OutputTarget(tmp_path / "figs", "plot folder", "folder"),
                   OutputTarget(tmp_path / "b", "output", "bag")]
    assert all(isinstance(t.path, type(tmp_path)) for t in got)
    assert check_output_targets([]) == []
    assert _leftovers(tmp_path) == [] and not (tmp_path / "figs").exists()


@pytest.mark.parametrize("kind", ["file", "folder", "bag"])
def test_missing_parent_folder(tmp_path, kind):
    p = tmp_path / "no" / "x"
    with pytest.raises(InputError) as err:
        check_output_targets([(p, "output", kind)])
    assert str(err.value) == f"{p}: the folder {p.parent} for the output does not exist"


def test_file_target_refusals(tmp_path):
    (tmp_path / "d").mkdir()
    with pytest.raises(InputError) as err:
        check_output_targets([(tmp_path / "d", "model")])
    assert str(err.value) == f"{tmp_path / 'd'}: is a directory, expected a model file name"
    os.mkfifo(tmp_path / "p.csv")
    with pytest.raises(InputError) as err:
        check_output_targets([(tmp_path / "p.csv", "output")])
    assert str(err.value) == (f"{tmp_path / 'p.csv'}: is not a regular file; not writing the "
                              "output over it")
    (tmp_path / "old.csv").write_text("x")        # an existing regular file is fine
    assert check_output_targets([(tmp_path / "old.csv", "output")])


def test_folder_target_refusals(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError) as err:
        check_output_targets([(tmp_path / "f", "plot folder", "folder")])
    assert str(err.value) == (f"{tmp_path / 'f'}: exists and is not a folder; the plot folder "
                              "should be a folder")
    (tmp_path / "figs").mkdir()
    assert check_output_targets([(tmp_path / "figs", "plot folder", "folder"),
                                 (tmp_path / "new", "plot folder", "folder")])


def test_bag_target_refusals(tmp_path):
    (tmp_path / "plain").mkdir()
    with pytest.raises(InputError) as err:
        check_output_targets([(tmp_path / "plain", "output", "bag")])
    assert str(err.value) == (f"{tmp_path / 'plain'}: exists and is not a ROS 2 bag folder "
                              "(no metadata.yaml); not overwriting it")
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="exists and is not a ROS 2 bag folder"):
        check_output_targets([(tmp_path / "file", "output", "bag")])
    assert check_output_targets([(_bag(tmp_path / "bag"), "output", "bag")])


def test_unwritable_folder_is_refused_by_a_probe(tmp_path, monkeypatch):
    def refuse(**kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(files.tempfile, "mkstemp", refuse)
    with pytest.raises(InputError) as err:
        check_output_targets([(tmp_path / "o.csv", "output")])
    assert str(err.value) == (f"{tmp_path / 'o.csv'}: cannot write the output in {tmp_path}: "
                              "read-only file system")
    (tmp_path / "figs").mkdir()
    with pytest.raises(InputError, match="cannot write the plot folder in .*figs"):
        check_output_targets([(tmp_path / "figs", "plot folder", "folder")])


def test_probe_leaves_nothing_behind(tmp_path):
    (tmp_path / "figs").mkdir()
    check_output_targets([(tmp_path / "o.csv", "output"),
                          (tmp_path / "figs", "plot folder", "folder")])
    assert sorted(os.listdir(tmp_path)) == ["figs"] and os.listdir(tmp_path / "figs") == []


# --------------------------------------------------------------- check_input_path
def test_check_input_path(tmp_path):
    f = tmp_path / "a.csv"
    f.write_text("x")
    assert check_input_path(f).st_size == 1
    with pytest.raises(InputError) as err:
        check_input_path(tmp_path / "missing.csv")
    assert str(err.value) == f"{tmp_path / 'missing.csv'}: no such file"
    with pytest.raises(InputError) as err:
        check_input_path(tmp_path)
    assert str(err.value) == f"{tmp_path}: is a directory, expected a file"
    assert stat.S_ISDIR(check_input_path(tmp_path, folder_ok=True).st_mode)
    os.mkfifo(tmp_path / "p")
    with pytest.raises(InputError) as err:
        check_input_path(tmp_path / "p")
    assert str(err.value) == f"{tmp_path / 'p'}: is a FIFO (named pipe), expected a regular file"
    with pytest.raises(InputError, match="is a FIFO"):
        check_input_path(tmp_path / "p", folder_ok=True)
    with pytest.raises(InputError, match="is a device, expected a regular file"):
        check_input_path("/dev/null")


def test_check_input_path_socket(tmp_path):
    import socket

    path = tmp_path / "s"
    with socket.socket(socket.AF_UNIX) as s:
        s.bind(str(path))
        with pytest.raises(InputError, match="is a socket, expected a regular file"):
            check_input_path(path)


def test_check_input_path_unreadable(tmp_path, monkeypatch):
    f = tmp_path / "a.csv"
    f.write_text("x")
    monkeypatch.setattr(files.os, "access", lambda path, mode: False)
    with pytest.raises(InputError) as err:
        check_input_path(f)
    assert str(err.value) == f"{f}: cannot read file: permission denied"


def test_check_input_path_stat_error(tmp_path):
    f = tmp_path / "a.csv"
    f.write_text("x")
    with pytest.raises(InputError) as err:
        check_input_path(str(f) + "/inside")          # a file used as a folder: ENOTDIR
    assert str(err.value) == f"{f}/inside: cannot read file: not a directory"


def test_output_target_is_frozen_and_keyword_only_arguments(tmp_path):
    import dataclasses

    t = OutputTarget(tmp_path / "a.csv")
    assert (t.what, t.kind) == ("output", "file")
    with pytest.raises(dataclasses.FrozenInstanceError):
        t.kind = "bag"
    f = tmp_path / "a.csv"
    f.write_text("x")
    assert check_input_path(path=f).st_size == 1
    with pytest.raises(TypeError):
        check_input_path(f, True)          # folder_ok is keyword-only


def test_same_falls_back_to_the_absolute_path_when_stat_fails(tmp_path, monkeypatch):
    from keytraj._runtime.files import _same

    a = tmp_path / "a.csv"
    a.write_text("x")

    def fails(x, y):
        raise PermissionError(13, "Permission denied")

    b = tmp_path / "b.csv"
    b.write_text("y")
    monkeypatch.setattr(files.os.path, "samefile", fails)
    assert _same(a, tmp_path / "." / "a.csv")         # both exist: samefile is asked, fails
    assert not _same(a, b)
