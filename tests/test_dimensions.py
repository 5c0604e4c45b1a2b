"""Dimensions, joint limits and ``--set`` parsing."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from bushing_pin.dimensions import JOINT_NAMES, Dimensions, ManipulatorSpec, parse_assignment
from bushing_pin.errors import BushingPinError, InvalidParameter, UnknownName


def test_paper_defaults():
    d = Dimensions()
    assert (d.h1, d.h5, d.d5, d.d6, d.a7, d.d7) == (0.12, 1.6, 0.45, 2.3, 0.7, 1.5)
    assert d.H == pytest.approx(1.72)


def test_overrides_apply():
    spec = ManipulatorSpec().with_overrides(["h5=1.65", "boom_translation.upper=2.4"])
    assert spec.dimensions.h5 == 1.65
    assert spec.limits["boom_translation"].upper == 2.4
    assert spec.limits["boom_translation"].lower == 0.0
    assert spec.xacro_args()["boom_translation_upper"] == "2.4"


@pytest.mark.parametrize(
    ("assignment", "error", "words"),
    [
        ("h5=-1", InvalidParameter, "negative"),
        ("h5=abc", InvalidParameter, "not a number"),
        ("h5=nan", InvalidParameter, "finite"),
        ("h5", InvalidParameter, "NAME=VALUE"),
        ("foo=1", UnknownName, "unknown name 'foo'"),
        ("gripper.upper=1", UnknownName, "unknown joint 'gripper'"),
        ("luffing.stiffness=1", UnknownName, "unknown limit 'stiffness'"),
        ("luffing.lower=2", InvalidParameter, "lower limit 2.0 > upper limit"),
        ("turntable.upper=4", InvalidParameter, "outside [-pi, pi]"),
        ("vertical_lift.velocity=0", InvalidParameter, "must be > 0"),
    ],
)
def test_bad_overrides_name_the_value(assignment, error, words):
    with pytest.raises(error) as info:
        ManipulatorSpec().with_overrides([assignment])
    assert words in str(info.value)
    assert isinstance(info.value, BushingPinError)


@given(st.sampled_from(JOINT_NAMES), st.floats(-0.1, 0.1), st.floats(0.0, 0.5))
def test_any_consistent_limits_accepted(joint, lower, width):
    spec = ManipulatorSpec().with_overrides([f"{joint}.lower={lower!r}", f"{joint}.upper={lower + width!r}"])
    assert spec.limits[joint].lower == lower
    assert spec.limits[joint].upper == pytest.approx(lower + width)


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_parse_assignment_round_trips_floats(x):
    key, value = parse_assignment(f"a7={x!r}")
    assert key == "a7" and value == x and math.isfinite(value)
