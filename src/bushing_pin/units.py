"""Quantities with units from the command line: ``0.2mm``, ``1 cm``, ``34deg``, ``20mm/s``, ``25 kN``.

Every value is returned in SI (m, rad, m/s, rad/s, N, N m, kg); a bare number is already SI. Unit
names are case-insensitive and may be separated from the number by spaces (``"0.2 MM"``); ``N m``,
``Nm`` and ``N*m`` are the same unit. Non-finite values (``inf``, ``nan``) are refused.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np

from bushing_pin.errors import InvalidParameter

if TYPE_CHECKING:
    from bushing_pin.model import Manipulator

_DEG = math.pi / 180.0
#: SI factor of every accepted unit (lower case, no spaces), per quantity; ``""`` is the bare number.
UNITS: dict[str, dict[str, float]] = {
    "length": {"": 1.0, "m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6},
    "angle": {"": 1.0, "rad": 1.0, "mrad": 1e-3, "deg": _DEG, "°": _DEG},
    "speed": {"": 1.0, "m/s": 1.0, "cm/s": 1e-2, "mm/s": 1e-3, "m/min": 1 / 60, "mm/min": 1e-3 / 60},
    "angular_speed": {"": 1.0, "rad/s": 1.0, "mrad/s": 1e-3, "deg/s": _DEG, "°/s": _DEG, "rpm": 2 * math.pi / 60},
    "force": {"": 1.0, "n": 1.0, "kn": 1e3},
    "torque": {"": 1.0, "nm": 1.0, "knm": 1e3},
    "mass": {"": 1.0, "kg": 1.0, "t": 1e3},
    "pressure": {"": 1.0, "pa": 1.0, "kpa": 1e3, "mpa": 1e6, "bar": 1e5},
    "time": {"": 1.0, "s": 1.0, "ms": 1e-3, "min": 60.0},
    "number": {"": 1.0},
}
#: The SI unit a bare number of each quantity is read in (for messages).
SI = {
    "length": "m",
    "angle": "rad",
    "speed": "m/s",
    "angular_speed": "rad/s",
    "force": "N",
    "torque": "N m",
    "mass": "kg",
    "pressure": "Pa",
    "time": "s",
    "number": "",
}
_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([a-zA-Zµ°/*·. ]*?)\s*$")


def _unit_key(unit: str) -> str:
    return re.sub(r"[\s*·.]", "", unit).lower()


def parse_quantity(text: str, quantity: str, what: str | None = None) -> float:
    """A finite value in SI from ``text`` with an optional unit of ``quantity``.

    Args:
        text: e.g. ``"0.2mm"``, ``"-1.5 deg"``, ``"2e-4"``.
        quantity: a key of :data:`UNITS` (``"length"``, ``"angle"``, ``"speed"``, ...).
        what: the name of the value, for messages (default: the quantity).

    Raises:
        InvalidParameter: not a number, a unit of another quantity, or not finite.
    """
    units = UNITS[quantity]
    name = what or quantity.replace("_", " ")
    m = _NUMBER.match(str(text))
    if not m and re.fullmatch(r"\s*[-+]?(nan|inf|infinity)\s*", str(text), re.I):
        raise InvalidParameter(f"{name} {str(text)!r} is not finite (NaN or infinity)")
    if not m or _unit_key(m.group(2)) not in units:
        allowed = ", ".join(u for u in units if u)
        hint = f" with an optional unit ({allowed}; bare numbers are {SI[quantity]})" if allowed else ""
        raise InvalidParameter(f"{name} {str(text)!r} is not a number{hint}")
    value = float(m.group(1)) * units[_unit_key(m.group(2))]
    if not math.isfinite(value):
        raise InvalidParameter(f"{name} {str(text)!r} is not finite")
    return value


def parse_length(text: str) -> float:
    """A length in metres from ``"0.2mm"``, ``"1 cm"``, ``"0.0002"`` (bare numbers are metres)."""
    return parse_quantity(text, "length")


def parse_angle(text: str) -> float:
    """An angle in radians from ``"0.5deg"``, ``"2 mrad"``, ``"0.01"`` (bare numbers are radians)."""
    return parse_quantity(text, "angle")


def parse_speed(text: str) -> float:
    """A linear speed in m/s from ``"20mm/s"``, ``"0.02 m/s"``, ``"0.02"`` (bare numbers are m/s)."""
    return parse_quantity(text, "speed")


def parse_grade(text: str) -> float:
    """A floor tilt as a grade (-) from ``"1%"``, ``"0.01"`` or an angle ``"0.5deg"`` (its tangent), in [0, 1).

    Raises:
        InvalidParameter: neither a grade nor an angle, or outside [0, 100 %).
    """
    t = text.strip()
    try:
        if t.endswith("%"):
            grade = float(t[:-1]) / 100.0
        elif t[-1:].isalpha() or t.endswith("°"):
            grade = math.tan(parse_angle(t))
        else:
            grade = float(t)
    except (ValueError, InvalidParameter):
        raise InvalidParameter(f"{text!r} is not a grade (1%, 0.01) or an angle (0.5deg)") from None
    if not math.isfinite(grade) or not 0.0 <= grade < 1.0:
        raise InvalidParameter(f"tilt {text!r} must be a grade in [0, 100 %)")
    return grade


def joint_quantity(kind: str) -> str:
    """``"length"`` for a prismatic joint's position, ``"angle"`` for a revolute one."""
    return "angle" if kind == "revolute" else "length"


def parse_joint_value(text: str, kind: str, what: str | None = None) -> float:
    """A joint position: metres for ``kind == "prismatic"``, radians for ``"revolute"`` (units accepted)."""
    return parse_quantity(text, joint_quantity(kind), what)


def parse_joint_values(arm: Manipulator, texts: Iterable[str], option: str) -> np.ndarray:
    """One value per joint from the command line, in the joint's unit (``0.5``, ``500mm``, ``30deg``).

    Args:
        arm: the manipulator (joint names and kinds, in chain order).
        texts: one text per joint.
        option: the option or argument named in error messages.

    Returns:
        The joint values, shape ``(nq,)`` (m, rad).

    Raises:
        InvalidParameter: a wrong count (naming the joints) or a value with a unit of the other kind.
    """
    texts = list(texts)
    n = len(arm.joints)
    if len(texts) != n:
        raise InvalidParameter(
            f"{option} needs one value per joint, {n} (shape ({n},)): {', '.join(arm.joint_names)}; got {len(texts)}"
        )
    return np.array(
        [parse_joint_value(t, j.kind, f"{option} {j.name}") for t, j in zip(texts, arm.joints)], dtype=float
    )
