"""Point clouds on disk: PLY (ASCII or binary) and CSV, atomic writes, line-numbered errors.

A cloud is ``x y z`` in metres (base frame), optionally with the per-point
profile index (``profile``) and the unit ray direction (``vx vy vz``) that a
laser profiler knows; :func:`~bushing_pin.scan.cylinder.fit_cylinder` uses the
ray directions when present.

* PLY: we write ``format ascii 1.0`` with one ``vertex`` element; we read
  ASCII, ``binary_little_endian`` and ``binary_big_endian`` with scalar vertex
  properties (other elements after ``vertex`` are ignored).
* CSV: a header row naming the columns (``x,y,z`` required, ``profile`` and
  ``vx,vy,vz`` optional, any order); ``#`` lines are comments.

Bounds, checked before the data is parsed: a file of at most :data:`MAX_CLOUD_BYTES`, at most
:data:`MAX_CLOUD_POINTS` points (a larger cloud is refused, not decimated: thin it first). NumPy parses
the numbers; only a file with a problem is read line by line, to name the first bad line.
"""

from __future__ import annotations

import csv
import io
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bushing_pin.errors import InvalidParameter, MalformedFile, excerpt
from bushing_pin.io import atomic_write_text, check_input_file

#: Largest point cloud file read (bytes): 10 million points as ASCII text take about 400 MB.
MAX_CLOUD_BYTES = 1_000_000_000
#: Most points of a cloud (PLY, CSV, PCD); a larger one is refused, not decimated.
MAX_CLOUD_POINTS = 10_000_000

_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}


@dataclass(frozen=True)
class PointCloud:
    """Points with optional scanner metadata.

    Attributes:
        points: ``(N, 3)`` coordinates (m).
        profile: ``(N,)`` int profile index, or ``None``.
        directions: ``(N, 3)`` unit ray directions, or ``None``.
    """

    points: np.ndarray
    profile: np.ndarray | None = None
    directions: np.ndarray | None = None

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise InvalidParameter(f"points must have shape (N, 3), got {pts.shape}")
        object.__setattr__(self, "points", pts)
        if self.profile is not None:
            prof = np.asarray(self.profile).astype(int)
            if prof.shape != (len(pts),):
                raise InvalidParameter(f"profile must have shape ({len(pts)},), got {prof.shape}")
            object.__setattr__(self, "profile", prof)
        if self.directions is not None:
            dirs = np.asarray(self.directions, dtype=float)
            if dirs.shape != pts.shape:
                raise InvalidParameter(f"directions must have shape {pts.shape}, got {dirs.shape}")
            object.__setattr__(self, "directions", dirs)

    def columns(self) -> list[str]:
        """Column names in file order."""
        cols = ["x", "y", "z"]
        if self.profile is not None:
            cols.append("profile")
        if self.directions is not None:
            cols += ["vx", "vy", "vz"]
        return cols

    def _rows(self) -> list[list[str]]:
        rows = []
        for i in range(len(self.points)):
            row = [repr(float(v)) for v in self.points[i]]
            if self.profile is not None:
                row.append(str(int(self.profile[i])))
            if self.directions is not None:
                row += [repr(float(v)) for v in self.directions[i]]
            rows.append(row)
        return rows


# ------------------------------------------------------------------- writing
def write_ply(path: str | os.PathLike[str], cloud: PointCloud, comment: str = "bushing-pin point cloud (m)") -> Path:
    """Write ``cloud`` as ASCII PLY, atomically."""
    props = {"x": "double", "y": "double", "z": "double", "profile": "int", "vx": "float", "vy": "float", "vz": "float"}
    lines = ["ply", "format ascii 1.0", f"comment {comment}", f"element vertex {len(cloud.points)}"]
    lines += [f"property {props[c]} {c}" for c in cloud.columns()]
    lines.append("end_header")
    lines += [" ".join(r) for r in cloud._rows()]
    return atomic_write_text(path, "\n".join(lines) + "\n")


