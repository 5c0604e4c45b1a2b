"""Campaign CSV files.

Format: UTF-8 (a byte-order mark is accepted), comma separated, ``#`` starts a
comment line, one header line, then data rows. Columns, in any order:

* **joints**: one column per joint the file has, named as in the URDF (m for
  prismatic, rad for revolute and continuous joints). Every joint that moves a
  measured marker must be a column or be held (``fixed``: ``--fixed-joints``);
  any other joint of the model is held at its ``fixed`` value, else at the
  neutral configuration.
* **markers**, one of these layouts:
  - one marker: ``x,y,z`` (position) or ``x,y,z,qx,qy,qz,qw`` / ``x,y,z,roll,pitch,yaw`` (pose; FIGAROH's
    ``phix,phiy,phiz`` are read as roll, pitch, yaw);
  - several markers, numbered: ``x1,y1,z1,x2,...`` (``qx1 ... qw1`` or ``roll1 ...``): suffix k is the
    k-th marker given (``--frame`` / ``--marker``; a FIGAROH / motion-capture export); columns of
    suffixes beyond the markers given are ignored and reported;
  - several markers, named: ``hook_tcp.x,hook_tcp.y,hook_tcp.z,upper_hook.x,...`` (what
    ``calibrate simulate`` writes);
  - long: a ``marker`` column naming the marker of each row, and ``x,y,z[,...]``; rows of one
    configuration share a ``pose`` value (or, without a ``pose`` column, identical joint values).
  A marker missing at a configuration leaves all its cells of that row empty.
* **distance**: ``i,j,distance`` (0-based indices of two data rows, m), and a ``marker`` column when
  several markers are measured. A row may leave the joint cells empty (more pairs than
  configurations, at the end) or the pair cells empty (more configurations than pairs).
* ``pose`` (configuration index) and ``time`` (s) columns are allowed and kept (see
  :mod:`~bushing_pin.calibration.files.join`).
* ``session``: the tracker session of every row (an integer or a text label), position and pose data:
  each session has its own base frame (:mod:`~bushing_pin.calibration.identification.sessions`); a configuration-only
  file ignores it.
* **configurations only** (joint columns alone): a pose list for ``simulate --configurations``.

A controller's export (revolute joints in degrees, other joint names, a J3 relative to J2, positional
``q1..q4`` quaternion columns scalar first) is read with an
:class:`~bushing_pin.calibration.files.exports.ExportConvention` (``--angles``, ``--joint-map``, ``--coupled``,
``--quaternion``). Quaternions are unit, scalar last (Hamilton, as Pinocchio/ROS); roll-pitch-yaw in rad,
``R = Rz(yaw) Ry(pitch) Rx(roll)``. Positions and distances are in metres, or in the ``units`` given
(``mm`` for tracker exports). Malformed files raise :class:`~bushing_pin.errors.MalformedFile`
naming the file, the line and the reason, before any linear algebra: a cell that is not a number,
not finite or absurd (``|value| > 1e6``), a joint value outside its limits by more than 10 % of the
range (degrees given as radians?), a quaternion that is not unit.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from bushing_pin.calibration.files.csvlayout import (
    DISTANCE_COLUMNS,
    POSE_COLUMNS,
    POSITION_COLUMNS,
    joint_values,
    marker_layout,
    observation,
    parse_distances,
)
from bushing_pin.calibration.files.csvtable import (
    JointColumns,
    hold_configuration,
    number,
    parse_table,
    read_text,
)
from bushing_pin.calibration.files.exports import ExportConvention
from bushing_pin.calibration.identification.campaign import Campaign
from bushing_pin.calibration.identification.chain import Chain
from bushing_pin.errors import BushingPinError, InvalidParameter, MalformedFile, excerpt
from bushing_pin.io import atomic_write_text

META_COLUMNS = ("pose", "time", "session")
UNITS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2}


def _fmt(v: float) -> str:
    return repr(float(v))


# ------------------------------------------------------------------ writing
def _marker_columns(campaign: Campaign) -> list[tuple[str, ...]]:
    """Column names of each marker (writer layout)."""
    m = campaign.measurement
    base = POSE_COLUMNS if m == "pose" else POSITION_COLUMNS
    if len(campaign.markers) == 1:
        return [base]
    return [tuple(f"{name}.{c}" for c in base) for name in campaign.markers]


def campaign_to_csv(
    campaign: Campaign, model: pin.Model, comment: str | None = None, sessions: Sequence[str] | None = None
) -> str:
    """CSV text of a campaign (full float precision; joints of the model that a column can hold).

    ``sessions``: the tracker session of every configuration (a ``session`` column; position and pose only).
    """
    cols = JointColumns.of(model)
    buf = io.StringIO()
    if comment:
        for line in comment.splitlines():
            buf.write(f"# {line}\n")
    w = csv.writer(buf, lineterminator="\n")
    joints = [[_fmt(v) for v in cols.values(q)] for q in campaign.Q]
    if campaign.measurement == "distance":
        assert campaign.pairs is not None and campaign.distances is not None
        if sessions is not None:
            raise InvalidParameter("distances do not depend on the tracker's frame: no session column")
        several = len(campaign.markers) > 1
        w.writerow([*cols.names, *DISTANCE_COLUMNS, *(["marker"] if several else [])])
        for k in range(max(campaign.n_configurations, campaign.n_measurements)):
            row = joints[k] if k < campaign.n_configurations else [""] * len(cols.names)
            if k < campaign.n_measurements:
                row += [str(int(campaign.pairs[k, 0])), str(int(campaign.pairs[k, 1])), _fmt(campaign.distances[k])]
                row += [campaign.markers[campaign.marker[k]]] if several else []
            else:
                row += [""] * (3 + several)
            w.writerow(row)
        return buf.getvalue()
    per_marker = _marker_columns(campaign)
    labels = None if sessions is None else [str(v) for v in sessions]
    if labels is not None and len(labels) != campaign.n_configurations:
        raise InvalidParameter(f"{len(labels)} session labels for {campaign.n_configurations} configurations")
    w.writerow([*cols.names, *(c for group in per_marker for c in group), *(["session"] if labels else [])])
    width = len(per_marker[0])
    cells = np.full((campaign.n_configurations, len(per_marker) * width), "", dtype=object)
    assert campaign.points is not None and campaign.config is not None
    data = campaign.points if campaign.quats is None else np.concatenate([campaign.points, campaign.quats], 1)
    for k in range(campaign.n_measurements):
        c, m = campaign.config[k], campaign.marker[k]
        if cells[c, m * width] != "":
            raise InvalidParameter(f"marker {campaign.markers[m]} is observed twice at configuration {c}")
        cells[c, m * width : (m + 1) * width] = [_fmt(v) for v in data[k]]
    for k, (q_cells, marker_cells) in enumerate(zip(joints, cells)):
        w.writerow([*q_cells, *marker_cells, *([labels[k]] if labels else [])])
    return buf.getvalue()


def write_campaign(
    path: str | os.PathLike[str],
    campaign: Campaign,
    model: pin.Model,
    comment: str | None = None,
    sessions: Sequence[str] | None = None,
) -> Path:
    """Write a campaign CSV atomically (``sessions``: see :func:`campaign_to_csv`)."""
    return atomic_write_text(path, campaign_to_csv(campaign, model, comment, sessions))


def configurations_to_csv(model: pin.Model, Q: np.ndarray, comment: str | None = None) -> str:
    """A configuration list (joint columns only, m / rad) as CSV text, ``comment`` lines first (``# ...``)."""
    cols = JointColumns.of(model)
    buf = io.StringIO()
    if comment:
        buf.write("".join(f"# {line}\n" for line in comment.splitlines()))
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols.names)
    for q in np.asarray(Q, float):
        w.writerow([_fmt(v) for v in cols.values(q)])
    return buf.getvalue()


