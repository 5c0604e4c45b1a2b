"""A campaign in several files: one file per tracker session, read into one campaign.

``calibrate fit A.csv B.csv C.csv``: every file is one tracker session, labelled by its file stem (``A``),
unless it has its own ``session`` column (its labels become ``A:1``, ``A:2``, ...). Every file must have the
same layout (measurement type, columns apart from ``pose``, ``time`` and ``session``) and state the same
units (``# units: mm``): a file that differs is refused with one line naming it and the difference. One
file is read exactly as :func:`~bushing_pin.calibration.files.csvio.read_campaign` reads it.
Distances do not depend on the tracker's frame: several distance files are joined without sessions.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from bushing_pin.calibration.files.csvio import META_COLUMNS, ParsedCampaign, read_campaign
from bushing_pin.calibration.files.csvtable import parse_table, read_text
from bushing_pin.calibration.files.exports import ExportConvention
from bushing_pin.calibration.files.units import stated_units
from bushing_pin.calibration.identification.chain import Chain
from bushing_pin.errors import InvalidParameter, MalformedFile, excerpt

PathLike = str | os.PathLike[str]


def _layout(path: Path, parsed: ParsedCampaign) -> dict[str, object]:
    """What must agree between the files of a campaign: measurement type, columns, stated units."""
    header = parse_table(read_text(path), str(path)).header
    kind = None if parsed.campaign is None else parsed.campaign.measurement
    return {
        "measurement": kind,
        "columns": tuple(sorted(h for h in header if h not in META_COLUMNS)),
        "units": stated_units(path) or "(none stated)",
    }


def _difference(name: str, a: dict[str, object], b: dict[str, object]) -> str:
    """The first difference of two layouts, in words."""
    if a["measurement"] != b["measurement"]:
        return f"{b['measurement']} data, {name} has {a['measurement']} data"
    if a["columns"] != b["columns"]:
        ca, cb = set(map(str, a["columns"])), set(map(str, b["columns"]))  # type: ignore[call-overload]
        more, fewer = sorted(cb - ca), sorted(ca - cb)
        parts = ([f"column(s) {excerpt(more, 80)} that {name} has not"] if more else []) + (
            [f"no column(s) {excerpt(fewer, 80)}"] if fewer else []
        )
        return " and ".join(parts)
    return f"units {b['units']} in its header, {name} {a['units']}"


def read_campaign_files(
    paths: PathLike | Sequence[PathLike],
    chain: Chain,
    *,
    units: str = "m",
    fixed: dict[str, float] | None = None,
    convention: ExportConvention | None = None,
    label_files: bool = True,
) -> ParsedCampaign:
    """Read one campaign file, or several as the sessions of one campaign (module docstring).

    Args:
        paths: a file, or the files in session order (the first is the calibrated URDF's frame).
        chain: the model and the measured markers.
        units: unit of positions and distances in every file (m, mm, cm).
        fixed: values of joints the files have no column for (m, rad).
        convention: the controller's export conventions (every file).
        label_files: every file is a session (labels ``stem`` or ``stem:label``); ``False``: the files keep
            the labels of their session columns as written (files without one: no label).

    Returns:
        The joined campaign; ``lines`` and ``sources`` give every observation's line and file.

    Raises:
        MalformedFile: a file that cannot be read, that is only configurations, or whose layout or stated
            units differ from the first file's (naming it and the difference).
        InvalidParameter: two files of one stem; some files with a session column and others without
            (``label_files=False``).
    """
    if isinstance(paths, (str, os.PathLike)):
        return read_campaign(paths, chain, units=units, fixed=fixed, convention=convention)
    files = [Path(p) for p in paths]
    if len(files) == 1:
        return read_campaign(files[0], chain, units=units, fixed=fixed, convention=convention)
    if not files:
        raise InvalidParameter("no campaign file given")
    stems = [p.stem for p in files]
    dup = sorted({s for s in stems if stems.count(s) > 1})
    if dup:
        raise InvalidParameter(f"two campaign files are named {dup[0]!r}: every file's stem labels its session")
    parsed = [read_campaign(p, chain, units=units, fixed=fixed, convention=convention) for p in files]
    layouts = [_layout(p, q) for p, q in zip(files, parsed)]
    for p, q, lay in zip(files, parsed, layouts):
        q.measured(p)
        if lay != layouts[0]:
            raise MalformedFile(
                f"{p}: not the layout of {files[0].name}: {_difference(files[0].name, layouts[0], lay)}"
            )
    campaigns = [q.measured(p) for p, q in zip(files, parsed)]
    joined = campaigns[0]
    for c in campaigns[1:]:
        joined = joined.concatenate(c)
    distance = joined.measurement == "distance"
    if distance:
        sessions: tuple[str, ...] = ()
    elif label_files:
        sessions = tuple(
            f"{p.stem}:{s}" if q.sessions else p.stem
            for p, q, c in zip(files, parsed, campaigns)
            for s in (q.sessions or [""] * c.n_measurements)
        )
    elif any(q.sessions for q in parsed) and not all(q.sessions for q in parsed):
        raise InvalidParameter(
            "some held-out files have a session column and others not: name every row's session, or register "
            "their frames (--held-out-registration base)"
        )
    else:
        sessions = tuple(s for q in parsed for s in q.sessions)
    times = (
        None
        if any(q.times is None for q in parsed)
        else np.concatenate([q.times for q in parsed if q.times is not None])
    )
    return replace(
        parsed[0],
        campaign=joined,
        pose_ids=tuple(i for q in parsed for i in q.pose_ids),
        times=times,
        lines=tuple(n for q in parsed for n in q.lines),
        sessions=sessions,
        sources=tuple(p.name for p, q, c in zip(files, parsed, campaigns) for _ in range(c.n_measurements)),
    )
