"""The compiled pass of the cylinder fit (:mod:`bushing_pin.scan.cylinder_jit`) against the reference arithmetic.

Tolerance: the kernel reorders a few dozen floating-point operations per point (scalar dot products for the
basis products, ``root / R`` for ``|n . u|`` at a hit, sequential sums for the normal equations): each figure
agrees to a few ulps of its terms, 1e-12 relative to the largest leaves a factor 1e3 (rays here meet the surface
at least 30 deg off grazing, or miss by a margin: no discriminant near zero amplifies the rounding).
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from bushing_pin import fastpath
from bushing_pin.scan.cylinder_model import (
    cylinder_residuals,
    normal_equations,
    perp_basis,
    ray_figures,
    residual_and_jacobian,
)
from tests.scan.test_cylinder_kernels import _kept_rows

RTOL = 1e-12
unit = st.floats(-1.0, 1.0, allow_nan=False)


def _close(actual, desired, floor=0.0):
    """Equal to ``RTOL`` of the largest ``|desired|`` or of ``floor``, the scale of the terms (a sum near zero)."""
    scale = max(float(np.abs(desired).max(initial=0.0)), floor, 1e-300)
    np.testing.assert_allclose(actual, desired, rtol=0, atol=RTOL * scale)


@st.composite
def problems(draw):
    """A cylinder, points near it and rays that hit it (>= 30 deg off grazing) or miss it by a margin."""
    n = draw(st.integers(1, 60))
    axis = np.array(draw(st.tuples(unit, unit, unit)))
    if np.linalg.norm(axis) < 0.1:
        axis = np.array([0.3, -0.2, 0.9])
    d = axis / np.linalg.norm(axis)
    p = np.array(draw(st.tuples(unit, unit, unit)))
    R = draw(st.floats(0.02, 1.0))
    e1, e2 = perp_basis(d)
    phi = draw(arrays(np.float64, n, elements=st.floats(-np.pi, np.pi)))
    s = draw(arrays(np.float64, n, elements=unit))
    gap = draw(arrays(np.float64, n, elements=st.floats(-0.01, 0.01)))  # radial offsets (of R)
    tilt = draw(arrays(np.float64, n, elements=st.floats(-1.0, 1.0)))  # rad, from the inward normal
    lift = draw(arrays(np.float64, n, elements=st.floats(-0.5, 0.5)))  # the rays' axial components
    miss = draw(arrays(np.bool_, n))
    normal = np.outer(np.cos(phi), e1) + np.outer(np.sin(phi), e2)
    tangent = np.outer(-np.sin(phi), e1) + np.outer(np.cos(phi), e2)
    radius = np.where(miss, 1.5, 1.0 + gap) * R  # a miss: a point well outside, its ray along the tangent
    P = p + np.outer(s, d) + radius[:, None] * normal
    inward = -np.cos(tilt)[:, None] * normal + np.sin(tilt)[:, None] * tangent
    D = np.where(miss[:, None], tangent, inward) + lift[:, None] * d
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    w = draw(arrays(np.float64, n, elements=st.floats(0.1, 10.0)))
    # the current estimate a little off the truth, as in an iteration
    shift = np.array(draw(st.tuples(unit, unit, unit))) * 1e-3 * R
    return P, D, w, p + shift, d, R * (1.0 + draw(st.floats(-1e-3, 1e-3)))


@settings(max_examples=200, deadline=None)
@given(problems(), st.booleans(), st.booleans())
def test_compiled_pass_is_the_reference_to_rounding(problem, rays, weighted):
    P, D, w, p, d, R = problem
    D = D if rays else None
    w = w if weighted else None
    with fastpath.reference():
        r0, J0, cos0, _ = residual_and_jacobian(P, D, p, d, R)
        cost0, A0, g0, _ = normal_equations(P, D, w, p, d, R)
    cost, A, g, r, JT = _kept_rows(P, D, w, p, d, R)
    length = max(R, float(np.abs(P - p).max()))  # the coordinates' scale: a residual's rounding
    weight = float(np.sum(w)) if w is not None else float(len(P))
    jmax = float(np.abs(J0).max())
    _close(r, r0, length)
    _close(JT, J0.T, 1.0)
    _close(np.sqrt([cost]), np.sqrt([cost0]), length * np.sqrt(weight))
    _close(A, A0, weight * jmax * jmax)
    _close(g, g0, weight * jmax * length)
    np.testing.assert_array_equal(A, A.T)
    res, cos = cylinder_residuals(P, D, p, d, R)
    np.testing.assert_array_equal(res, r)  # the rows and the residuals: one arithmetic
    _close(cos, cos0, 1.0)
    assert normal_equations(P, D, w, p, d, R)[0] == cost


@settings(max_examples=100, deadline=None)
@given(problems())
def test_compiled_ray_figures_are_the_reference_to_rounding(problem):
    P, D, _, p, d, R = problem
    radial, cos, face = ray_figures(P, D, p, d, R)
    with fastpath.reference():
        radial0, cos0, face0 = ray_figures(P, D, p, d, R)
    length = max(R, float(np.abs(P - p).max()))
    _close(radial, radial0, length)
    _close(cos, cos0, 1.0)
    np.testing.assert_allclose(face, face0, rtol=0, atol=RTOL)  # a cosine
