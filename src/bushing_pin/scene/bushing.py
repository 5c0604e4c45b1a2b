"""The valve-side bushing: a cylinder in the robot's base frame, with hoisting holes.

Defaults are those of the packaged scene file (``default_scene.yaml``, the one place
they are typed): the paper's Table 1 ("3D model bushing" row, mm converted to m; the
constants below keep the paper's numbers for the Table 1 comparison, and a test checks
that the file agrees): the axis passes through ``point`` with unit ``direction``, radius
0.21567 m. Along the axis we use the coordinate ``s`` (m) from ``point``,
positive towards the transformer (the outlet device); the valve-hall tip with
the equalising cap is at negative ``s``, nearer the robot.

What the paper does not give is chosen here and documented: the visible
(air-side) length, the equalising cap, the hoisting-hole positions, the rope
standoff of the hooks and the insertion depth (the travel along the axis that
frees the bushing from the outlet device).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from bushing_pin.errors import InvalidParameter
from bushing_pin.io.structured import load_yaml_file
from bushing_pin.spatial import axis_angle

#: Table 1, 3D model bushing: axis point (m), direction, radius (m).
TABLE1_MODEL_POINT = (0.92797685, 1.87539071, 2.09553191)
TABLE1_MODEL_DIRECTION = (0.10453, 0.87811, 0.46689)
TABLE1_MODEL_RADIUS = 0.21567
#: Table 1, ROS fitting bushing (the paper's fit): axis point (m), direction, radius (m).
TABLE1_ROS_POINT = (0.95429763, 2.09649921, 2.21309613)
TABLE1_ROS_DIRECTION = (0.10815, 0.87800, 0.46627)
TABLE1_ROS_RADIUS = 0.21569
#: Table 1, offset angle B between the two axes (deg, as printed).
TABLE1_OFFSET_ANGLE_DEG = 0.21088


def _packaged_defaults() -> tuple[dict[str, list[float]], dict[str, float]]:
    """The ``bushing`` section of the packaged ``default_scene.yaml``: the one place its defaults are typed.

    Returns:
        ``(vectors, scalars)``: the 3-vectors (``point``, ``direction``) and the numbers (m, kg).
    """
    section = load_yaml_file(Path(__file__).with_name("default_scene.yaml"), "packaged scene file")["bushing"]
    section.pop("color")
    vectors = {k: [float(x) for x in v] for k, v in section.items() if isinstance(v, list)}
    scalars = {k: float(v) for k, v in section.items() if not isinstance(v, list)}
    return vectors, scalars


_VECTORS, _DEFAULTS = _packaged_defaults()


def _unit(v: np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(v, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InvalidParameter(f"{name} must be 3 finite numbers, got {v!r}")
    norm = float(np.linalg.norm(arr))
    if norm < 1e-12:
        raise InvalidParameter(f"{name} must be non-zero, got {v!r}")
    return arr / norm


@dataclass(frozen=True)
class Bushing:
    """A valve-side bushing in the base frame (all lengths in metres).

    Attributes:
        point: ``(3,)`` a point on the axis (Table 1), base frame (m).
        direction: ``(3,)`` unit axis direction, from the valve-hall tip towards
            the transformer (normalised on construction).
        radius: shed radius of the cylinder (m).
        s_tip: axial coordinate of the valve-hall tip, where the equalising cap
            sits (m, negative).
        s_flange: axial coordinate of the mounting flange at the outlet device (m).
        cap_radius: radius of the equalising cap, a sphere centred on the axis at
            the tip (m).
        insertion_depth: travel along ``-direction`` that frees the bushing from
            the outlet device, and the insertion length on reinstallation (m).
        s_lower_hole: axial coordinate of the hoisting hole taken by the lower
            hook (``hook_tcp``) (m).
        s_upper_hole: axial coordinate of the hoisting hole taken by the upper
            hook (m); ``s_upper_hole - s_lower_hole`` is the hook spacing.
        standoff: rope length from a hoisting hole on the axis up to the hook's
            rope mouth, perpendicular to the axis in the vertical plane (m).
        mass: bushing mass (kg), paper Sec. 3.4.
        s_com: axial coordinate of the bushing's centre of mass (m), between the hoisting holes; it
            sets how the weight splits between the hooks (lever rule, :attr:`hook_shares`). The paper
            loads the hooks 1:1 and 2:1; the default, midway between the holes, is its 1:1 case.
        hole_clearance: how far a rope mouth may land from its hole target (3-D distance) and still take the
            hoisting hole: the radial play of the hook's pin in the hole (m). The go / no-go of
            :mod:`bushing_pin.budget` compares the landing error's distribution with it.
    """

    point: np.ndarray = field(default_factory=lambda: np.array(_VECTORS["point"], dtype=float))
    direction: np.ndarray = field(default_factory=lambda: np.array(_VECTORS["direction"], dtype=float))
    radius: float = _DEFAULTS["radius"]
    s_tip: float = _DEFAULTS["s_tip"]
    s_flange: float = _DEFAULTS["s_flange"]
    cap_radius: float = _DEFAULTS["cap_radius"]
    insertion_depth: float = _DEFAULTS["insertion_depth"]
    s_lower_hole: float = _DEFAULTS["s_lower_hole"]
    s_upper_hole: float = _DEFAULTS["s_upper_hole"]
    standoff: float = _DEFAULTS["standoff"]
    mass: float = _DEFAULTS["mass"]
    s_com: float = _DEFAULTS["s_com"]
    hole_clearance: float = _DEFAULTS["hole_clearance"]

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", _unit_point(self.point))
        object.__setattr__(self, "direction", _unit(self.direction, "bushing direction"))
        for name in ("radius", "cap_radius", "insertion_depth", "standoff", "mass", "hole_clearance"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise InvalidParameter(f"bushing {name} = {value!r} must be > 0")
        if not self.s_tip < self.s_lower_hole < self.s_upper_hole < self.s_flange:
            raise InvalidParameter(
                "bushing axial coordinates must satisfy s_tip < s_lower_hole < s_upper_hole < s_flange, got "
                f"{self.s_tip}, {self.s_lower_hole}, {self.s_upper_hole}, {self.s_flange} m"
            )
        if not (np.isfinite(self.s_com) and self.s_lower_hole <= self.s_com <= self.s_upper_hole):
            raise InvalidParameter(
                f"bushing s_com = {self.s_com!r} m must lie between the hoisting holes "
                f"[{self.s_lower_hole}, {self.s_upper_hole}] m (the hooks cannot hold it otherwise)"
            )

    def with_changes(self, **changes: Any) -> Bushing:
        """A copy with some fields replaced (validated)."""
        return replace(self, **changes)

    # ------------------------------------------------------------ geometry
    @property
    def length(self) -> float:
        """Air-side length from tip to flange (m)."""
        return self.s_flange - self.s_tip

    @property
    def hook_spacing(self) -> float:
        """Distance between the two hoisting holes along the axis (m)."""
        return self.s_upper_hole - self.s_lower_hole

    @property
    def hook_shares(self) -> tuple[float, float]:
        """Fractions of the weight on the lower (``hook_tcp``) and the upper hook, from :attr:`s_com` (lever rule)."""
        upper = (self.s_com - self.s_lower_hole) / self.hook_spacing
        return float(1.0 - upper), float(upper)

    def at(self, s: float | np.ndarray) -> np.ndarray:
        """Point(s) on the axis at axial coordinate(s) ``s`` (m): ``(3,)`` or ``(N, 3)``."""
        s_arr = np.asarray(s, dtype=float)
        return self.point + s_arr[..., None] * self.direction

    @property
    def up(self) -> np.ndarray:
        """Unit vector perpendicular to the axis, in the vertical plane, pointing up."""
        z = np.array([0.0, 0.0, 1.0])
        n = z - (z @ self.direction) * self.direction
        norm = np.linalg.norm(n)
        if norm < 1e-9:
            raise InvalidParameter("a vertical bushing has no 'up' side for the ropes")
        return n / norm

    @property
    def tip(self) -> np.ndarray:
        """Centre of the equalising cap (m, base frame)."""
        return self.at(self.s_tip)

    @property
    def centroid_point(self) -> np.ndarray:
        """Middle of the air-side cylinder on the axis (m)."""
        return self.at(0.5 * (self.s_tip + self.s_flange))

    def hook_target(self, hook: str = "lower", shift: float | np.ndarray = 0.0) -> np.ndarray:
        """Rope-mouth position of a hook when it holds its hoisting hole (m).

        Args:
            hook: ``"lower"`` (``hook_tcp``) or ``"upper"`` (``upper_hook``).
            shift: move along the axis by this much (m), e.g. ``-insertion_depth``
                for the extracted position; an ``(N,)`` array gives ``(N, 3)`` positions.
        """
        if hook not in ("lower", "upper"):
            raise InvalidParameter(f"hook must be 'lower' or 'upper', got {hook!r}")
        s = self.s_lower_hole if hook == "lower" else self.s_upper_hole
        return self.at(s + shift) + self.standoff * self.up

    def distance_to_axis(self, points: np.ndarray) -> np.ndarray:
        """Distance of points ``(N, 3)`` (m) to the infinite axis line: ``(N,)`` (m)."""
        d = np.asarray(points, dtype=float) - self.point
        along = d @ self.direction
        return np.linalg.norm(d - along[..., None] * self.direction, axis=-1)


def _unit_point(p: np.ndarray) -> np.ndarray:
    arr = np.asarray(p, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InvalidParameter(f"bushing point must be 3 finite numbers (m), got {p!r}")
    return arr


def axis_angle_deg(d1: np.ndarray, d2: np.ndarray) -> float:
    """Angle between two axis directions (deg), sign-insensitive (an axis has no sense)."""
    return math.degrees(axis_angle(_unit(d1, "d1"), _unit(d2, "d2")))
