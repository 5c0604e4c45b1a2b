"""Cylinder fit: exact recovery, equivariance, efficiency against the Cramer-Rao floor, outliers, errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bushing_pin.errors import DegenerateInput, InvalidParameter
from bushing_pin.scan import ProfilerSettings, SweepSettings, add_outliers, cylinder_crlb, fit_cylinder, scan_bushing
from bushing_pin.scene import axis_angle_deg
from tests.scan.conftest import synthetic_cylinder


def _errors(fit, p, d, r):
    y = fit.point - p
    pos = np.linalg.norm(y - (y @ d) * d)
    return np.radians(axis_angle_deg(fit.direction, d)), pos, fit.radius - r


@given(
    st.integers(0, 10_000),
    st.sampled_from([90.0, 120.0, 180.0, 300.0]),
    st.sampled_from([None, 5, 15]),
    st.floats(0.05, 2.0),
)
def test_exact_recovery_on_partial_arcs(seed, arc, rings, radius):
    rng = np.random.default_rng(seed)
    pts, p, d, r, _ = synthetic_cylinder(rng, n=1500, arc_deg=arc, length=3.0 * radius, radius=radius, rings=rings)
    fit = fit_cylinder(pts)
    angle, pos, dr = _errors(fit, p, d, r)
    assert angle < 1e-8 and pos < 1e-8 * radius and abs(dr) < 1e-8 * radius
    assert fit.n_inliers == len(pts)
    assert abs((pts.mean(axis=0) - fit.point) @ fit.direction) < 1e-9  # quoted at the centroid


@given(st.integers(0, 10_000))
def test_rigid_motion_equivariance(seed):
    rng = np.random.default_rng(seed)
    pts, *_ = synthetic_cylinder(rng, n=800, arc_deg=120.0)
    pts = pts + 0.001 * rng.normal(size=pts.shape)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    t = rng.normal(size=3)
    a = fit_cylinder(pts)
    b = fit_cylinder(pts @ q.T + t)
    assert axis_angle_deg(q @ a.direction, b.direction) < 1e-7
    assert np.linalg.norm(q @ a.point + t - b.point) < 1e-8
    assert b.radius == pytest.approx(a.radius, abs=1e-9)


def test_reference_direction_orients_the_axis():
    pts, _, d, _, _ = synthetic_cylinder(np.random.default_rng(3))
    assert fit_cylinder(pts, reference_direction=d).direction @ d > 0
    assert fit_cylinder(pts, reference_direction=-d).direction @ d < 0


def _monte_carlo(true_pts, dirs, sigma, truth, n, rng, use_rays, outliers=0.0):
    p, d, r = truth
    errs, ses = [], []
    for _ in range(n):
        pts = true_pts + sigma * rng.standard_normal(len(true_pts))[:, None] * dirs
        if outliers:
            pts, _ = add_outliers(pts, dirs, outliers, rng)
        fit = fit_cylinder(pts, directions=dirs if use_rays else None)
        errs.append(_errors(fit, p, d, r))
        ses.append((fit.direction_se, fit.point_se, fit.radius_se))
    return np.sqrt(np.mean(np.square(errs), axis=0)), np.mean(ses, axis=0)


@pytest.mark.parametrize("outliers", [0.0, 0.03])
def test_ray_aware_fit_reaches_the_floor(paper_scan, bushing, outliers):
    """40 clouds at sigma 1 mm: RMS errors within [0.7, 1.35] x the Cramer-Rao floor.

    With 40 samples the RMS of a 1- or 2-D error has a relative standard error of
    8-11 %, so the band is about +-3.5 standard errors around 1 (the benchmark uses
    200 clouds for the 1.2x target).
    """
    sigma = 0.001
    T, U = paper_scan.true_points, paper_scan.directions
    floor = cylinder_crlb(T, bushing.point, bushing.direction, bushing.radius, sigma, U)
    rms, se = _monte_carlo(
        T, U, sigma, (bushing.point, bushing.direction, bushing.radius), 40, np.random.default_rng(11), True, outliers
    )
    ratio = rms / np.array([floor.angle, floor.position, floor.radius])
    assert np.all(ratio < 1.35) and np.all(ratio > 0.7), ratio
    assert np.degrees(rms[0]) < 0.01  # the target (the paper's fit was 0.21 deg off)
    # the fit's own standard errors agree with the floor
    np.testing.assert_allclose(se, [floor.angle, floor.position, floor.radius], rtol=0.1)


def test_ray_aware_fit_reaches_the_floor_with_incidence_dependent_noise(arm, bushing, k=1.0):
    """The profiler's range noise sigma / |cos i|^k (k = 1: a diffuse surface), 40 paper scans at 1 mm.

    Weighted with the sensor's exponent the fit stays within [0.7, 1.35] x the floor for that noise
    (the band of the constant-noise test: +-3.5 standard errors of a 40-sample RMS) and its own
    standard errors agree with the floor to 10 %. Weighted as if the noise were constant it is
    clearly worse (measured 1.3-2.1x the floor; weighted 0.93-1.16x): the weights matter. (k = 2: the benchmark.)
    """
    settings = ProfilerSettings.paper(sigma=0.001, incidence_exponent=k)
    scans = [scan_bushing(arm, bushing, settings, SweepSettings(), rng=[31, i]) for i in range(40)]
    T, U = scans[0].true_points, scans[0].directions
    floor = cylinder_crlb(T, bushing.point, bushing.direction, bushing.radius, 0.001, U, incidence_exponent=k)
    fl = np.array([floor.angle, floor.position, floor.radius])
    truth = (bushing.point, bushing.direction, bushing.radius)
    weighted, unweighted, ses = [], [], []
    for s in scans:
        fit = fit_cylinder(s.points, directions=U, incidence_exponent=k)
        weighted.append(_errors(fit, *truth))
        ses.append((fit.direction_se, fit.point_se, fit.radius_se))
        unweighted.append(_errors(fit_cylinder(s.points, directions=U), *truth))
    ratio = np.sqrt(np.mean(np.square(weighted), axis=0)) / fl
    assert np.all(ratio < 1.35) and np.all(ratio > 0.7), ratio
    np.testing.assert_allclose(np.mean(ses, axis=0), fl, rtol=0.1)
    assert np.max(np.sqrt(np.mean(np.square(unweighted), axis=0)) / fl) > 1.5


def test_points_only_fit_is_efficient_for_normal_noise():
    """Noise along the normals: the plain geometric fit is the ML fit; RMS within [0.7, 1.35] x floor."""
    rng = np.random.default_rng(5)
    pts, p, d, r, normals = synthetic_cylinder(rng, n=3000, arc_deg=120.0, rings=15, radius=0.2157)
    sigma = 0.001
    floor = cylinder_crlb(pts, p, d, r, sigma)
    rms, _ = _monte_carlo(pts, normals, sigma, (p, d, r), 40, rng, False)
    ratio = rms / np.array([floor.angle, floor.position, floor.radius])
    assert np.all(ratio < 1.35) and np.all(ratio > 0.7), ratio


def test_radial_residual_is_unbiased_on_a_90_degree_arc():
    """rho - R (not rho^2 - R^2): the mean radius error over 60 clouds is within 3 standard errors of 0."""
    rng = np.random.default_rng(8)
    pts, _, _, r, normals = synthetic_cylinder(rng, n=2000, arc_deg=90.0, radius=0.2)
    sigma = 0.002
    dr = [fit_cylinder(pts + sigma * rng.standard_normal(len(pts))[:, None] * normals).radius - r for _ in range(60)]
    assert abs(np.mean(dr)) < 3 * np.std(dr) / np.sqrt(len(dr))


def test_outliers_are_rejected(paper_scan, bushing):
    rng = np.random.default_rng(2)
    T, U = paper_scan.true_points, paper_scan.directions
    pts = T + 0.0002 * rng.standard_normal(len(T))[:, None] * U
    dirty, mask = add_outliers(pts, U, 0.03, rng)
    fit = fit_cylinder(dirty, directions=U)
    clean = fit_cylinder(pts[~mask], directions=U[~mask], robust=False)
    assert not np.any(fit.inliers & mask)
    assert fit.n_inliers >= 0.99 * (~mask).sum()
    # trimming the Gaussian tails (3.5 sigma) moves the estimate by a small fraction of its standard error
    assert np.radians(axis_angle_deg(fit.direction, clean.direction)) < 0.2 * clean.direction_se
    assert abs(fit.radius - clean.radius) < 0.2 * clean.radius_se
    plain = fit_cylinder(dirty, directions=U, robust=False)
    assert abs(plain.radius - bushing.radius) > 10 * abs(fit.radius - bushing.radius)
    # worse, but honest: its standard errors grow with the outliers, so its checks pass
    assert fit.verdict.trusted and plain.verdict.trusted
    assert abs(plain.radius - bushing.radius) < 4 * plain.radius_se


def test_gross_outliers_in_a_bounding_box():
    rng = np.random.default_rng(4)
    pts, p, d, r, _ = synthetic_cylinder(rng, n=3000, arc_deg=120.0, rings=15)
    pts += 0.0005 * rng.normal(size=pts.shape)
    lo, hi = pts.min(axis=0) - 0.1, pts.max(axis=0) + 0.1
    junk = rng.uniform(lo, hi, size=(300, 3))
    fit = fit_cylinder(np.vstack([pts, junk]))
    angle, pos, dr = _errors(fit, p, d, r)
    assert np.degrees(angle) < 0.05 and pos < 5e-4 and abs(dr) < 5e-4


@pytest.mark.parametrize(
    "points, error, match",
    [
        (np.zeros((5, 3)), DegenerateInput, "at least"),
        (np.column_stack([np.linspace(0, 1, 50), np.zeros(50), np.zeros(50)]), DegenerateInput, "line"),
        (np.random.default_rng(0).random((200, 3)) * [1, 1, 0], DegenerateInput, "plane"),
        (np.full((20, 3), np.nan), InvalidParameter, "finite"),
        (np.zeros((20, 2)), InvalidParameter, "shape"),
    ],
)
def test_degenerate_input(points, error, match):
    with pytest.raises(error, match=match):
        fit_cylinder(points)


def test_bad_options():
    pts, *_ = synthetic_cylinder(np.random.default_rng(0), n=100)
    with pytest.raises(InvalidParameter, match="trim"):
        fit_cylinder(pts, trim=1.0)
    with pytest.raises(InvalidParameter, match="directions"):
        fit_cylinder(pts, directions=np.ones((3, 3)))


def test_to_dict_is_json_ready(paper_scan):
    import json

    fit = fit_cylinder(paper_scan.points, directions=paper_scan.directions)
    data = json.loads(json.dumps(fit.to_dict()))
    assert data["n_points"] == 9540 and len(data["covariance"]) == 5
