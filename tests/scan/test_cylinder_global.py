"""The cylinder fit on random partial-arc profiler clouds (issue 20): right, or refused; never confidently wrong.

The clouds (:mod:`tests.scan.clouds`): profiles of a cylinder seen from one side, normal noise,
outliers half uniform in the padded bounding box and half 5-40 mm spikes. Claims: arcs >= 90 deg
with <= 5 % outliers and <= 1 mm noise are always answered within 4 of the fit's own standard
errors of the truth; over the wider space (arcs from 70 deg) an answer is never outside 5 of them.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bushing_pin import fastpath
from bushing_pin.errors import ConvergenceError, DegenerateInput, Untrustworthy
from bushing_pin.scan.cylinder import fit_cylinder
from bushing_pin.scan.cylinder_init import candidate_starts
from bushing_pin.scan.cylinder_model import cylinder_residuals, normal_equations, residual_and_jacobian
from tests.scan.clouds import errors_in_se, profiler_cloud


def test_the_issues_example_is_right():
    """15 profiles over 2 m, 110 deg, 0.5 mm, 2 % outliers, R = 180 mm: was 584 m, exit 0."""
    for seed in range(5):
        cloud = profiler_cloud(np.random.default_rng(seed))
        fit = fit_cylinder(cloud.points)
        assert max(errors_in_se(fit, cloud)) < 4.0
        assert fit.verdict is not None and fit.verdict.trusted
        assert fit.n_inliers >= (~cloud.outliers).sum() * 0.98


_WELL_POSED = dict(
    seed=st.integers(0, 2**31 - 1),
    radius=st.floats(0.05, 0.5),
    noise=st.floats(1e-4, 1e-3),
    outliers=st.floats(0.0, 0.05),
    profiles=st.integers(3, 30),
    length=st.floats(0.2, 3.0),
    tilt=st.floats(0.0, 30.0),
    per_profile=st.integers(30, 300),
)


def _cloud(seed, arc, radius, noise, outliers, profiles, length, tilt, per_profile):
    return profiler_cloud(
        np.random.default_rng(seed),
        radius=radius,
        arc_deg=arc,
        noise=noise,
        outliers=outliers,
        profiles=profiles,
        length=length,
        tilt_deg=tilt,
        per_profile=per_profile,
    )


@settings(max_examples=30)
@given(arc=st.floats(90.0, 200.0), **_WELL_POSED)
def test_arcs_of_90_degrees_or_more_are_always_right(
    seed, arc, radius, noise, outliers, profiles, length, tilt, per_profile
):
    cloud = _cloud(seed, arc, radius, noise, outliers, profiles, length, tilt, per_profile)
    fit = fit_cylinder(cloud.points)
    assert max(errors_in_se(fit, cloud)) < 4.0


@settings(max_examples=30)
@given(arc=st.floats(70.0, 200.0), **_WELL_POSED)
def test_never_answers_outside_5_standard_errors(
    seed, arc, radius, noise, outliers, profiles, length, tilt, per_profile
):
    cloud = _cloud(seed, arc, radius, noise, outliers, profiles, length, tilt, per_profile)
    try:
        fit = fit_cylinder(cloud.points)
    except (Untrustworthy, DegenerateInput, ConvergenceError):
        assert arc < 90.0  # only narrow arcs may be refused
        return
    assert max(errors_in_se(fit, cloud)) < 5.0


def test_the_scenes_axis_is_a_candidate():
    cloud = profiler_cloud(np.random.default_rng(3))
    starts = candidate_starts(cloud.points, cloud.points.mean(axis=0), float(np.ptp(cloud.points, axis=0).max()))
    assert abs(starts[0][2] @ cloud.direction) > np.cos(np.radians(5.0))  # the best start is on the axis
    fit = fit_cylinder(cloud.points, axis_hint=cloud.direction + np.array([0.05, 0.0, 0.0]))
    assert max(errors_in_se(fit, cloud)) < 4.0


@pytest.mark.parametrize("rays", [False, True])
def test_chunked_products_equal_the_full_ones(rays, monkeypatch):
    """The blocks' sums are the full Jacobian's products (to rounding), whatever the block size."""
    import bushing_pin.scan.cylinder_model as model

    rng = np.random.default_rng(1)
    cloud = profiler_cloud(rng, outliers=0.0)
    P = cloud.points
    D = -np.outer(np.ones(len(P)), cloud.direction) + rng.normal(size=P.shape) if rays else None
    if D is not None:
        D /= np.linalg.norm(D, axis=1, keepdims=True)
    w = rng.uniform(0.5, 2.0, len(P))
    p, d, R = cloud.point + 0.001, cloud.direction, cloud.radius * 1.01
    r, J, _, _ = residual_and_jacobian(P, D, p, d, R)
    monkeypatch.setattr(model, "CHUNK", 257)
    cost, A, g, _ = normal_equations(P, D, w, p, d, R)
    assert cost == pytest.approx(float(r * w @ r), rel=1e-12)
    np.testing.assert_allclose(A, (J * w[:, None]).T @ J, rtol=1e-11, atol=1e-12 * np.abs(A).max())
    np.testing.assert_allclose(g, J.T @ (w * r), rtol=1e-10, atol=1e-12 * np.abs(g).max())
    with fastpath.reference():  # the blocks of the reference kernel: bit for bit
        np.testing.assert_array_equal(cylinder_residuals(P, D, p, d, R)[0], r)
    # the compiled pass (scalar dot products, sqrt(u^2 + v^2) for hypot): to rounding, amplified by the
    # discriminant's sqrt on the rays that nearly graze (residuals up to 1 m along random rays)
    np.testing.assert_allclose(cylinder_residuals(P, D, p, d, R)[0], r, rtol=1e-12, atol=1e-15 * R)
