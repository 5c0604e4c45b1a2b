"""Beam tip compliance: against the unit-load integral and a chain of short rigid-propagated elements."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bushing_pin.errors import InvalidParameter
from bushing_pin.load.beam import STEEL45_E, STEEL45_G, Section, tip_compliance, tip_compliance_basis
from bushing_pin.poe import hat

sections = st.builds(Section.box, st.floats(0.1, 0.6), st.floats(0.1, 0.6), st.floats(0.004, 0.04))


@given(st.floats(0.0, 5.0), sections)
def test_symmetric_positive_definite(length, section):
    C = tip_compliance(length, section.flexibilities())
    np.testing.assert_allclose(C, C.T, rtol=0, atol=1e-20)
    if length > 0:
        assert np.linalg.eigvalsh(C / np.abs(C).max()).min() > 0


def test_against_a_chain_of_short_elements():
    """Sum of n short elements (only l/EI, l/EA, l/GJ, l/GA each), propagated rigidly to the tip.

    Checks the l^3/3 and l^2/2 terms and their signs independently of the closed forms.
    """
    sec = Section.box(0.3, 0.25, 0.008)
    f = sec.flexibilities()
    length, n = 2.0, 800
    dx = length / n
    C_chain = np.zeros((6, 6))
    for i in range(n):
        x = (i + 0.5) * dx
        c = np.diag([f[0], f[4], f[5], f[1], f[3], f[2]]) * dx  # [d_a, d_u, d_w, phi_a, phi_u, phi_w]
        G = np.eye(6)
        G[:3, 3:] = -hat(np.array([length - x, 0.0, 0.0]))  # twist at element -> twist at the beam tip
        C_chain += G @ c @ G.T
    np.testing.assert_allclose(C_chain, tip_compliance(length, f), rtol=1e-5, atol=1e-18)


def test_unit_load_integral():
    """Cantilever textbook values: d = F l^3 / 3EI, phi = F l^2 / 2EI, under a tip force."""
    sec = Section.tube(0.13, 0.02)
    length = 1.7
    C = tip_compliance(length, sec.flexibilities())
    EI = STEEL45_E * sec.i_w
    assert C[1, 1] == pytest.approx(length**3 / (3 * EI) + length / (STEEL45_G * sec.shear_area_u))
    assert C[5, 1] == pytest.approx(length**2 / (2 * EI))
    assert C[0, 0] == pytest.approx(length / (STEEL45_E * sec.area))


def test_sections_closed_form():
    box = Section.box(0.4, 0.4, 0.01)
    assert box.area == pytest.approx(0.4**2 - 0.38**2)
    assert box.i_u == pytest.approx((0.4**4 - 0.38**4) / 12)
    tube = Section.tube(0.1, 0.01)
    assert tube.i_u == pytest.approx(math.pi * (0.1**4 - 0.09**4) / 4)
    assert tube.j_t == pytest.approx(2 * tube.i_u)


@pytest.mark.parametrize("args", [(0.1, 0.1, 0.06), (-0.1, 0.2, 0.01), (0.2, 0.2, 0.0)])
def test_bad_box(args):
    with pytest.raises(InvalidParameter):
        Section.box(*args)


def test_bad_length_and_flex():
    with pytest.raises(InvalidParameter):
        tip_compliance_basis(-1.0)
    with pytest.raises(InvalidParameter):
        tip_compliance(1.0, np.ones(5))
