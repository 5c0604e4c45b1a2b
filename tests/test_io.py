"""Output discipline (bushing_pin.io): checks before work, symlinks written through, special files refused,
all outputs of a command written together or not at all, a report folder complete or absent."""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import subprocess
from pathlib import Path

import pytest

from bushing_pin.errors import InvalidParameter, OutputError
from bushing_pin.io import (
    MANIFEST,
    Outputs,
    atomic_write_text,
    check_output_file,
    check_output_folder,
    current_outputs,
    report_path,
)


def _listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# ------------------------------------------------------------------ path checks
def test_output_error_is_an_invalid_parameter():
    assert issubclass(OutputError, InvalidParameter)


@pytest.mark.parametrize(
    ("target", "words"),
    [
        ("/dev/null", "character device"),
        ("/proc/c.csv", "cannot create files in /proc"),
        ("{d}/missing/c.csv", "does not exist"),
        ("{d}", "is a folder"),
        ("{d}/" + "x" * 252 + ".csv", "256 bytes long"),
        ("", "empty file name"),
        ("{d}/c.txt", "must end in .csv"),
    ],
)
def test_bad_output_files_are_refused(tmp_path, target, words):
    with pytest.raises(OutputError, match=words):
        check_output_file(target.format(d=tmp_path), "--out", (".csv",) if "c.txt" in target else ())
    assert _listing(tmp_path) == []


def test_fifo_and_socket_are_refused(tmp_path):
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    with pytest.raises(OutputError, match="FIFO"):
        check_output_file(fifo, "--report")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_symlink_is_written_through(tmp_path):
    real = tmp_path / "data" / "report.json"
    real.parent.mkdir()
    real.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    assert check_output_file(link) == real.resolve()
    atomic_write_text(link, "new")
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_text() == "new"
    assert _listing(real.parent) == ["report.json"]


def test_dangling_symlink_creates_its_target(tmp_path):
    link = tmp_path / "link.json"
    link.symlink_to(tmp_path / "new.json")
    atomic_write_text(link, "x")
    assert link.is_symlink() and (tmp_path / "new.json").read_text() == "x"


def test_symlink_to_device_or_missing_folder_or_loop_is_refused(tmp_path):
    to_null = tmp_path / "null.json"
    to_null.symlink_to("/dev/null")
    with pytest.raises(OutputError, match="character device"):
        atomic_write_text(to_null, "x")
    nowhere = tmp_path / "nowhere.json"
    nowhere.symlink_to(tmp_path / "missing" / "x.json")
    with pytest.raises(OutputError, match="does not exist"):
        atomic_write_text(nowhere, "x")
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.symlink_to(b)
    b.symlink_to(a)
    with pytest.raises(OutputError, match="symlink loop"):
        atomic_write_text(a, "x")
    assert all(p.is_symlink() for p in (to_null, nowhere, a, b))


def test_existing_file_keeps_its_permissions(tmp_path):
    path = tmp_path / "a.csv"
    path.write_text("old")
    path.chmod(0o600)
    atomic_write_text(path, "new")
    assert stat.S_IMODE(path.stat().st_mode) == 0o600 and path.read_text() == "new"


def test_report_paths_are_relative(tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "cloud.ply").write_text("")
    (tmp_path / "a.csv").write_text("")
    assert report_path("<model in memory>", tmp_path / "r.json") == "<model in memory>"
    assert report_path(tmp_path / "run" / "cloud.ply", tmp_path / "run" / "summary.json") == "cloud.ply"
    assert report_path(tmp_path / "a.csv", tmp_path / "run" / "r.json") == "../a.csv"


