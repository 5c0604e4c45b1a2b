"""Output and input paths checked before any work: folders, special files, symlinks, name limits, sizes.

See :mod:`bushing_pin.io` for the rules; :mod:`bushing_pin.io.transaction` writes what these checked.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Iterable
from pathlib import Path

from bushing_pin.errors import OutputError
from bushing_pin.io.folders import TMP_PREFIX, foreign_entry

PathLike = str | os.PathLike[str]


# ---------------------------------------------------------------- path checks
def option_label(option: str, path: PathLike) -> str:
    """How a message names an output: ``--out PATH``, or ``cannot write PATH`` without an option."""
    return f"{option} {os.fspath(path)}" if option else f"cannot write {os.fspath(path)}"


def file_kind(mode: int) -> str:
    """The kind of file a ``st_mode`` describes, for messages (``"character device"``, ``"folder"``, ...)."""
    for test, name in (
        (stat.S_ISCHR, "character device"),
        (stat.S_ISBLK, "block device"),
        (stat.S_ISFIFO, "FIFO (named pipe)"),
        (stat.S_ISSOCK, "socket"),
    ):
        if test(mode):
            return name
    return "special file"


def _real(path: PathLike, label: str) -> Path:
    """The absolute path with every symlink resolved (the file that will really be written)."""
    text = os.fspath(path)
    if text == "":
        raise OutputError(f"{label}: empty file name")
    if "\x00" in text:
        raise OutputError(f"{label}: the name contains a NUL byte")
    try:
        return Path(text).resolve()
    except RuntimeError:  # Python < 3.13 reports a symlink loop so
        raise OutputError(f"{label}: symlink loop; give the real file") from None
    except OSError as exc:
        raise OutputError(f"{label}: {exc.strerror or exc}") from None


def _check_folder(folder: Path, label: str) -> None:
    """The folder exists and a file can be created in it (probe file created and removed)."""
    if not folder.exists():
        raise OutputError(f"{label}: folder {folder} does not exist")
    if not folder.is_dir():
        raise OutputError(f"{label}: {folder} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=TMP_PREFIX, suffix=".probe")
    except OSError as exc:
        raise OutputError(f"{label}: cannot create files in {folder}: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(probe)


def _check_name(real: Path, label: str) -> None:
    try:
        limit = os.pathconf(real.parent, "PC_NAME_MAX")
    except (OSError, ValueError):
        limit = 255
    size = len(os.fsencode(real.name))
    if size > limit:
        raise OutputError(f"{label}: the file name is {size} bytes long; its file system allows {limit}")


def stat_target(real: Path, label: str) -> os.stat_result | None:
    """``os.stat`` of a target, ``None`` when it does not exist yet; other errors as :class:`OutputError`."""
    try:
        return os.stat(real)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise OutputError(f"{label}: {exc.strerror or exc}") from None


def check_output_file(path: PathLike, option: str = "", suffixes: Iterable[str] = ()) -> Path:
    """Check that ``path`` can be written as a regular file, before any work is done.

    Args:
        path: the output file as the user gave it (relative to the working folder or absolute).
        option: the option that named it, for messages (``"--out"``).
        suffixes: allowed name endings (lower case, with the dot); empty allows any name.

    Returns:
        The file that will be written: ``path`` with every symlink resolved.

    Raises:
        OutputError: naming ``option`` and ``path``: wrong suffix, missing or unwritable folder,
            a folder, device, FIFO or socket at ``path``, a symlink loop, a name too long.
    """
    label = option_label(option, path)
    allowed = tuple(suffixes)
    suffix = Path(os.fspath(path)).suffix
    if allowed and suffix.lower() not in allowed:
        raise OutputError(f"{label} must end in {' or '.join(allowed)}, got {suffix or 'no suffix'!r}")
    real = _real(path, label)
    if real.parent == real:
        raise OutputError(f"{label} is the root folder, expected a file name")
    _check_folder(real.parent, label)
    _check_name(real, label)
    st = stat_target(real, label)
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise OutputError(f"{label} is a folder, expected a file name")
        if not stat.S_ISREG(st.st_mode):
            raise OutputError(f"{label} is a {file_kind(st.st_mode)}, not a regular file; it is never replaced")
    return real


def check_output_folder(path: PathLike, option: str = "", marker: str | None = None) -> Path:
    """Check that ``path`` can be created (or replaced) as a report folder, before any work is done.

    An existing folder is replaced only when it is empty or holds exactly an earlier report of this
    tool: the files its manifest (:data:`bushing_pin.io.folders.MANIFEST`) lists, unchanged, and
    nothing else (see :func:`bushing_pin.io.folders.foreign_entry`), so a typo or a file the user
    put into an old report never gets deleted.

    Args:
        path: the report folder as the user gave it.
        option: the option that named it, for messages (``"--out"``).
        marker: a file every report of the command holds (``summary.json``); an earlier report
            without it is refused too.

    Returns:
        The folder that will be written, symlinks resolved.

    Raises:
        OutputError: a file at ``path``, a missing or unwritable parent folder, a folder that is not
            an earlier report (naming its first foreign file), the working folder or one of its parents.
    """
    label = option_label(option, path)
    real = _real(path, label)
    if real.parent == real or Path.cwd().resolve().is_relative_to(real):
        raise OutputError(f"{label} is the working folder or one of its parents; give a new folder")
    _check_folder(real.parent, label)
    _check_name(real, label)
    st = stat_target(real, label)
    if st is not None:
        if not stat.S_ISDIR(st.st_mode):
            raise OutputError(
                f"{label} is a {'file' if stat.S_ISREG(st.st_mode) else file_kind(st.st_mode)}, expected a folder"
            )
        try:
            reason = foreign_entry(real, marker)
        except OSError as exc:
            raise OutputError(f"{label}: cannot read the folder: {exc.strerror or exc}") from None
        if reason is not None:
            raise OutputError(
                f"{label} holds files and is not an earlier report of bushing-pin: {reason}; give a new or empty folder"
            )
    return real


def report_path(path: PathLike, report: PathLike | None = None) -> str:
    """``path`` relative to the folder of ``report`` (or to the working folder): what reports store.

    A report that holds absolute paths of the machine it ran on cannot be moved or compared.
    """
    if not os.path.exists(path):  # not a file of this machine (e.g. a model built in memory): as given
        return os.fspath(path)
    base = Path(report).parent if report is not None else Path(".")
    return Path(os.path.relpath(os.path.abspath(path), os.path.abspath(base))).as_posix()


# ---------------------------------------------------------------- input files
def check_input_file(path: PathLike, what: str = "input", max_bytes: int | None = None) -> Path:
    """Check that ``path`` is a readable regular file (not a folder, device or FIFO) of bounded size.

    Args:
        path: the file as the user gave it.
        what: the option or role, for messages (``"--scene"``).
        max_bytes: documented maximum size; ``None`` for no limit.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        MalformedFile: missing, a folder, a special file (reading ``/dev/zero`` would never end),
            unreadable, or larger than ``max_bytes``.
    """
    from bushing_pin.errors import MalformedFile

    p = Path(os.fspath(path))
    label = f"cannot read {what} {p}" if what else f"cannot read {p}"
    if os.fspath(path) == "":
        raise MalformedFile(f"{label}: empty file name")
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise MalformedFile(f"{label}: it does not exist") from None
    except OSError as exc:
        raise MalformedFile(f"{label}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(st.st_mode):
        raise MalformedFile(f"{label}: it is a folder, expected a file")
    if not stat.S_ISREG(st.st_mode):
        raise MalformedFile(f"{label}: it is a {file_kind(st.st_mode)}, expected a regular file")
    if not os.access(p, os.R_OK):
        raise MalformedFile(f"{label}: permission denied")
    if max_bytes is not None and st.st_size > max_bytes:
        raise MalformedFile(f"{label}: it is {st.st_size:,} bytes; at most {max_bytes:,} bytes are read")
    return p


def read_text_file(path: PathLike, what: str = "input", max_bytes: int | None = None) -> str:
    """The UTF-8 text of a checked input file (a leading byte-order mark, as spreadsheets write it, is dropped).

    Raises:
        MalformedFile: see :func:`check_input_file`; or bytes that are not UTF-8 text, naming the offset.
    """
    from bushing_pin.errors import MalformedFile

    p = check_input_file(path, what, max_bytes)
    label = f"{what} {p}" if what else str(p)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise MalformedFile(f"cannot read {label}: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise MalformedFile(
            f"{label}: line {line}: byte 0x{data[exc.start]:02x} at offset {exc.start} is not UTF-8 text "
            "(a binary file?)"
        ) from None
    if "\x00" in text:
        line = text[: text.index("\x00")].count("\n") + 1
        raise MalformedFile(f"{label}: line {line}: NUL byte (a binary file?)")
    return text
