"""The compiled circle fit and Levenberg-Marquardt step of the cylinder fit against the reference arithmetic.

Tolerances. The circle fit's kernel computes the distances as ``sqrt(du^2 + dv^2)`` (NumPy: ``hypot``) and its least
squares by Householder QR (NumPy: LAPACK's SVD-based ``gelsd``): a few ulps per figure, amplified by the refinement's
Gauss-Newton iterations (stopping at a step of 1e-12 of the radius) and the conditioning of an arc: 1e-9 of the
radius (or of the fitted circle's size, when a nearly flat arc's circle is far larger) leaves a factor 1e2 over the
worst seen (7e-12). Its order statistics are NumPy's exactly (the kernel's
score is ``partition_quantile`` of its own residuals, bit for bit, ties included). The damped step solves a 5x5
system by elimination (NumPy: ``gesv``): 1e-12 relative to the step; the move and the basis are NumPy's operations
on 3-vectors (a norm's sum in another order): 1e-15.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bushing_pin import fastpath
from bushing_pin.order_statistics import partition_quantile
from bushing_pin.scan.cylinder_circle_jit import fit_circle
from bushing_pin.scan.cylinder_init import SCORE_QUANTILE, fit_circle_2d
from bushing_pin.scan.cylinder_lm_jit import basis_rows, damped_step
from bushing_pin.scan.cylinder_model import apply_step, perp_basis


@st.composite
def arcs(draw):
    """Points near a circular arc (noise, gross outliers), optionally quantised (ties in the order statistics)."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = draw(st.integers(5, 400))
    R = draw(st.floats(0.01, 1.0))
    arc = draw(st.floats(0.5, 2 * np.pi))
    phi = rng.uniform(0.0, arc, n)
    centre = rng.normal(size=2) * 0.1
    uv = centre + R * np.column_stack([np.cos(phi), np.sin(phi)])
    uv += rng.normal(size=(n, 2)) * R * draw(st.floats(0.0, 0.05))
    out = rng.random(n) < draw(st.floats(0.0, 0.2))
    uv[out] += rng.normal(size=(int(out.sum()), 2)) * R
    if draw(st.booleans()):
        uv = np.round(uv / (1e-3 * R)) * (1e-3 * R)
    return uv, R


@settings(max_examples=150, deadline=None)
@given(arcs(), st.integers(0, 10))
def test_compiled_circle_fit_is_the_reference_to_rounding(problem, iters):
    uv, R = problem
    c, r, res = fit_circle_2d(uv, iters, np.random.default_rng(20))
    with fastpath.reference():
        c0, r0, res0 = fit_circle_2d(uv, iters, np.random.default_rng(20))
    tol = 1e-9 * max(R, r0, float(np.abs(c0).max()))  # a flat arc's circle (r >> R) is ill-conditioned
    np.testing.assert_allclose(c, c0, rtol=0, atol=tol)
    assert abs(r - r0) <= tol
    np.testing.assert_allclose(res, res0, rtol=0, atol=tol)


@settings(max_examples=100, deadline=None)
@given(arcs())
def test_compiled_scores_are_numpys_order_statistics(problem):
    """The kernel's score is the quantile of its own residuals, bit for bit (ties and all)."""
    uv, _ = problem
    u, v = np.ascontiguousarray(uv[:, 0]), np.ascontiguousarray(uv[:, 1])
    idx = np.random.default_rng(3).integers(0, len(u), size=(24, 3))
    _, _, score, res, done = fit_circle(u, v, idx, 8, SCORE_QUANTILE)
    assert done
    assert score == partition_quantile(np.abs(res), SCORE_QUANTILE)


def test_a_declined_circle_fit_is_the_reference():
    """Non-finite figures go to the reference from the same draws (here it raises, as it did)."""
    uv = np.column_stack([np.cos(np.arange(20.0)), np.sin(np.arange(20.0))])
    uv[3] = [1e300, 0.0]  # finite, but its squares overflow
    u, v = np.ascontiguousarray(uv[:, 0]), np.ascontiguousarray(uv[:, 1])
    with np.errstate(invalid="ignore", over="ignore"):
        assert not fit_circle(u, v, np.zeros((0, 3), dtype=np.int64), 8, SCORE_QUANTILE)[4]
        with pytest.raises(np.linalg.LinAlgError):
            fit_circle_2d(uv, 8, np.random.default_rng(20))
        with fastpath.reference(), pytest.raises(np.linalg.LinAlgError):
            fit_circle_2d(uv, 8, np.random.default_rng(20))


unit = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(
    st.tuples(unit, unit, unit),
    st.lists(st.floats(-1.0, 1.0), min_size=30, max_size=30),
    st.lists(unit, min_size=5, max_size=5),
    st.floats(1e-12, 1e3),
)
def test_compiled_step_is_numpys_solve_and_move(axis, rows, grad, lam):
    d = np.array(axis)
    if np.linalg.norm(d) < 0.1:
        d = np.array([0.2, 0.95, -0.1])
    d /= np.linalg.norm(d)
    J = np.array(rows).reshape(6, 5)
    A, g = J.T @ J + 1e-3 * np.eye(5), np.array(grad)
    p, ref, R = np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.05, 0.1]), 0.07
    e1, e2 = perp_basis(d)
    B = np.array([e1, e2, d])
    np.testing.assert_allclose(basis_rows(d), B, rtol=0, atol=1e-15)
    diag = np.maximum(np.diag(A), 1e-300)
    step0 = -np.linalg.solve(A + lam * np.diag(diag), g)
    p0, d0 = apply_step(p, d, e1, e2, step0, ref)
    p2, B2, R2, step, status = damped_step(A, g, lam, p, B, R, ref)
    assert status == 0
    np.testing.assert_allclose(step, step0, rtol=0, atol=1e-12 * np.abs(step0).max())
    tol = 1e-12 * max(1.0, float(np.abs(step0).max()))
    np.testing.assert_allclose(B2[2], d0, rtol=0, atol=tol)
    np.testing.assert_allclose(B2[:2], np.array(perp_basis(B2[2])), rtol=0, atol=1e-15)
    np.testing.assert_allclose(p2, p0, rtol=0, atol=tol)
    assert abs(R2 - (R + step0[4])) <= tol


def test_compiled_step_says_singular_and_non_finite():
    B = np.eye(3)
    p = np.zeros(3)
    singular = np.ones((5, 5))  # the damping below rounding: NumPy's solve raises LinAlgError
    assert damped_step(singular, np.ones(5), 1e-20, p, B, 1.0, p)[4] == 1
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(singular + 1e-20 * np.diag(np.diag(singular)), np.ones(5))
    A = np.eye(5)
    A[0, 0] = 1e-300
    assert damped_step(A, np.full(5, 1e300), 1e-4, p, B, 1.0, p)[4] == 2
