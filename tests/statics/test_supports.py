"""Supports read from the model's frames and checked against the specification; the support polygon."""

from __future__ import annotations

import numpy as np
import pytest

from bushing_pin.dimensions import ManipulatorSpec, Supports
from bushing_pin.errors import InvalidParameter
from bushing_pin.model import Manipulator
from bushing_pin.statics import SupportSet


def test_pads_and_wheels_on_the_floor(arm: Manipulator):
    ground = arm.frame_placement(arm.neutral(), "ground").translation[2]
    pads = SupportSet.from_model(arm, "deployed")
    wheels = SupportSet.from_model(arm, "retracted")
    assert len(pads.names) == 4 and all(n.endswith("_pad") for n in pads.names)
    assert len(wheels.names) == 4 and all(n.endswith("_wheel_contact") for n in wheels.names)
    assert pads.ground_z == wheels.ground_z == pytest.approx(ground, abs=1e-12)
    s = Supports()
    assert pads.area == pytest.approx(s.pad_size**2) and wheels.area == pytest.approx(
        s.wheel_width * s.tyre_contact_length
    )


def test_polygon_is_the_counter_clockwise_hull(arm: Manipulator):
    poly = SupportSet.from_model(arm, "deployed").polygon()
    v = poly.vertices
    assert v.shape == (4, 2)
    x, y = v[:, 0], v[:, 1]
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)  # shoelace: > 0 counter-clockwise
    s = Supports()
    assert area == pytest.approx(s.leg_track * s.leg_base, abs=1e-9)
    centre = v.mean(axis=0)
    d = poly.edge_distances(centre)
    np.testing.assert_allclose(sorted(d), sorted([s.leg_track / 2] * 2 + [s.leg_base / 2] * 2), atol=1e-12)
    assert np.all(poly.edge_distances(centre + np.array([10.0, 0.0]))[np.argmax(poly.normals[:, 0])] < 0)


def test_a_urdf_with_other_supports_brings_them_along():
    """The supports come from the URDF's equipment block; supports that disagree with its frames are refused."""
    spec = ManipulatorSpec().with_overrides(["leg_track=2.9", "pad_size=0.3"])
    arm = Manipulator.from_spec(spec)
    pads = SupportSet.from_model(arm, "deployed")
    assert np.ptp(pads.points[:, 0]) == pytest.approx(2.9) and pads.area == pytest.approx(0.3**2)
    with pytest.raises(InvalidParameter, match=r"span 2\.9 m x 6\.56 m .* say 2\.51 m x 6\.56 m"):
        SupportSet.from_model(arm, "deployed", Supports())


def test_a_urdf_without_equipment_is_refused():
    text = Manipulator.from_spec().urdf_xml
    assert text is not None
    start, end = text.index("<bushing_pin:equipment"), text.index("</bushing_pin:equipment>")
    arm = Manipulator.from_xml(text[:start] + text[end + len("</bushing_pin:equipment>") :], "bare.urdf")
    assert arm.equipment is None
    with pytest.raises(InvalidParameter, match=r"bare\.urdf has no <bushing_pin:equipment> block"):
        SupportSet.from_model(arm, "deployed")


def test_bad_state_and_a_model_without_supports():
    from bushing_pin.example_robots import load

    with pytest.raises(InvalidParameter, match="support state must be one of"):
        SupportSet.from_model(Manipulator.from_urdf(), "floating")
    ur5 = Manipulator(load("ur5")[0], "ur5")
    with pytest.raises(
        InvalidParameter, match=r"ur5 has no <bushing_pin:equipment> block .* needed for the support polygon"
    ):
        SupportSet.from_model(ur5, "deployed")
    with pytest.raises(InvalidParameter, match="needs at least three supports"):
        SupportSet.from_model(ur5, "deployed", Supports())
