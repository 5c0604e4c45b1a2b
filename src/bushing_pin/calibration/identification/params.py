"""Named geometric error parameters of a serial chain (the calibration's unknowns).

The error model (the paper's Eq. 34-38 written on Pinocchio's
joint placements):

* every joint placement ``M_j`` (``model.jointPlacements[j]``) becomes
  ``M_j exp6(delta_j)`` with ``delta_j = [t; r]`` an se(3) increment in the
  joint frame (metres, radians; 6 per joint);
* every joint reads ``q_j + o_j`` (a zero offset, m or rad; 1 per joint);
* the base frame, i.e. the robot's root frame in the measurement-system frame,
  is ``B0 exp6(delta_b)`` (6);
* every measured marker (:mod:`~bushing_pin.calibration.identification.markers`: a reflector on
  ``hook_tcp``, another on ``upper_hook``, mocap markers on a wrist): a point
  ``p_m0 + delta_m`` in its parent-joint frame (3, position and distance
  measurements) or a frame ``M_m0 exp6(delta_m)`` (6, pose measurements).

Parameter names carry their unit: ``turntable.placement.rx_rad``,
``luffing.offset_rad``, ``base.tz_m``, ``tool.hook_tcp.ty_m`` (group ``tool``:
the measured markers).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Literal

import numpy as np

from bushing_pin.errors import InvalidParameter, UnknownName
from bushing_pin.model import TOOL_FRAME

Measurement = Literal["position", "pose", "distance"]
MEASUREMENTS: tuple[str, ...] = ("position", "pose", "distance")
_SE3 = ("tx", "ty", "tz", "rx", "ry", "rz")


def check_measurement(kind: str) -> str:
    """Return ``kind`` if it is a measurement type, else raise :class:`InvalidParameter`."""
    if kind not in MEASUREMENTS:
        raise InvalidParameter(f"measurement must be one of {', '.join(MEASUREMENTS)}, got {kind!r}")
    return kind


@dataclass(frozen=True)
class ParameterLayout:
    """Order, names and units of the full error-parameter vector.

    Vector order: 6 placement parameters per joint, one offset per joint, 6 base parameters, then the
    tool parameters of every marker (3 or 6 each, in marker order).

    Attributes:
        joint_names: chain joints in order (those supporting a measured marker).
        revolute: ``(n,)`` booleans, True for revolute joints.
        measurement: ``"position"``, ``"pose"`` or ``"distance"``.
        markers: names of the measured markers (default the lower hook ``hook_tcp``).
    """

    joint_names: tuple[str, ...]
    revolute: tuple[bool, ...]
    measurement: str
    markers: tuple[str, ...] = (TOOL_FRAME,)

    def __post_init__(self) -> None:
        check_measurement(self.measurement)
        if not self.markers or len(set(self.markers)) != len(self.markers):
            raise InvalidParameter(f"markers must be unique and at least one, got {self.markers}")

    @property
    def n_joints(self) -> int:
        """Number of chain joints."""
        return len(self.joint_names)

    @property
    def n_markers(self) -> int:
        """Number of measured markers."""
        return len(self.markers)

    @property
    def tool_size(self) -> int:
        """Parameters per marker: 3 for a measured point, 6 for a measured frame."""
        return 6 if self.measurement == "pose" else 3

    @property
    def size(self) -> int:
        """Length of the full parameter vector: ``7 n + 6 + tool_size * n_markers``."""
        return 7 * self.n_joints + 6 + self.tool_size * self.n_markers

    def placement_slice(self, k: int) -> slice:
        """Slice of joint ``k``'s 6 placement parameters ``[t (m); r (rad)]``."""
        return slice(6 * k, 6 * k + 6)

    @property
    def offset_slice(self) -> slice:
        """Slice of the ``n`` joint offsets (m or rad)."""
        return slice(6 * self.n_joints, 7 * self.n_joints)

    @property
    def base_slice(self) -> slice:
        """Slice of the 6 base-frame parameters ``[t (m); r (rad)]``."""
        return slice(7 * self.n_joints, 7 * self.n_joints + 6)

    @property
    def tool_slice(self) -> slice:
        """Slice of every marker's tool parameters (all markers, in order)."""
        start = 7 * self.n_joints + 6
        return slice(start, self.size)

    def marker_slice(self, m: int) -> slice:
        """Slice of marker ``m``'s tool parameters (3 point offsets in m, or 6 frame increments)."""
        start = 7 * self.n_joints + 6 + self.tool_size * m
        return slice(start, start + self.tool_size)

    def marker_index(self, name: str) -> int:
        """Position of marker ``name`` in :attr:`markers`.

        Raises:
            UnknownName: no such marker.
        """
        try:
            return self.markers.index(name)
        except ValueError:
            raise UnknownName(f"unknown marker {name!r}; measured markers: {', '.join(self.markers)}") from None

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names with units, in vector order."""
        return _names(self)

    @property
    def units(self) -> tuple[str, ...]:
        """Unit of every parameter (``"m"`` or ``"rad"``)."""
        return tuple(n.rsplit("_", 1)[1] for n in self.names)

    @property
    def groups(self) -> tuple[str, ...]:
        """Group of every parameter: ``placement``, ``offset``, ``base`` or ``tool``."""
        return _groups(self)

    @property
    def owners(self) -> tuple[str, ...]:
        """What every parameter belongs to: its joint, ``"base"`` or its marker."""
        return _owners(self)

    @property
    def is_angle(self) -> np.ndarray:
        """``(size,)`` booleans: True for parameters in radians."""
        return np.array([u == "rad" for u in self.units])

    def index(self, name: str) -> int:
        """Position of parameter ``name`` in the vector.

        Raises:
            UnknownName: no such parameter.
        """
        try:
            return self.names.index(name)
        except ValueError:
            raise UnknownName(
                f"unknown calibration parameter {name!r}; e.g. {self.names[0]}, "
                f"{self.names[self.offset_slice.start]}, base.tx_m, {self.names[self.tool_slice.start]}"
            ) from None

    def zeros(self) -> np.ndarray:
        """The nominal (zero-error) parameter vector, shape ``(size,)``."""
        return np.zeros(self.size)

    def check(self, x: np.ndarray) -> np.ndarray:
        """Validate a parameter vector (shape ``(size,)``, finite) and return it as floats."""
        arr = np.asarray(x, dtype=float)
        if arr.shape != (self.size,):
            raise InvalidParameter(
                f"{self.measurement} parameter vector must have shape ({self.size},), got {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidParameter("parameter vector has NaN or inf")
        return arr

    def with_measurement(self, measurement: str) -> ParameterLayout:
        """The same chain and markers with another measurement type."""
        return ParameterLayout(self.joint_names, self.revolute, check_measurement(measurement), self.markers)

    def to_dict(self, x: np.ndarray) -> dict[str, float]:
        """``{name: value}`` of a parameter vector (SI units)."""
        return dict(zip(self.names, self.check(x).tolist()))


# The name tuples of a layout, built once per distinct layout (an identification reads them thousands of times).
@functools.lru_cache(maxsize=64)
def _names(layout: ParameterLayout) -> tuple[str, ...]:
    out = []
    for name in layout.joint_names:
        out += [f"{name}.placement.{c}_{'m' if c[0] == 't' else 'rad'}" for c in _SE3]
    out += [f"{name}.offset_{'rad' if rev else 'm'}" for name, rev in zip(layout.joint_names, layout.revolute)]
    out += [f"base.{c}_{'m' if c[0] == 't' else 'rad'}" for c in _SE3]
    for marker in layout.markers:
        out += [f"tool.{marker}.{c}_{'m' if c[0] == 't' else 'rad'}" for c in _SE3[: layout.tool_size]]
    return tuple(out)


@functools.lru_cache(maxsize=64)
def _groups(layout: ParameterLayout) -> tuple[str, ...]:
    n = layout.n_joints
    return ("placement",) * (6 * n) + ("offset",) * n + ("base",) * 6 + ("tool",) * (layout.size - 7 * n - 6)


@functools.lru_cache(maxsize=64)
def _owners(layout: ParameterLayout) -> tuple[str, ...]:
    out = [j for j in layout.joint_names for _ in range(6)] + list(layout.joint_names) + ["base"] * 6
    out += [m for m in layout.markers for _ in range(layout.tool_size)]
    return tuple(out)