def write_configurations(
    path: str | os.PathLike[str], model: pin.Model, Q: np.ndarray, comment: str | None = None
) -> Path:
    """Write a configuration list (joint columns only) atomically (:func:`configurations_to_csv`)."""
    return atomic_write_text(path, configurations_to_csv(model, Q, comment))


# ------------------------------------------------------------------ reading
@dataclass(frozen=True)
class ParsedCampaign:
    """What :func:`parse_campaign` read: the campaign (or configurations) and notes for the user."""

    campaign: Campaign | None
    configurations: np.ndarray | None
    ignored_columns: tuple[str, ...] = ()
    held_joints: tuple[str, ...] = ()
    pose_ids: tuple[str, ...] = ()
    times: np.ndarray | None = None
    lines: tuple[int, ...] = ()  #: file line of every observation of a position/pose campaign (1-based)
    sessions: tuple[str, ...] = ()  #: tracker session label of every observation (``session`` column), or ``()``
    sources: tuple[str, ...] = ()  #: file name of every observation of a campaign in several files, or ``()``

    @property
    def read_configurations(self) -> np.ndarray:
        """``(N, nq)`` configurations read: the campaign's, or those of a configuration-only file (m, rad)."""
        if self.campaign is not None:
            return self.campaign.Q
        assert self.configurations is not None  # parse_campaign gives one of the two
        return self.configurations

    def measured(self, source: object = "<csv>") -> Campaign:
        """The campaign; a configuration-only file is a :class:`MalformedFile` naming ``source``."""
        if self.campaign is None:
            raise MalformedFile(
                f"{source}: has configurations only; a campaign needs x,y,z (position), x,y,z,qx,qy,qz,qw or "
                "x,y,z,roll,pitch,yaw (pose), or i,j,distance (distance) columns"
            )
        return self.campaign


