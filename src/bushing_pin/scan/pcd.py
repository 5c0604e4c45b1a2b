"""PCD point clouds (the Point Cloud Library's format): ASCII, binary and binary_compressed.

Reads the header (``VERSION``, ``FIELDS``, ``SIZE``, ``TYPE``, ``COUNT``, ``WIDTH``, ``HEIGHT``,
``VIEWPOINT``, ``POINTS``, ``DATA``; ``#`` comments) and the body in any of PCL's three
encodings. ``binary_compressed`` stores the fields column by column, LZF-compressed after two
little-endian uint32 sizes; it is decompressed here (pure Python, no dependency).

Bounds, checked before anything is decoded or allocated: the file at most
:data:`~bushing_pin.scan.ply.MAX_CLOUD_BYTES`, at most :data:`~bushing_pin.scan.ply.MAX_CLOUD_POINTS`
points (a larger cloud is refused, not decimated: thin it first, e.g. PCL's ``VoxelGrid``), a field
COUNT of at most :data:`MAX_FIELD_COUNT`, and the uncompressed size that the data announces equal to
POINTS x the bytes of one point of the header.

Conventions of PCL that the reader follows:

* coordinates ``x y z`` are metres in the sensor frame (``VIEWPOINT`` = the sensor pose in that
  frame: translation, then a quaternion ``w x y z``); the viewpoint is returned so that a caller
  can derive ray directions (:meth:`PcdCloud.rays_from_viewpoint`);
* a point whose ``x``, ``y`` and ``z`` are all NaN is "no return" (organised clouds keep one row
  per pixel); such rows are dropped and counted; any other non-finite coordinate is an error;
* ``normal_x normal_y normal_z`` and other fields are read and ignored.

Every defect is a :class:`~bushing_pin.errors.MalformedFile` naming the file, the line (or byte
offset) and the reason: counts that disagree (``POINTS`` vs ``WIDTH x HEIGHT``, or vs the rows
present), trailing data (binary_compressed files may end in the zero padding PCL's writer adds, less
than 4 KiB), a size the file cannot hold (checked before anything is allocated),
unknown types, binary garbage.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bushing_pin.errors import MalformedFile, excerpt
from bushing_pin.scan.ply import MAX_CLOUD_BYTES, MAX_CLOUD_POINTS, PointCloud, ascii_table

_TYPES = {("F", 4): "f4", ("F", 8): "f8", ("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4", ("U", 8): "u8"}
_TYPES.update({("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4", ("I", 8): "i8"})
_KEYS = ("VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA")
#: LZF never expands less than this: a back reference of at most 264 bytes costs at least 2 bytes.
_LZF_MAX_RATIO = 132
#: PCL's writer pads binary_compressed files with zeros to the next 4 KiB page; fewer zero bytes are accepted.
_PCL_PAD = 4096
#: Largest COUNT of one field (PCL's largest descriptor, SHOT colour, has 1344).
MAX_FIELD_COUNT = 10_000


@dataclass(frozen=True)
class PcdCloud:
    """A PCD file's points and header facts.

    Attributes:
        cloud: the points (m), NaN rows dropped.
        viewpoint: ``(7,)`` sensor pose from the header: ``tx ty tz qw qx qy qz`` (m, unit quaternion).
        encoding: ``"ascii"``, ``"binary"`` or ``"binary_compressed"``.
        width: header WIDTH (points per row of an organised cloud).
        height: header HEIGHT (1 for an unorganised cloud).
        n_dropped: rows with x, y, z all NaN ("no return"), not in ``cloud``.
        fields: field names in file order.
    """

    cloud: PointCloud
    viewpoint: np.ndarray
    encoding: str
    width: int
    height: int
    n_dropped: int
    fields: tuple[str, ...]

    @property
    def origin(self) -> np.ndarray:
        """``(3,)`` sensor origin from VIEWPOINT (m)."""
        return self.viewpoint[:3].copy()

    def rays_from_viewpoint(self) -> np.ndarray:
        """``(N, 3)`` unit directions from the sensor origin to each point (the rays that measured them)."""
        v = self.cloud.points - self.origin
        n = np.linalg.norm(v, axis=1)
        if np.any(n <= 0.0):
            raise MalformedFile(f"point {int(np.argmin(n))} coincides with the VIEWPOINT origin; it has no ray")
        return v / n[:, None]


def lzf_decompress(data: bytes, size: int) -> bytearray:
    """Decompress LZF (liblzf's format, as PCL writes it) into exactly ``size`` bytes.

    One Python step per LZF token (a literal run of up to 32 bytes or a back reference of up to
    264), every copy a slice: about 1.3 million tokens a second, whatever the references' overlap.

    Raises:
        ValueError: corrupt stream (a reference before the start, output longer or shorter than ``size``).
    """
    out = bytearray(size)
    o = i = 0
    n = len(data)
    while i < n:
        ctrl = data[i]
        i += 1
        if ctrl < 32:
            end = i + ctrl + 1
            stop = o + ctrl + 1
            if end > n:
                raise ValueError(f"literal run of {ctrl + 1} bytes at offset {i - 1} passes the end of the data")
            if stop > size:
                raise ValueError(f"decompressed data exceeds the {size} bytes the header announces")
            out[o:stop] = data[i:end]
            i, o = end, stop
            continue
        length = ctrl >> 5
        if length == 7:
            if i >= n:
                raise ValueError(f"truncated back reference at offset {i - 1}")
            length += data[i]
            i += 1
        if i >= n:
            raise ValueError(f"truncated back reference at offset {i - 1}")
        ref = o - ((ctrl & 0x1F) << 8) - data[i] - 1
        i += 1
        length += 2
        stop = o + length
        if ref < 0:
            raise ValueError(f"back reference before the start of the output at offset {i - 2}")
        if stop > size:
            raise ValueError(f"decompressed data exceeds the {size} bytes the header announces")
        if o - ref >= length:
            out[o:stop] = out[ref : ref + length]
        else:  # overlapping: the last o - ref bytes repeated
            out[o:stop] = (out[ref:o] * (length // (o - ref) + 1))[:length]
        o = stop
    if o != size:
        raise ValueError(f"decompressed to {o} bytes, the header announces {size}")
    return out


def _header(raw: bytes, target: Path) -> tuple[dict[str, list[str]], int, int]:
    """Parse the header: ``(entries, body offset, lines consumed)``."""
    entries: dict[str, list[str]] = {}
    pos, lineno = 0, 0
    while True:
        end = raw.find(b"\n", pos)
        if end < 0:
            raise MalformedFile(f"{target}:{lineno + 1}: header ends without a DATA line")
        try:
            line = raw[pos:end].decode("ascii").strip()
        except UnicodeDecodeError:
            raise MalformedFile(f"{target}:{lineno + 1}: not a PCD header (binary data before DATA)") from None
        pos, lineno = end + 1, lineno + 1
        if not line or line.startswith("#"):
            continue
        key, *words = line.split()
        if key not in _KEYS:
            raise MalformedFile(f"{target}:{lineno}: not a PCD header line: {excerpt(line)} (expected one of {_KEYS})")
        if key in entries:
            raise MalformedFile(f"{target}:{lineno}: {key} given twice")
        entries[key] = words
        entries.setdefault("_line_" + key, [str(lineno)])
        if key == "DATA":
            return entries, pos, lineno


def _int(entries: dict[str, list[str]], key: str, target: Path, lo: int = 0) -> int:
    words = entries[key]
    where = f"{target}:{entries['_line_' + key][0]}"
    if len(words) != 1 or not (words[0].isascii() and words[0].isdigit()) or int(words[0][:19]) < lo:
        raise MalformedFile(f"{where}: {key} must be one integer >= {lo}, got {excerpt(' '.join(words))}")
    if len(words[0]) > 18:  # beyond any file; Python refuses to convert 4300 digits and more
        raise MalformedFile(f"{where}: {key} {excerpt(words[0])} has {len(words[0])} digits; at most 18")
    return int(words[0])


def check_points(points: int, where: str) -> None:
    """Refuse a cloud of more than :data:`~bushing_pin.scan.ply.MAX_CLOUD_POINTS` points (before decoding it)."""
    if points > MAX_CLOUD_POINTS:
        raise MalformedFile(
            f"{where}: {points:,} points; at most {MAX_CLOUD_POINTS:,} are read (the cloud is refused, not "
            "decimated: thin it first, e.g. with PCL's VoxelGrid)"
        )


def _layout(entries: dict[str, list[str]], target: Path) -> tuple[list[str], np.dtype, int, int, np.ndarray]:
    """Field names, the packed row dtype, POINTS, WIDTH x HEIGHT check, viewpoint."""
    for key in ("FIELDS", "SIZE", "TYPE", "WIDTH"):
        if key not in entries:
            raise MalformedFile(f"{target}: header has no {key} line")
    names = entries["FIELDS"]
    n = len(names)
    line = {k: entries["_line_" + k][0] for k in _KEYS if "_line_" + k in entries}
    counts = entries.get("COUNT", ["1"] * n)
    for key, words in (("SIZE", entries["SIZE"]), ("TYPE", entries["TYPE"]), ("COUNT", counts)):
        if len(words) != n:
            raise MalformedFile(f"{target}:{line.get(key, '?')}: {key} has {len(words)} entries for {n} FIELDS")
    if len(set(names)) != n:
        raise MalformedFile(f"{target}:{line['FIELDS']}: repeated field name in {excerpt(names, 120)}")
    fields = []
    for name, size, kind, count in zip(names, entries["SIZE"], entries["TYPE"], counts):
        if not (size.isascii() and size.isdigit() and count.isascii() and count.isdigit() and int(count[:9]) >= 1):
            raise MalformedFile(
                f"{target}:{line['SIZE']}: field {excerpt(name)}: SIZE {excerpt(size)} / COUNT {excerpt(count)} "
                "not positive"
            )
        if len(count) > 9 or int(count) > MAX_FIELD_COUNT or len(size) > 2:
            raise MalformedFile(
                f"{target}:{line.get('COUNT', '?')}: field {excerpt(name)}: COUNT {excerpt(count)} / SIZE "
                f"{excerpt(size)}: at most {MAX_FIELD_COUNT:,} values of at most 8 bytes"
            )
        code = _TYPES.get((kind, int(size)))
        if code is None:
            raise MalformedFile(
                f"{target}:{line['TYPE']}: field {excerpt(name)}: no type {excerpt(kind)} of {size} bytes"
            )
        fields.append((name, "<" + code, (int(count),)) if int(count) > 1 else (name, "<" + code))
    dtype = np.dtype(fields)
    width = _int(entries, "WIDTH", target)
    height = _int(entries, "HEIGHT", target) if "HEIGHT" in entries else 1
    points = _int(entries, "POINTS", target) if "POINTS" in entries else width * height
    if points != width * height:
        raise MalformedFile(
            f"{target}:{line.get('POINTS', '?')}: POINTS {points} disagrees with WIDTH x HEIGHT = {width} x {height}"
        )
    vp = entries.get("VIEWPOINT", ["0", "0", "0", "1", "0", "0", "0"])
    try:
        viewpoint = np.array([float(v) for v in vp])
    except ValueError:
        viewpoint = np.full(1, np.nan)
    if viewpoint.shape != (7,) or not np.all(np.isfinite(viewpoint)) or np.abs(viewpoint).max() > 1e6:
        raise MalformedFile(
            f"{target}:{line.get('VIEWPOINT', '?')}: VIEWPOINT must be 7 finite numbers of magnitude <= 1e6, got "
            f"{excerpt(vp, 80)}"
        )
    return names, dtype, points, width, viewpoint


def _ascii_body(body: bytes, dtype: np.dtype, points: int, first_line: int, target: Path) -> np.ndarray:
    n_values = sum(int(np.prod(dtype[name].shape or (1,))) for name in dtype.names or ())
    if points * n_values > len(body) + 1:  # every value needs at least one byte
        raise MalformedFile(
            f"{target}:{first_line}: POINTS {points} of {n_values} values cannot fit in the {len(body)} bytes of data"
        )
    check_points(points, f"{target}:{first_line}")
    return ascii_table(body, points, n_values, first_line, target)


def _columns(
    names: list[str], dtype: np.dtype, rec: np.ndarray | None, flat: np.ndarray | None
) -> dict[str, np.ndarray]:
    """First component of every field as float64 columns."""
    cols: dict[str, np.ndarray] = {}
    j = 0
    for k, name in enumerate(names):
        width = int(np.prod(dtype[k].shape or (1,)))
        if flat is not None:
            cols[name] = flat[:, j]
        else:
            assert rec is not None  # binary data: the record array
            v = rec[name]
            cols[name] = (v[:, 0] if v.ndim > 1 else v).astype(float)
        j += width
    return cols


def read_pcd_file(path: str | os.PathLike[str]) -> PcdCloud:
    """Read a PCD file (ASCII, binary or binary_compressed); see the module docstring.

    Raises:
        MalformedFile: missing file, bad header, counts that disagree, trailing data, bad numbers.
    """
    from bushing_pin.io import check_input_file

    target = check_input_file(path, "cloud file", MAX_CLOUD_BYTES)
    try:
        raw = target.read_bytes()
    except OSError as exc:
        raise MalformedFile(f"cannot read {target}: {exc.strerror or exc}") from None
    entries, pos, lineno = _header(raw, target)
    names, dtype, points, width, viewpoint = _layout(entries, target)
    data_words = entries["DATA"]
    encoding = data_words[0].lower() if len(data_words) == 1 else ""
    body = raw[pos:]
    rec = flat = None
    if encoding == "ascii":
        flat = _ascii_body(body, dtype, points, lineno + 1, target)
    elif encoding == "binary":
        need = points * dtype.itemsize
        if len(body) != need:
            what = "trailing data" if len(body) > need else "the file is truncated"
            raise MalformedFile(
                f"{target}: byte {pos}: binary data has {len(body)} bytes, POINTS {points} x {dtype.itemsize} "
                f"bytes per point need {need} ({what})"
            )
        check_points(points, f"{target}: byte {pos}")
        rec = np.frombuffer(body, dtype=dtype, count=points)
    elif encoding == "binary_compressed":
        if len(body) < 8:
            raise MalformedFile(f"{target}: byte {pos}: binary_compressed data lacks its two size words")
        csize, usize = struct.unpack("<II", body[:8])
        need = points * dtype.itemsize
        if usize != need:
            raise MalformedFile(
                f"{target}: byte {pos}: uncompressed size {usize} disagrees with POINTS {points} x "
                f"{dtype.itemsize} bytes per point = {need}"
            )
        pad = body[8 + csize :]
        if csize > len(body) - 8 or len(pad) >= _PCL_PAD or pad.count(0) != len(pad):
            what = "trailing data" if len(body) - 8 > csize else "the file is truncated"
            raise MalformedFile(
                f"{target}: byte {pos}: compressed size {csize} but {len(body) - 8} bytes follow ({what})"
            )
        if usize > _LZF_MAX_RATIO * csize + 64:
            raise MalformedFile(f"{target}: byte {pos}: {csize} compressed bytes cannot expand to {usize}")
        check_points(points, f"{target}: byte {pos}")
        try:
            plain = lzf_decompress(body[8 : 8 + csize], usize)
        except ValueError as exc:
            raise MalformedFile(f"{target}: byte {pos + 8}: corrupt LZF data ({exc})") from None
        rec = np.empty(points, dtype=dtype)
        off = 0
        for k, name in enumerate(names):
            sub = dtype[k]
            nbytes = points * sub.itemsize
            rec[name] = np.frombuffer(plain, dtype=sub, count=points, offset=off).reshape(rec[name].shape)
            off += nbytes
    else:
        raise MalformedFile(
            f"{target}:{lineno}: DATA must be ascii, binary or binary_compressed, got {' '.join(data_words)!r}"
        )
    cols = _columns(names, dtype, rec, flat)
    for required in ("x", "y", "z"):
        if required not in cols:
            have = excerpt(names, 120)
            raise MalformedFile(f"{target}:{entries['_line_FIELDS'][0]}: no '{required}' field (have {have})")
    xyz = np.column_stack([cols["x"], cols["y"], cols["z"]]) if points else np.zeros((0, 3))
    empty = np.isnan(xyz).all(axis=1)
    bad = np.flatnonzero(~empty & ~np.isfinite(xyz).all(axis=1))
    if len(bad):
        where = f"{target}:{lineno + 1 + int(bad[0])}" if flat is not None else f"{target}: point {int(bad[0])}"
        raise MalformedFile(f"{where}: coordinates {xyz[bad[0]].tolist()} are not finite")
    keep = ~empty
    cloud = PointCloud(xyz[keep])
    return PcdCloud(
        cloud=cloud,
        viewpoint=viewpoint,
        encoding=encoding,
        width=width,
        height=points // width if width else 0,
        n_dropped=int(empty.sum()),
        fields=tuple(names),
    )


def read_pcd(path: str | os.PathLike[str]) -> PointCloud:
    """The points of a PCD file (m) as a :class:`PointCloud` (see :func:`read_pcd_file`)."""
    return read_pcd_file(path).cloud


def write_pcd(path: str | os.PathLike[str], cloud: PointCloud, viewpoint: np.ndarray | None = None) -> Path:
    """Write ``cloud`` as ASCII PCD v0.7 (``x y z`` as float64), atomically."""
    from bushing_pin.io import atomic_write_text

    vp = np.array([0, 0, 0, 1, 0, 0, 0], dtype=float) if viewpoint is None else np.asarray(viewpoint, dtype=float)
    n = len(cloud.points)
    lines = [
        "# .PCD v0.7 - Point Cloud Data file format",
        "VERSION 0.7",
        "FIELDS x y z",
        "SIZE 8 8 8",
        "TYPE F F F",
        "COUNT 1 1 1",
        f"WIDTH {n}",
        "HEIGHT 1",
        "VIEWPOINT " + " ".join(repr(float(v)) for v in vp),
        f"POINTS {n}",
        "DATA ascii",
    ]
    lines += [" ".join(repr(float(v)) for v in p) for p in cloud.points]
    return atomic_write_text(path, "\n".join(lines) + "\n")
