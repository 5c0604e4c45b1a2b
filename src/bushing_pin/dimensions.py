"""Dimensions and joint limits of the replacement manipulator.

This is the single place where numbers of the machine are typed in: the paper's
link dimensions (Sec. 4.1, Eq. 8 and 11), the joint limits chosen for a
6.8 m x 2.75 m x 3.0 m machine, the supports (balance legs, pads, wheels) and the
hydraulic cylinders. They feed the xacro template (:mod:`bushing_pin.description`);
everything downstream reads them back from the URDF: from the Pinocchio model
(positions of pads, wheels and cylinder pins are URDF frames) or, for what a URDF
cannot hold as geometry (pad and tyre contact areas, bores, ratings), from its
``<bushing_pin:equipment>`` block (:mod:`bushing_pin.equipment`), never from here.

All lengths are metres, angles radians, velocities m/s or rad/s, efforts N or
N m, pressures Pa.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING

from bushing_pin.errors import InvalidParameter, UnknownName

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

#: Joint names in chain order (the Pinocchio model's joint order).
JOINT_NAMES: tuple[str, ...] = (
    "longitudinal_slide",
    "horizontal_slide",
    "vertical_lift",
    "turntable",
    "luffing",
    "boom_translation",
    "hook_telescope",
)

#: Joint types in chain order: ``"prismatic"`` or ``"revolute"``.
JOINT_TYPES: dict[str, str] = {
    "longitudinal_slide": "prismatic",
    "horizontal_slide": "prismatic",
    "vertical_lift": "prismatic",
    "turntable": "revolute",
    "luffing": "revolute",
    "boom_translation": "prismatic",
    "hook_telescope": "prismatic",
}

LIMIT_FIELDS: tuple[str, ...] = ("lower", "upper", "velocity", "effort")
#: Fields of a hydraulic cylinder, set as ``JOINT.bore`` etc.
CYLINDER_FIELDS: tuple[str, ...] = ("bore", "rod", "count")

#: Physical range of every dimension (m): a model outside them is not this machine (6.8 m x 2.75 m
#: x 3.0 m, boom reach a few metres) and the rest of the package would refuse it. ``d7 > 0`` keeps the
#: two hooks apart; the other minima allow the degenerate-but-valid zero offsets of the closed form.
DIMENSION_RANGES: dict[str, tuple[float, float]] = {
    "h1": (0.0, 1.0),
    "h5": (0.2, 3.0),
    "d5": (0.0, 2.0),
    "d6": (0.5, 6.8),
    "a7": (0.0, 2.75),
    "d7": (0.1, 6.8),
}
#: Joint-limit ranges by joint type: position (m or rad), velocity (m/s or rad/s), effort (N or N m).
POSITION_RANGE = {"prismatic": (-6.8, 6.8), "revolute": (-math.pi, math.pi)}
VELOCITY_MAX = {"prismatic": 1.0, "revolute": 1.0}
EFFORT_MAX = {"prismatic": 1.0e7, "revolute": 1.0e7}
#: Units of each limit field by joint type (for messages and for ``--set`` values with units).
LIMIT_UNITS = {
    "prismatic": {"lower": "m", "upper": "m", "velocity": "m/s", "effort": "N"},
    "revolute": {"lower": "rad", "upper": "rad", "velocity": "rad/s", "effort": "N m"},
}
_QUANTITY = {
    "prismatic": {"lower": "length", "upper": "length", "velocity": "speed", "effort": "force"},
    "revolute": {"lower": "angle", "upper": "angle", "velocity": "angular_speed", "effort": "torque"},
}


@dataclass(frozen=True)
class Dimensions:
    """Link dimensions of the paper (Sec. 4.1), metres.

    Attributes:
        h1: height of the joint-2/3/4 axis point above the base frame S (m).
        h5: height of the luffing axis above the turntable point (m).
        d5: offset along -y of the luffing axis from the turntable axis (m).
        d6: distance along y from the luffing axis to the boom head (m).
        a7: offset along -x of the hook-distance boom from the luffing boom (m).
        d7: distance along -y from the boom head to the lower hook (m).
    """

    h1: float = 0.120
    h5: float = 1.600
    d5: float = 0.450
    d6: float = 2.300
    a7: float = 0.700
    d7: float = 1.500

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            _check_finite(f.name, value)
            if value < 0.0:
                raise InvalidParameter(f"dimension {f.name} = {value:g} m is negative; lengths must be >= 0 m")
            low, high = DIMENSION_RANGES[f.name]
            if not low <= value <= high:
                raise InvalidParameter(
                    f"dimension {f.name} = {value:g} m is outside its physical range [{low:g}, {high:g}] m"
                )

    @property
    def H(self) -> float:
        """Height of the luffing axis above S, h1 + h5 (m)."""
        return self.h1 + self.h5


@dataclass(frozen=True)
class JointLimits:
    """Limits of one joint.

    Attributes:
        lower: lower position limit (m or rad).
        upper: upper position limit (m or rad).
        velocity: speed limit (m/s or rad/s), > 0.
        effort: force or torque limit (N or N m), > 0.
    """

    lower: float
    upper: float
    velocity: float
    effort: float

    def check(self, joint: str) -> None:
        """Raise :class:`InvalidParameter` if the limits are inconsistent."""
        kind = JOINT_TYPES[joint]
        unit = LIMIT_UNITS[kind]
        for name in LIMIT_FIELDS:
            _check_finite(f"{joint}.{name}", getattr(self, name))
        if self.lower > self.upper:
            raise InvalidParameter(
                f"{joint}: lower limit {self.lower:g} {unit['lower']} > upper limit {self.upper:g} "
                f"{unit['upper']}; need lower <= upper"
            )
        low, high = POSITION_RANGE[kind]
        for name in ("lower", "upper"):
            value = getattr(self, name)
            if not low - 1e-12 <= value <= high + 1e-12:
                span = "[-pi, pi]" if kind == "revolute" else f"[{low:g}, {high:g}] m"
                raise InvalidParameter(f"{joint}.{name} = {value:g} {unit[name]} is outside {span}")
        for name, top in (("velocity", VELOCITY_MAX[kind]), ("effort", EFFORT_MAX[kind])):
            value = getattr(self, name)
            if not 0.0 < value <= top:
                raise InvalidParameter(f"{joint}.{name} = {value:g} {unit[name]} must be in (0, {top:g}] {unit[name]}")


@dataclass(frozen=True)
class Supports:
    """Balance legs (with pads) and wheels of the mobile chassis, metres.

    The paper gives none of these numbers (Sec. 3.2 only says the legs are propped up during
    operation); they are chosen for the 6.8 m x 2.75 m chassis of a 15 t machine. The legs and
    wheels sit symmetrically about the chassis centre; the pads stand on the floor (the URDF's
    ``ground`` frame, 0.85 m below the deck).

    Attributes:
        leg_track: distance across (x) between the left and right leg axes (m); 2.51 m puts the
            legs 0.12 m inside the 2.75 m chassis sides.
        leg_base: distance along (y) between the front and rear leg axes (m); 6.56 m, 0.12 m inside
            the 6.8 m chassis ends.
        pad_size: side of the square pad under each leg (m); 0.45 m (0.2025 m^2) keeps the worst
            pad under the default floor rating.
        pad_thickness: steel pad thickness (m).
        wheel_track: distance across (x) between the left and right wheel centres (m).
        wheel_base: distance along (y) between the front and rear axles (m).
        wheel_radius: wheel radius (m); the wheels touch the floor.
        wheel_width: tyre width (m).
        tyre_contact_length: length of a (solid) tyre's contact patch along the travel (m); with
            ``wheel_width`` the area for the wheels' ground pressure.
    """

    leg_track: float = 2.51
    leg_base: float = 6.56
    pad_size: float = 0.45
    pad_thickness: float = 0.05
    wheel_track: float = 2.2
    wheel_base: float = 4.6
    wheel_radius: float = 0.25
    wheel_width: float = 0.2
    tyre_contact_length: float = 0.1

    def __post_init__(self) -> None:
        _check_positive(self)
        if self.wheel_width >= self.wheel_track:
            raise InvalidParameter(f"wheel_width = {self.wheel_width!r} m must be < wheel_track {self.wheel_track!r} m")

    @property
    def pad_area(self) -> float:
        """Contact area of one pad (m^2)."""
        return self.pad_size**2

    @property
    def tyre_contact_area(self) -> float:
        """Contact area of one tyre (m^2)."""
        return self.wheel_width * self.tyre_contact_length


@dataclass(frozen=True)
class Cylinder:
    """A double-acting hydraulic cylinder (or ``count`` equal ones acting together).

    Attributes:
        bore: piston diameter (m).
        rod: rod diameter (m), < bore.
        count: cylinders sharing the load (-), >= 1.
    """

    bore: float
    rod: float
    count: int = 1

    def check(self, joint: str) -> None:
        """Raise :class:`InvalidParameter` if the cylinder is not physical."""
        for name in CYLINDER_FIELDS:
            _check_finite(f"{joint}.{name}", getattr(self, name))
        if not 0.0 < self.rod < self.bore:
            raise InvalidParameter(f"{joint}: cylinder rod {self.rod!r} m must be > 0 and < bore {self.bore!r} m")
        if self.count < 1 or self.count != int(self.count):
            raise InvalidParameter(f"{joint}.count = {self.count!r} must be a whole number >= 1")

    @property
    def piston_area(self) -> float:
        """Piston-side area of all ``count`` cylinders (m^2): pushes the rod out."""
        return self.count * math.pi * self.bore**2 / 4.0

    @property
    def annulus_area(self) -> float:
        """Rod-side (annulus) area of all ``count`` cylinders (m^2): pulls the rod in."""
        return self.count * math.pi * (self.bore**2 - self.rod**2) / 4.0


def _default_cylinders() -> dict[str, Cylinder]:
    """Plausible cylinders for the joint efforts of :func:`_default_limits` at <= 25 MPa."""
    return {
        # slides: one 63/36 mm cylinder each (20 kN at 6.4 MPa).
        "longitudinal_slide": Cylinder(0.063, 0.036),
        "horizontal_slide": Cylinder(0.063, 0.036),
        # two-stage lifting cylinder: the 125/90 mm inner stage governs (100 kN at 8.1 MPa).
        "vertical_lift": Cylinder(0.125, 0.09),
        # one 200/140 mm luffing cylinder; 300 kN m over a 0.42-0.63 m moment arm.
        "luffing": Cylinder(0.20, 0.14),
        # boom translation cylinder 7: 100/70 mm (50 kN at 6.4 MPa).
        "boom_translation": Cylinder(0.10, 0.07),
        # "two telescopic hydraulic cylinders" in the hook-distance boom (Sec. 3.2): 2 x 63/45 mm.
        "hook_telescope": Cylinder(0.063, 0.045, 2),
    }


@dataclass(frozen=True)
class Hydraulics:
    """Hydraulic cylinders of the joints and the luffing cylinder's pins.

    The prismatic joints are driven by cylinders along their axes (cylinder force = joint force);
    the luffing joint by a cylinder between a pin on the turntable's mast and a pin under the
    luffing boom (its force follows from the joint torque by virtual work). The turntable has a
    slewing drive, no cylinder. Pin positions are URDF frames (``luffing_cylinder_base``,
    ``luffing_cylinder_rod_end``); the paper gives no numbers.

    Attributes:
        cylinders: per joint name (every joint but the turntable).
        pressure_rating: rated system pressure (Pa); 25 MPa, usual for mobile hydraulics.
        luffing_base_y, luffing_base_z: base pin on the mast, ahead of (+y) and below (-z) the
            luffing axis, turntable axes (m).
        luffing_rod_end_y, luffing_rod_end_z: rod-end pin along the boom from the luffing axis and
            below the boom axis, luffing-boom axes (m). With the defaults the cylinder is
            1.54-2.24 m long over the -10..60 deg luffing range (0.70 m stroke), moment arm
            0.42-0.63 m.
    """

    cylinders: Mapping[str, Cylinder] = field(default_factory=_default_cylinders)
    pressure_rating: float = 25.0e6
    luffing_base_y: float = 0.2
    luffing_base_z: float = -0.6
    luffing_rod_end_y: float = 1.8
    luffing_rod_end_z: float = -0.2

    def __post_init__(self) -> None:
        unknown = [j for j in self.cylinders if j not in JOINT_TYPES]
        if unknown:
            raise InvalidParameter(f"cylinders for unknown joints {unknown}; joints: {', '.join(JOINT_NAMES)}")
        for joint, cyl in self.cylinders.items():
            cyl.check(joint)
        for name in ("pressure_rating", "luffing_base_y", "luffing_base_z", "luffing_rod_end_y", "luffing_rod_end_z"):
            _check_finite(name, getattr(self, name))
        if self.pressure_rating <= 0:
            raise InvalidParameter(f"pressure_rating = {self.pressure_rating!r} Pa must be > 0")
        if math.hypot(self.luffing_base_y, self.luffing_base_z) < 1e-3:
            raise InvalidParameter("the luffing cylinder's base pin must not sit on the luffing axis")


def _default_limits() -> dict[str, JointLimits]:
    """Plausible limits for the 6.8 m x 2.75 m x 3.0 m machine (see xacro/)."""
    return {
        # 2.5 m of travel on the 6.8 m chassis; zero is the stowed position.
        "longitudinal_slide": JointLimits(-1.0, 1.5, 0.05, 2.0e4),
        # 2.0 m of travel across the 2.75 m chassis (towards the bushing side).
        "horizontal_slide": JointLimits(-0.25, 1.75, 0.05, 2.0e4),
        # two-stage lifting cylinder, 1.2 m stroke; zero is fully lowered.
        "vertical_lift": JointLimits(0.0, 1.2, 0.05, 1.0e5),
        # slewing ring, +-170 deg so that hoses do not wind up.
        "turntable": JointLimits(math.radians(-170.0), math.radians(170.0), 0.05, 5.0e4),
        # luffing cylinder, -10 deg .. +60 deg.
        "luffing": JointLimits(math.radians(-10.0), math.radians(60.0), 0.03, 3.0e5),
        # luffing boom translation cylinder, 2.0 m stroke inside the 2.3 m boom.
        "boom_translation": JointLimits(0.0, 2.0, 0.10, 5.0e4),
        # hook-distance telescope: hook spacing d7 + theta7 from 1.5 m to 2.7 m.
        "hook_telescope": JointLimits(0.0, 1.2, 0.05, 3.0e4),
    }


@dataclass(frozen=True)
class ManipulatorSpec:
    """Everything the xacro template needs: dimensions and joint limits.

    Attributes:
        dimensions: link dimensions (m).
        limits: joint limits keyed by joint name, in chain order.
        supports: balance legs, pads and wheels (m).
        hydraulics: cylinders (m) and the luffing cylinder's pins (m), rated pressure (Pa).
    """

    dimensions: Dimensions = field(default_factory=Dimensions)
    limits: Mapping[str, JointLimits] = field(default_factory=_default_limits)
    supports: Supports = field(default_factory=Supports)
    hydraulics: Hydraulics = field(default_factory=Hydraulics)

    def __post_init__(self) -> None:
        missing = [j for j in JOINT_NAMES if j not in self.limits]
        extra = [j for j in self.limits if j not in JOINT_TYPES]
        if missing or extra:
            raise InvalidParameter(
                f"joint limits must name exactly {list(JOINT_NAMES)}; missing {missing}, unknown {extra}"
            )
        for joint in JOINT_NAMES:
            self.limits[joint].check(joint)

    def with_overrides(self, assignments: Iterable[str]) -> ManipulatorSpec:
        """Return a copy with ``NAME=VALUE`` assignments applied.

        Args:
            assignments: strings such as ``"h5=1.65"`` (a dimension, m),
                ``"boom_translation.upper=2.4"`` (a joint limit, SI units),
                ``"leg_track=2.8"`` (a support dimension, m), ``"luffing.bore=0.22"``
                (a cylinder: bore, rod in m, count) or ``"pressure_rating=2.1e7"`` (Pa).

        Returns:
            The new, validated specification.

        Raises:
            InvalidParameter: malformed assignment, non-number, or a value
                out of range.
            UnknownName: a dimension, joint or limit field that does not exist.
        """
        dims = {f.name: getattr(self.dimensions, f.name) for f in fields(Dimensions)}
        sups = {f.name: getattr(self.supports, f.name) for f in fields(Supports)}
        hyd = {f.name: getattr(self.hydraulics, f.name) for f in fields(Hydraulics) if f.name != "cylinders"}
        limits = {j: dict(vars(self.limits[j])) for j in JOINT_NAMES}
        cyls = {j: dict(vars(c)) for j, c in self.hydraulics.cylinders.items()}
        for text in assignments:
            key, value = parse_assignment(text, quantity_of)
            if "." in key:
                joint, _, attr = key.partition(".")
                if joint not in limits:
                    raise UnknownName(f"unknown joint {joint!r} in {text!r}; joints: {', '.join(JOINT_NAMES)}")
                if attr in LIMIT_FIELDS:
                    limits[joint][attr] = value
                elif attr in CYLINDER_FIELDS:
                    if joint not in cyls:
                        raise UnknownName(f"joint {joint!r} has no hydraulic cylinder (in {text!r})")
                    whole = attr == "count" and value == int(value)
                    cyls[joint][attr] = int(value) if whole else value
                else:
                    raise UnknownName(
                        f"unknown limit {attr!r} in {text!r}; limits: {', '.join(LIMIT_FIELDS)}; "
                        f"cylinders: {', '.join(CYLINDER_FIELDS)}"
                    )
            elif key in dims:
                dims[key] = value
            elif key in sups:
                sups[key] = value
            elif key in hyd:
                hyd[key] = value
            else:
                raise UnknownName(
                    f"unknown name {key!r} in {text!r}; dimensions: {', '.join(dims)}; supports: {', '.join(sups)}; "
                    f"hydraulics: {', '.join(hyd)}; joints: JOINT.lower|upper|velocity|effort|bore|rod|count"
                )
        return replace(
            self,
            dimensions=Dimensions(**dims),
            limits={j: JointLimits(**limits[j]) for j in JOINT_NAMES},
            supports=Supports(**sups),
            hydraulics=Hydraulics(cylinders={j: Cylinder(**c) for j, c in cyls.items()}, **hyd),
        )

    def xacro_args(self) -> dict[str, str]:
        """The xacro argument mapping (``h5``, ``boom_translation_upper``, ``leg_track``, ``luffing_bore``, ...)."""
        args = {f.name: repr(float(getattr(self.dimensions, f.name))) for f in fields(Dimensions)}
        for joint in JOINT_NAMES:
            for attr in LIMIT_FIELDS:
                args[f"{joint}_{attr}"] = repr(float(getattr(self.limits[joint], attr)))
        args.update({f.name: repr(float(getattr(self.supports, f.name))) for f in fields(Supports)})
        for f in fields(Hydraulics):
            if f.name != "cylinders":
                args[f.name] = repr(float(getattr(self.hydraulics, f.name)))
        for joint, cyl in self.hydraulics.cylinders.items():
            args[f"{joint}_bore"] = repr(float(cyl.bore))
            args[f"{joint}_rod"] = repr(float(cyl.rod))
            args[f"{joint}_count"] = str(int(cyl.count))
        return args


def quantity_of(name: str) -> str:
    """The quantity of a ``--set`` name (a :data:`bushing_pin.units.UNITS` key).

    Lengths for the dimensions; length/angle, speed/angular speed, force/torque for the limits of
    prismatic/revolute joints.
    """
    joint, _, attr = name.partition(".")
    if not attr:
        if name == "pressure_rating":
            return "pressure"
        lengths = {f.name for f in fields(Supports)} | {
            f.name for f in fields(Hydraulics) if f.name.startswith("luffing_")
        }
        return "length" if joint in DIMENSION_RANGES or name in lengths else "number"
    if joint in JOINT_TYPES and attr in LIMIT_FIELDS:
        return _QUANTITY[JOINT_TYPES[joint]][attr]
    if attr in ("bore", "rod"):
        return "length"
    return "number"


def parse_assignment(text: str, quantity: Callable[[str], str] | None = None) -> tuple[str, float]:
    """Split ``"NAME=VALUE"`` into the name and a finite float in SI.

    Args:
        text: e.g. ``"h5=1.65"``, ``"h5=1650mm"``, ``"luffing.upper=60deg"``.
        quantity: the quantity of each name (:func:`quantity_of`); ``VALUE`` may carry a unit of it.
            ``None``: a plain number.

    Raises:
        InvalidParameter: no ``=``, empty name, or a value that is not a finite
            number (with an allowed unit).
    """
    from bushing_pin.units import parse_quantity

    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise InvalidParameter(f"expected NAME=VALUE, got {text!r}")
    kind = quantity(key) if quantity is not None else "number"
    try:
        value = parse_quantity(raw.strip(), kind, what=f"value of {key}")
    except InvalidParameter as exc:
        try:
            float(raw)  # inf, nan: a number, but not a finite one
        except ValueError:
            raise exc from None
        raise InvalidParameter(f"{key} = {raw.strip()} is not a finite number") from None
    return key, value


def _check_positive(obj: DataclassInstance) -> None:
    """Every field of a dataclass of lengths must be a finite number > 0."""
    for f in fields(obj):
        value = getattr(obj, f.name)
        _check_finite(f.name, value)
        if value <= 0.0:
            raise InvalidParameter(f"{f.name} = {value!r} m must be > 0")


def _check_finite(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InvalidParameter(f"{name} = {value} is not a finite number")