def parse_campaign(
    text: str,
    chain: Chain,
    source: str = "<csv>",
    *,
    units: str = "m",
    fixed: dict[str, float] | None = None,
    require_joints: bool = True,
    convention: ExportConvention | None = None,
) -> ParsedCampaign:
    """Parse campaign CSV text for the markers and model of ``chain`` (layouts in the module docstring).

    Args:
        text: file content.
        chain: the model and the measured markers (its joints are the ones a marker depends on).
        source: file name for messages.
        units: unit of positions and distances in the file: ``m`` (default), ``mm`` or ``cm``.
        fixed: ``{joint: value}`` (m, rad) for joints without a column (``--fixed-joints``).
        require_joints: a file without the joints the markers depend on is refused (``False`` for a
            tracker export whose configurations come from a joint log, :mod:`~bushing_pin.calibration.files.join`).
        convention: the controller's and the tracker's conventions (degrees, joint names, coupled
            joints, quaternion order: :mod:`~bushing_pin.calibration.files.exports`); default: the URDF's (rad, its
            names, xyzw).

    Returns:
        A :class:`ParsedCampaign` with the :class:`Campaign` (or the configurations of a
        configuration-only file).

    Raises:
        MalformedFile: with ``source``, the line number and the reason.
        InvalidParameter: bad ``units``, ``fixed`` or ``convention`` (a name that is not a joint of the model).
    """
    if units not in UNITS:
        raise InvalidParameter(f"units must be one of {', '.join(UNITS)}, got {units!r}")
    scale = UNITS[units]
    jc = JointColumns.of(chain.model)
    hold = hold_configuration(jc, fixed)
    convention = convention or ExportConvention()
    convention.check(jc)
    table, plan = convention.plan(parse_table(text, source), jc)
    header = list(table.header)
    joint_cols = [h for h in header if h in jc.names]
    missing = [n for n in chain.names if n not in plan.provided and n not in (fixed or {})]
    if missing and require_joints:
        raise table.error(
            table.header_line,
            f"missing joint column(s) {missing}: the measured markers ({', '.join(chain.marker_names)}) depend on "
            "them; add the columns or hold them (fixed joints)",
        )
    held = tuple(n for n in jc.names if n not in plan.provided)
    rest = [h for h in header if h not in joint_cols and h not in META_COLUMNS and h != "marker"]
    markers = chain.marker_names
    pose_col, time_col, long = "pose" in header, "time" in header, "marker" in header
    if set(DISTANCE_COLUMNS) <= set(rest):
        if "session" in header:
            raise table.error(
                table.header_line, "a session column in a distance file: distances do not depend on the tracker's frame"
            )
        extra = sorted(set(rest) - set(DISTANCE_COLUMNS))
        if extra:
            raise table.error(table.header_line, f"unknown column(s) {excerpt(extra, 120)} in a distance file")
        return ParsedCampaign(
            parse_distances(table, chain, joint_cols, jc, hold, scale, long, plan), None, held_joints=held
        )
    if not rest:
        if long:
            raise table.error(table.header_line, "a marker column but no x,y,z columns")
        Q, times = [], []
        ids: list[str] = []
        for ln, line in table.rows:
            cells = dict(zip(header, line))
            Q.append(jc.configuration(joint_values(table, ln, cells, joint_cols, jc, plan), hold))
            ids.append(cells["pose"] if pose_col else str(len(ids)))
            times.append(number(table, ln, "time", cells["time"]) if time_col else np.nan)
        if not Q:
            raise MalformedFile(f"{source}: no data rows")
        return ParsedCampaign(
            None, np.array(Q), held_joints=held, pose_ids=tuple(ids), times=np.array(times) if time_col else None
        )
    if long:
        kind, groups, ignored = marker_layout(table, rest, ("marker",), convention.quaternion_aliases)
        groups = {"*": groups["marker"]}
    else:
        kind, groups, ignored = marker_layout(table, rest, markers, convention.quaternion_aliases)
    Q, config, marker, data, ids, times = [], [], [], [], [], []
    lines: list[int] = []
    session_of: list[str] = []
    key_of: dict[object, int] = {}
    for lineno, row in table.rows:
        cells = dict(zip(header, row))
        values = joint_values(table, lineno, cells, joint_cols, jc, plan)
        if long:
            name = cells["marker"]
            if name not in markers:
                raise table.error(lineno, f"marker {excerpt(name)} is not measured here ({', '.join(markers)})")
            key: object = (
                cells["pose"] if pose_col else cells["time"] if time_col else tuple(values[n] for n in joint_cols)
            )
        else:
            key = object()  # every wide row is its own configuration
        if key not in key_of:
            key_of[key] = len(Q)
            Q.append(jc.configuration(values, hold))
            ids.append(cells["pose"] if pose_col else str(len(ids)))
            times.append(number(table, lineno, "time", cells["time"]) if time_col else np.nan)
        elif long and pose_col and not np.array_equal(Q[key_of[key]], jc.configuration(values, hold)):
            raise table.error(lineno, f"pose {excerpt(cells['pose'])} has other joint values than on an earlier line")
        c = key_of[key]
        for name, cols in groups.items():
            obs = observation(table, lineno, cells, cols, scale)
            if obs is None:
                continue
            config.append(c)
            lines.append(lineno)
            if "session" in header:
                if not cells["session"] or len(cells["session"]) > 64:
                    raise table.error(lineno, "a session cell must name the row's tracker session (1 to 64 characters)")
                session_of.append(cells["session"])
            marker.append(markers.index(cells["marker"]) if long else markers.index(name))
            data.append(obs)
    if not Q:
        raise MalformedFile(f"{source}: no data rows")
    if not data:
        raise MalformedFile(f"{source}: no measured points (every marker cell is empty)")
    D = np.array(data)
    seen = set()
    for c, m in zip(config, marker):
        if (c, m) in seen:
            raise MalformedFile(f"{source}: marker {markers[m]} is measured twice at configuration {excerpt(ids[c])}")
        seen.add((c, m))
    unseen = [m for k, m in enumerate(markers) if k not in set(marker)]
    if unseen:
        raise MalformedFile(f"{source}: marker(s) {unseen} are never measured")
    try:
        camp = Campaign(
            kind,
            tuple(chain.model.names[1:]),
            np.array(Q),
            points=D[:, :3],
            quats=D[:, 3:] if kind == "pose" else None,
            markers=markers,
            config=np.array(config),
            marker=np.array(marker),
        )
    except BushingPinError as exc:
        raise MalformedFile(f"{source}: {exc}") from exc
    return ParsedCampaign(
        camp,
        None,
        tuple(ignored),
        held,
        tuple(ids),
        np.array(times) if time_col else None,
        tuple(lines),
        tuple(session_of),
    )