# ------------------------------------------------------------------ the transaction
def test_all_or_nothing_when_a_later_rename_fails(tmp_path, monkeypatch):
    old = tmp_path / "old.csv"
    old.write_text("old content")
    calls = []
    real_replace = os.replace

    def flaky_replace(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_replace(src, dst)

    out = Outputs()
    out.file(old, "-o")
    out.file(tmp_path / "new.json", "--report")
    out.write_text(old, "new content")
    out.write_text(tmp_path / "new.json", "{}")
    monkeypatch.setattr(os, "replace", flaky_replace)
    with pytest.raises(OutputError, match="No space left on device; nothing was written"):
        out.commit()
    monkeypatch.undo()
    assert _listing(tmp_path) == ["old.csv"] and old.read_text() == "old content"


def test_exception_or_ctrl_c_rolls_back(tmp_path):
    for exc in (RuntimeError("boom"), KeyboardInterrupt()):
        with pytest.raises(type(exc)), Outputs() as out:
            out.file(tmp_path / "a.csv")
            folder = out.folder(tmp_path / "report", marker="summary.json")
            (folder / "summary.json").write_text("{}")
            atomic_write_text(tmp_path / "a.csv", "x")  # joins the transaction (registered)
            raise exc
        assert _listing(tmp_path) == []
    assert current_outputs() is None


def test_unregistered_paths_are_written_at_once(tmp_path):
    with Outputs() as out:
        out.file(tmp_path / "later.csv")
        atomic_write_text(tmp_path / "later.csv", "1")
        atomic_write_text(tmp_path / "now.csv", "2")
        assert _listing(tmp_path) == ["now.csv"]
    assert _listing(tmp_path) == ["later.csv", "now.csv"]


def test_same_file_twice_is_refused(tmp_path):
    out = Outputs()
    out.file(tmp_path / "a.ply", "--out")
    (tmp_path / "b.ply").symlink_to(tmp_path / "a.ply")
    with pytest.raises(OutputError, match="also given to --out"):
        out.file(tmp_path / "b.ply", "--plot")


def test_report_folder_is_complete_or_absent(tmp_path):
    target = tmp_path / "report"
    with Outputs() as out:
        staging = out.folder(target, "--out", marker="summary.json")
        (staging / "a.png").write_bytes(b"png")
        assert not target.exists()
        (staging / "summary.json").write_text("{}")
    assert _listing(target) == [MANIFEST, "a.png", "summary.json"] and _listing(tmp_path) == ["report"]
    # an earlier report is replaced as a whole: no stale file of the old run remains
    with Outputs() as out:
        staging = out.folder(target, "--out", marker="summary.json")
        (staging / "summary.json").write_text("{}")
    assert _listing(target) == [MANIFEST, "summary.json"] and _listing(tmp_path) == ["report"]


@pytest.mark.parametrize("entries", [("notes.txt",), ("summary.json", "sub/")])
def test_a_folder_that_is_no_report_is_never_replaced(tmp_path, entries):
    target = tmp_path / "mine"
    target.mkdir()
    for name in entries:
        (target / name).mkdir() if name.endswith("/") else (target / name).write_text("keep")
    with pytest.raises(OutputError, match="not an earlier report"):
        check_output_folder(target, "--out", marker="summary.json")
    assert sorted(p.name for p in target.iterdir()) == sorted(e.rstrip("/") for e in entries)


def test_working_folder_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(OutputError, match="working folder"):
        check_output_folder(".", "--out")


# ------------------------------------------------------------------ real file systems
@contextlib.contextmanager
def _tmpfs(where: Path, options: str):
    where.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)], capture_output=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.decode().strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


def test_read_only_file_system(tmp_path):
    with _tmpfs(tmp_path / "ro", "ro,size=64k") as ro, pytest.raises(OutputError, match="Read-only file system"):
        check_output_file(ro / "a.csv", "-o")


def test_full_disk_leaves_nothing(tmp_path):
    with _tmpfs(tmp_path / "small", "size=64k") as small:
        out = Outputs()
        out.file(small / "a.csv", "-o")
        out.file(small / "b.csv", "--held-out")
        out.write_bytes(small / "a.csv", b"1" * 20_000)
        out.write_bytes(small / "b.csv", b"2" * 200_000)
        with pytest.raises(OutputError, match="No space left on device"):
            out.commit()
        assert _listing(small) == []