def write_csv(path: str | os.PathLike[str], cloud: PointCloud) -> Path:
    """Write ``cloud`` as CSV with a header row, atomically."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(cloud.columns())
    writer.writerows(cloud._rows())
    return atomic_write_text(path, buf.getvalue())


def write_cloud(path: str | os.PathLike[str], cloud: PointCloud) -> Path:
    """Write by suffix: ``.ply`` or ``.csv``."""
    suffix = Path(path).suffix.lower()
    if suffix == ".ply":
        return write_ply(path, cloud)
    if suffix == ".csv":
        return write_csv(path, cloud)
    raise InvalidParameter(f"cloud file {path} must end in .ply or .csv, got {suffix!r}")


# ------------------------------------------------------------------- reading
def _refuse_points(points: int, where: str) -> None:
    if points > MAX_CLOUD_POINTS:
        raise MalformedFile(
            f"{where}: {points:,} points; at most {MAX_CLOUD_POINTS:,} are read (the cloud is refused, not "
            "decimated: thin it first, e.g. with a voxel grid)"
        )


def _numbers(line: str, n_values: int, where: str, sep: str | None = None) -> list[float]:
    words = line.split(sep)
    if len(words) != n_values:
        raise MalformedFile(f"{where}: expected {n_values} values, got {len(words)}")
    try:
        return [float(w) for w in words]
    except ValueError as exc:
        raise MalformedFile(f"{where}: bad number ({excerpt(str(exc), 80)})") from None


def ascii_table(
    body: bytes, rows: int, n_values: int, first_line: int, target: Path, *, skip_blank: bool = True
) -> np.ndarray:
    """``(rows, n_values)`` numbers of whitespace-separated ASCII lines (PCD and PLY data).

    NumPy parses the text; when it cannot (or finds another count), the lines are read one by one
    to name the first bad one.

    Args:
        body: the data bytes.
        rows: the rows the header announces (blank lines are not rows when ``skip_blank``).
        n_values: values per row.
        first_line: the file's line number of the first byte of ``body``.
        target: the file, for messages.
        skip_blank: blank lines are skipped (PCD); else every line is a row (PLY).

    Raises:
        MalformedFile: non-ASCII bytes, another number of rows, a row of another width, a bad number.
    """
    try:
        text = body.decode("ascii")
    except UnicodeDecodeError as exc:
        raise MalformedFile(f"{target}: byte {exc.start} of the ASCII data is not ASCII (binary garbage?)") from None
    if rows and n_values:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # an empty text is a warning, then a shape that differs
                flat = np.loadtxt(io.StringIO(text), dtype=float, ndmin=2, comments=None, max_rows=rows + 1)
            if flat.shape == (rows, n_values):
                return flat
        except ValueError:
            pass
    found, extra = 0, None  # the slow path: count, then parse line by line
    for k, line in enumerate(io.StringIO(text)):
        if line.strip() or not skip_blank:
            found += 1
            if found == rows + 1:
                extra = k
    if found != rows:
        where = first_line + (extra if extra is not None else text.count("\n"))
        what = "more" if found > rows else "fewer"
        raise MalformedFile(f"{target}:{where}: {found} data rows, {what} than POINTS {rows}")
    flat = np.empty((rows, n_values))
    r = 0
    for k, line in enumerate(io.StringIO(text)):
        if line.strip() or not skip_blank:
            flat[r] = _numbers(line, n_values, f"{target}:{first_line + k}")
            r += 1
    return flat


def _from_columns(names: list[str], data: np.ndarray, source: str) -> PointCloud:
    for required in ("x", "y", "z"):
        if required not in names:
            raise MalformedFile(f"{source}: no '{required}' column/property (have {excerpt(names, 120)})")
    col = {n: i for i, n in enumerate(names)}
    pts = data[:, [col["x"], col["y"], col["z"]]].astype(float)
    bad = np.flatnonzero(~np.isfinite(pts).all(axis=1))
    if len(bad):
        raise MalformedFile(f"{source}: point {int(bad[0])} is not finite: {pts[bad[0]].tolist()}")
    profile = None
    if "profile" in col:
        raw = data[:, col["profile"]].astype(float)
        bad = np.flatnonzero(~np.isfinite(raw) | (raw != np.round(raw)) | (np.abs(raw) > 2**31 - 1))
        if len(bad):
            raise MalformedFile(f"{source}: point {int(bad[0])}: profile {raw[bad[0]]!r} is not an integer index")
        profile = raw.astype(int)
    dirs = None
    if all(k in col for k in ("vx", "vy", "vz")):
        dirs = data[:, [col["vx"], col["vy"], col["vz"]]].astype(float)
        bad = np.flatnonzero(~np.isfinite(dirs).all(axis=1) | (np.linalg.norm(dirs, axis=1) < 1e-12))
        if len(bad):
            raise MalformedFile(
                f"{source}: point {int(bad[0])}: ray direction {dirs[bad[0]].tolist()} is not a finite non-zero vector"
            )
    return PointCloud(pts, profile, dirs)


def read_ply(path: str | os.PathLike[str]) -> PointCloud:
    """Read a PLY point cloud (vertex x, y, z in metres; optional profile, vx, vy, vz).

    Raises:
        MalformedFile: missing file, bad header, wrong counts or numbers (with the line number).
    """
    target = check_input_file(path, "cloud file", MAX_CLOUD_BYTES)
    try:
        raw = target.read_bytes()
    except OSError as exc:
        raise MalformedFile(f"cannot read {target}: {exc.strerror or exc}") from None
    pos, lineno = 0, 0
    fmt, n_vertex, in_vertex, seen_vertex = None, None, False, False
    names: list[str] = []  # vertex properties and their PLY types
    types: list[str] = []
    others: list[list] = []  # [count, row bytes or None (list property)] of the elements after 'vertex'

    def next_line() -> str:
        nonlocal pos, lineno
        end = raw.find(b"\n", pos)
        if end < 0:
            raise MalformedFile(f"{target}:{lineno + 1}: header ends without 'end_header'")
        line = raw[pos:end].decode("ascii", errors="replace").strip()
        pos, lineno = end + 1, lineno + 1
        return line

    if next_line() != "ply":
        raise MalformedFile(f"{target}:1: not a PLY file (first line must be 'ply')")
    while True:
        line = next_line()
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "end_header":
            break
        if words[0] == "format":
            if len(words) != 3 or words[1] not in ("ascii", "binary_little_endian", "binary_big_endian"):
                raise MalformedFile(f"{target}:{lineno}: unsupported format line {excerpt(line)}")
            fmt = words[1]
        elif words[0] == "element":
            if len(words) != 3 or not (words[2].isascii() and words[2].isdigit()) or len(words[2]) > 18:
                raise MalformedFile(f"{target}:{lineno}: bad element line {excerpt(line)}")
            in_vertex = words[1] == "vertex"
            if in_vertex:
                if seen_vertex or names:
                    raise MalformedFile(f"{target}:{lineno}: 'vertex' must be the first and only vertex element")
                n_vertex, seen_vertex = int(words[2]), True
            elif not seen_vertex:
                raise MalformedFile(f"{target}:{lineno}: element {words[1]!r} before 'vertex' is not supported")
            else:
                others.append([int(words[2]), 0])
        elif words[0] == "property":
            if not seen_vertex:
                raise MalformedFile(f"{target}:{lineno}: property outside an element")
            if in_vertex:
                if len(words) != 3 or words[1] not in _PLY_TYPES:
                    raise MalformedFile(f"{target}:{lineno}: vertex properties must be scalar, got {excerpt(line)}")
                types.append(_PLY_TYPES[words[1]])
                names.append(words[2])
            elif others[-1][1] is not None:
                scalar = len(words) == 3 and words[1] in _PLY_TYPES
                others[-1][1] = others[-1][1] + int(_PLY_TYPES[words[1]][1]) if scalar else None
        else:
            raise MalformedFile(f"{target}:{lineno}: unknown header line {excerpt(line)}")
    if fmt is None or n_vertex is None:
        raise MalformedFile(f"{target}: header lacks a 'format' or an 'element vertex' line")
    body = len(raw) - pos
    if fmt == "ascii":
        if n_vertex * len(names) > body + 1:  # every value needs at least one byte
            raise MalformedFile(
                f"{target}:{lineno + 1}: {n_vertex} vertices of {len(names)} values cannot fit in the "
                f"{body} bytes of data"
            )
        _refuse_points(n_vertex, f"{target}:{lineno + 1}")
        stripped = raw[pos:].rstrip()  # trailing blank lines are no data lines
        n_lines = stripped.count(b"\n") + 1 if stripped.strip() else 0
        expected = n_vertex + sum(c for c, _ in others)
        if n_lines != expected:
            what = "trailing data" if n_lines > expected else "the file ends early"
            raise MalformedFile(
                f"{target}:{lineno + 1 + min(n_lines, expected)}: {n_lines} data lines, the header announces "
                f"{expected} ({n_vertex} vertices{' + other elements' if others else ''}): {what}"
            )
        end = pos
        if n_vertex:
            breaks = np.flatnonzero(np.frombuffer(stripped, dtype=np.uint8) == 10)
            end = pos + (int(breaks[n_vertex - 1]) if n_vertex <= len(breaks) else len(stripped))
        data = ascii_table(raw[pos:end], n_vertex, len(names), lineno + 1, target, skip_blank=False)
    else:
        endian = "<" if fmt == "binary_little_endian" else ">"
        dtype = np.dtype([(f"f{i}", endian + t) for i, t in enumerate(types)])
        need = dtype.itemsize * n_vertex
        if all(size is not None for _, size in others):
            need_all = need + sum(c * size for c, size in others)
            if body != need_all:
                what = "trailing data" if body > need_all else "the file is truncated"
                raise MalformedFile(
                    f"{target}: byte {pos}: binary body has {body} bytes, the header announces {need_all} "
                    f"({n_vertex} vertices x {dtype.itemsize} bytes{' + other elements' if others else ''}): {what}"
                )
        elif body < need:
            raise MalformedFile(
                f"{target}: byte {pos}: binary body has {body} bytes, {n_vertex} vertices need {need} "
                "(the file is truncated)"
            )
        _refuse_points(n_vertex, f"{target}: byte {pos}")
        rec = np.frombuffer(raw, dtype=dtype, count=n_vertex, offset=pos)
        data = (
            np.column_stack([rec[f"f{i}"].astype(float) for i in range(len(types))])
            if n_vertex
            else np.zeros((0, len(types)))
        )
    return _from_columns(names, data, str(target))


def read_csv(path: str | os.PathLike[str]) -> PointCloud:
    """Read a CSV cloud with a header row (``x,y,z`` in metres; optional ``profile``, ``vx,vy,vz``).

    Raises:
        MalformedFile: missing file, missing columns, bad numbers (with the line number).
    """
    from bushing_pin.io import read_text_file

    target = Path(path)
    text = read_text_file(target, "cloud file", MAX_CLOUD_BYTES)  # size checked first; UTF-8, BOM, no NUL
    if text.count("\n") > MAX_CLOUD_POINTS:  # before anything is parsed (comments and blank lines counted)
        n_rows = sum(1 for line in io.StringIO(text) if line.strip() and not line.lstrip().startswith("#"))
        _refuse_points(n_rows - 1, str(target))
    fast = _csv_fast(text, target)
    if fast is not None:
        return fast
    names: list[str] | None = None
    rows: list[list[float]] = []
    for lineno, row in enumerate(csv.reader(io.StringIO(text)), start=1):
        if not row or not "".join(row).strip() or row[0].lstrip().startswith("#"):
            continue
        if names is None:
            names = [c.strip().lower() for c in row]
            continue
        if len(row) != len(names):
            raise MalformedFile(f"{target}:{lineno}: expected {len(names)} values, got {len(row)}")
        try:
            rows.append([float(v) for v in row])
        except ValueError as exc:
            raise MalformedFile(f"{target}:{lineno}: bad number ({excerpt(str(exc), 80)})") from None
    if names is None:
        raise MalformedFile(f"{target}: empty file (no header row)")
    data = np.array(rows, dtype=float).reshape(len(rows), len(names))
    return _from_columns(names, data, str(target))


def _csv_fast(text: str, target: Path) -> PointCloud | None:
    """The cloud of a plain CSV (no quotes, no comment after the header) parsed by NumPy; ``None`` otherwise."""
    if '"' in text:
        return None
    head_end, pos = -1, 0
    while pos < len(text):  # the header: the first line that is neither blank nor a comment
        end = text.find("\n", pos)
        end = len(text) if end < 0 else end
        line = text[pos:end]
        if line.strip() and not line.lstrip().startswith("#"):
            head_end = end
            break
        pos = end + 1
    if head_end < 0 or "#" in text[head_end:]:
        return None
    names = [c.strip().lower() for c in text[pos:head_end].split(",")]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # no data rows: a warning, then an empty table
            data = np.loadtxt(io.StringIO(text[head_end:]), dtype=float, delimiter=",", ndmin=2, comments=None)
    except ValueError:
        return None  # the slow path names the line
    if data.size == 0:
        data = np.zeros((0, len(names)))
    if data.shape[1] != len(names):
        return None
    return _from_columns(names, data, str(target))


def text_line(path: Path, offset: int) -> int:
    """1-based line number of byte ``offset`` of ``path``."""
    return path.read_bytes()[:offset].count(b"\n") + 1


def read_cloud(path: str | os.PathLike[str]) -> PointCloud:
    """Read by suffix: ``.ply``, ``.csv`` or ``.pcd`` (:mod:`bushing_pin.scan.pcd`)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".ply":
        return read_ply(path)
    if suffix == ".csv":
        return read_csv(path)
    if suffix == ".pcd":
        from bushing_pin.scan.pcd import read_pcd

        return read_pcd(path)
    raise MalformedFile(f"cloud file {path} must end in .ply, .csv or .pcd, got {suffix!r}")