def read_campaign(
    path: str | os.PathLike[str],
    chain: Chain,
    *,
    units: str = "m",
    fixed: dict[str, float] | None = None,
    convention: ExportConvention | None = None,
) -> ParsedCampaign:
    """Read a campaign (or configuration-only) CSV file; see :func:`parse_campaign`."""
    return parse_campaign(read_text(path), chain, str(path), units=units, fixed=fixed, convention=convention)


def read_measured_campaign(
    path: str | os.PathLike[str],
    chain: Chain,
    *,
    units: str = "m",
    fixed: dict[str, float] | None = None,
    convention: ExportConvention | None = None,
) -> Campaign:
    """Read a campaign CSV that must hold measurements (not only configurations)."""
    return read_campaign(path, chain, units=units, fixed=fixed, convention=convention).measured(path)


def predict_at_configurations(
    source: str | os.PathLike[str] | np.ndarray | None,
    chain: Chain,
    fixed: dict[str, float] | None = None,
    convention: ExportConvention | None = None,
) -> np.ndarray | None:
    """The ``--predict-at`` configurations: ``(N, nq)`` (m, rad), or ``None`` when none are named.

    Args:
        source: an array of configurations, or a CSV read like the campaign (joint columns named as in the
            URDF, or mapped by the controller's conventions; a campaign file's configurations count too).
        chain: the nominal chain (its joint limits are checked, as for a campaign).
        fixed: values of joints the file has no column for (m, rad).
        convention: the controller's conventions of the campaign (degrees, joint-name map, coupled joints).

    Raises:
        MalformedFile: a file that cannot be read (with its line).
    """
    if source is None:
        return None
    if isinstance(source, np.ndarray):
        return chain.check_q(np.atleast_2d(source))
    return read_campaign(source, chain, fixed=fixed, convention=convention).read_configurations
