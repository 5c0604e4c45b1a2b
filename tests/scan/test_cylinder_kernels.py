"""The cylinder fit's shortcuts compute the figures they replace, bit for bit (or to rounding where stated).

Order statistics from one partition against NumPy's ``median`` and ``quantile``; the staged evaluation (cost first,
the Jacobian only for a step taken), the reweighting of rows already evaluated and the one-pass ray figures
against :func:`~bushing_pin.scan.cylinder_model.normal_equations` and the separate kernels.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bushing_pin import fastpath
from bushing_pin.order_statistics import partition_median, partition_quantile
from bushing_pin.scan.cylinder_jit import evaluate, row_sums
from bushing_pin.scan.cylinder_lm import Lm
from bushing_pin.scan.cylinder_model import (
    cylinder_residuals,
    facing,
    normal_equations,
    perp_basis,
    ray_figures,
    staged_normal_equations,
)
from tests.scan.clouds import profiler_cloud

_values = st.lists(
    st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False), min_size=1, max_size=60
)


@settings(max_examples=300, deadline=None)
@given(_values, st.sampled_from([0.0, 0.25, 0.5, 0.75, 1.0, 0.3]))
def test_partition_statistics_are_numpys(values, q):
    """Ties, duplicates, even and odd counts, every interpolation weight: NumPy's value, not just close to it."""
    z = np.array(values)
    assert partition_median(z) == np.median(z)
    assert partition_quantile(z, q) == np.quantile(z, q)
    Z = np.vstack([z, z[::-1] * 0.5, -z])
    np.testing.assert_array_equal(partition_quantile(Z, q), np.quantile(Z, q, axis=1))


def test_partition_statistics_of_non_finite_values_are_numpys():
    z = np.array([1.0, np.nan, 3.0, 2.0])
    assert np.isnan(partition_median(z)) and np.isnan(partition_quantile(z, 0.75))
    for z in (np.array([1.0, np.inf, 3.0, -np.inf, 2.0]), np.array([1.0, np.inf, 3.0, 2.0])):
        with np.errstate(invalid="ignore"):  # inf - inf in NumPy's interpolation
            q, m = np.quantile(z, 0.75), np.median(z)
            assert np.array_equal(partition_quantile(z, 0.75), q, equal_nan=True)
            assert np.array_equal(partition_median(z), m, equal_nan=True)


def _problem(rays: bool, seed: int = 3):
    rng = np.random.default_rng(seed)
    cloud = profiler_cloud(rng, outliers=0.0)
    P = cloud.points
    D = None
    if rays:  # rays from one side, some grazing and some missing the perturbed cylinder
        D = -np.outer(np.ones(len(P)), cloud.direction) + rng.normal(size=P.shape)
        D /= np.linalg.norm(D, axis=1, keepdims=True)
    w = rng.uniform(0.5, 2.0, len(P))
    return P, D, w, cloud.point + 0.001, cloud.direction, cloud.radius * 1.01


def _kept_rows(P, D, w, p, d, R):
    """The compiled pass with the rows kept: ``(cost, A, g, r (n,), J^T (5, n))``."""
    n = len(P)
    r, JT, none = np.empty(n), np.empty((5, n)), np.empty(0)
    B = np.array([*perp_basis(d), d])
    D = np.empty((0, 3)) if D is None else D
    w = none if w is None else w
    cost, A, g = evaluate(P, D, w, p, B, R, True, True, False, r, np.empty(n), JT, none, none)
    return cost, A, g, r, JT


@pytest.mark.parametrize("rays", [False, True], ids=["radial", "range"])
@pytest.mark.parametrize("weighted", [False, True])
def test_kept_and_reweighted_rows_are_the_normal_equations(rays, weighted):
    """The rows a compiled solve keeps, weighted anew, give a fresh evaluation's figures bit for bit."""
    P, D, w, p, d, R = _problem(rays)
    w = w if weighted else None
    cost, A, g, _ = normal_equations(P, D, w, p, d, R)
    c3, A3, g3, r_u, JT_u = _kept_rows(P, D, w, p, d, R)
    assert c3 == cost
    np.testing.assert_array_equal(A3, A)
    np.testing.assert_array_equal(g3, g)
    np.testing.assert_array_equal(r_u, cylinder_residuals(P, D, p, d, R)[0])  # the unweighted rows were kept
    # new weights on the kept rows: what a fresh evaluation with them gives
    w2 = np.random.default_rng(9).uniform(0.1, 3.0, len(P))
    c4, A4, g4 = row_sums(r_u, JT_u, w2)
    c5, A5, g5, _ = normal_equations(P, D, w2, p, d, R)
    assert c4 == c5
    np.testing.assert_array_equal(A4, A5)
    np.testing.assert_array_equal(g4, g5)


def test_solve_from_kept_rows_is_the_fresh_solve():
    """A run that starts from the rows the residuals kept is the run from a fresh evaluation, bit for bit."""
    P, _, w, p, d, R = _problem(False)
    kept = Lm(P, None, None, P.mean(axis=0), 1.0, keep_rows=True)
    np.testing.assert_array_equal(kept.residuals(p, d, R), cylinder_residuals(P, None, p, d, R)[0])
    kept.w = w
    fresh = Lm(P, None, w, P.mean(axis=0), 1.0)
    a, b = kept.run(p, d, R, 20), fresh.run(p, d, R, 20)
    assert a[3:6] == b[3:6]
    for x, y in zip((*a[:3], *a[6]), (*b[:3], *b[6])):
        np.testing.assert_array_equal(x, y)


def test_staged_evaluation_off_the_fast_path_is_the_reference():
    P, D, w, p, d, R = _problem(True)
    with fastpath.reference():
        cost, A, g, _ = normal_equations(P, D, w, p, d, R)
        c2, finish = staged_normal_equations(P, D, w, p, d, R, keep_rows=True)
        c3, A3, g3, _, rows = finish()
    assert c2 == c3 == cost and rows is None
    np.testing.assert_array_equal(A3, A)
    np.testing.assert_array_equal(g3, g)


def test_ray_figures_are_the_separate_kernels():
    """Radial residual and entry cosine bit for bit; the facing from the local basis to rounding (it is a cosine)."""
    P, D, _, p, d, R = _problem(True)
    radial, cos, face = ray_figures(P, D, p, d, R)
    np.testing.assert_array_equal(radial, cylinder_residuals(P, None, p, d, R)[0])
    np.testing.assert_array_equal(cos, cylinder_residuals(P, D, p, d, R)[1])
    ref = facing(P, D, p, d)
    np.testing.assert_allclose(face, ref, rtol=0, atol=1e-14)
    assert (face > 0).sum() > 10 and (face < 0).sum() > 10  # both kinds of rays are compared
    with fastpath.reference():
        r0, c0, f0 = ray_figures(P, D, p, d, R)
    np.testing.assert_array_equal(f0, ref)  # the reference arithmetic runs the separate kernels
    np.testing.assert_allclose(c0, cos, rtol=0, atol=1e-14)
    np.testing.assert_allclose(r0, radial, rtol=0, atol=1e-15 * R)
