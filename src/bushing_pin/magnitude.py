"""Magnitude checks of what a reader read: a length 1000x what the robot or the scene can hold is a unit slip.

:func:`suspect_unit` compares a length read from a file (m, after the file's stated unit) with the
length it should be near (the scene's bushing radius, the robot's motion) and names the unit in
which the file would match it. The readers refuse with one line naming that unit
(:func:`unit_check`), instead of answering in the wrong unit (a 215 m bushing, a 3279 mm RMS).
"""

from __future__ import annotations

import math

from bushing_pin.verdict import Check, document

#: Length units a file may be written in, and their size (m).
LENGTH_UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
#: A length within this factor of the expected one is plausible in its own unit.
PLAUSIBLE = 10.0
#: Another unit is suspected when it brings the length within this factor of the expected one.
MATCH = 3.0

document(
    [
        (
            "every reader (cloud, campaign, held-out file)",
            "unit magnitude",
            f"another unit ({', '.join(LENGTH_UNITS)}) must not bring the length within {MATCH:g}x of "
            f"the expected one when it is more than {PLAUSIBLE:g}x off",
            "a file in mm read as metres (a 215 m bushing, a 3279 mm RMS)",
        )
    ]
)


def suspect_unit(measured: float, expected: float, given: str = "m") -> str | None:
    """The unit the file is more likely in, or ``None`` when ``measured`` is plausible.

    Args:
        measured: the length as read (m, converted with the ``given`` unit).
        expected: the length it should be near (m).
        given: the unit the file was read in (a key of :data:`LENGTH_UNITS`).
    """
    if not (math.isfinite(measured) and measured > 0 and expected > 0):
        return None
    ratio = measured / expected
    if 1.0 / PLAUSIBLE <= ratio <= PLAUSIBLE:
        return None
    raw = measured / LENGTH_UNITS[given]
    best = None
    for unit, size in LENGTH_UNITS.items():
        if unit == given:
            continue
        off = abs(math.log(raw * size / expected))
        if off <= math.log(MATCH) and (best is None or off < best[0]):
            best = (off, unit)
    return None if best is None else best[1]


def unit_check(what: str, measured: float, expected: float, expected_what: str, given: str, option: str) -> Check:
    """A :class:`~bushing_pin.verdict.Check` that fails when another unit explains ``measured``."""
    unit = suspect_unit(measured, expected, given)
    ratio = measured / expected if expected > 0 else math.inf
    why = (
        f"{what} {measured:.4g} m is {ratio:.3g}x {expected_what} ({expected:.4g} m): "
        f"the file looks like it is in {unit}; give {option} {unit}"
        if unit
        else "plausible in its unit"
    )
    return Check("unit magnitude", ratio, (1.0 / PLAUSIBLE, PLAUSIBLE), unit is None, why)
