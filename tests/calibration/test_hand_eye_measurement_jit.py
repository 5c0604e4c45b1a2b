"""The compiled simulated scan and scan summary (:mod:`bushing_pin.calibration.hand_eye.measurement_jit`).

:func:`fan_returns` against the reference arithmetic (:meth:`SphereArtefact.intersect` in the world, ray by
ray): the same returns, the ranges to rounding. Moving the centre into the scanner frame instead of the rays
into the world changes the range's rounding by a few ``eps D`` (``D`` the distance, the terms of ``b``), amplified
near tangency by ``D / (r cos)`` (the discriminant's terms are ``~D^2``); a ray within that of tangency or of the
window's edges may be kept by one and not the other, so those are left out of the comparison.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from hypothesis import given, settings
from hypothesis import strategies as st

from bushing_pin.calibration.hand_eye import measurement_jit
from bushing_pin.calibration.hand_eye.artefact import SphereArtefact

EPS = np.finfo(float).eps
TOL = 64.0


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    radius=st.floats(0.02, 0.15),
    ratio=st.floats(1.5, 20.0),
    n_rays=st.integers(1, 80),
    fov=st.floats(0.05, 1.5),
    window=st.floats(0.0, 1.0),
    dropout=st.booleans(),
)
def test_fan_returns_match_the_world_intersection(seed, radius, ratio, n_rays, fov, window, dropout) -> None:
    """The returns of a fan from random placements: the reference's, ranges and noise to rounding."""
    rng = np.random.default_rng(seed)
    D = ratio * radius
    centre = rng.normal(size=3)
    P = int(rng.integers(1, 6))
    R = np.array([pin.exp3(rng.normal(size=3) * 2.0) for _ in range(P)])
    aim = np.array([0.0, 0.0, 1.0]) + rng.normal(size=(P, 3)) * 0.3 * radius / D  # the sphere ahead, off-centre
    aim /= np.linalg.norm(aim, axis=1, keepdims=True)
    p = centre - np.einsum("kij,kj->ki", R, aim * D)
    phi = np.linspace(-0.5 * fov, 0.5 * fov, n_rays) * min(1.0, 2.0 * radius / D)
    rays = np.column_stack([np.sin(phi), np.zeros_like(phi), np.cos(phi)])
    lo, hi = D - radius * (1.0 - 0.3 * window), D - 0.3 * radius * window  # a window that cuts hits off
    z = rng.normal(size=P * n_rays)
    kept = rng.random(P * n_rays) >= 0.3 if dropout else np.zeros(0, dtype=bool)
    sigma = 5e-4
    profile, ray, exact, measured = measurement_jit.fan_returns(R, p, rays, centre, radius, lo, hi, z, sigma, kept)
    sphere = SphereArtefact(centre, radius)
    t, cos, near = [], [], []
    slack = TOL * EPS * D * (1.0 + D / radius)  # the range's rounding, away from tangency (m)
    for k in range(P):
        dirs = rays @ R[k].T
        tk, _ = sphere.intersect(np.broadcast_to(p[k], (n_rays, 3)), dirs)
        m = p[k] - centre
        b = dirs @ m
        ck = np.sqrt(np.maximum(b * b - (m @ m - radius**2), 0.0)) / radius  # |cos| of the incidence
        near.append((ck * radius <= np.sqrt(TOL * EPS) * D) | (np.abs(tk - lo) <= slack) | (np.abs(tk - hi) <= slack))
        t.append(tk)
        cos.append(ck)
    t, cos, near = np.concatenate(t), np.concatenate(cos), np.concatenate(near)
    keep = np.isfinite(t) & (t >= lo) & (t <= hi)
    if dropout:
        keep &= kept
    idx = profile * n_rays + ray
    assert np.all(idx[1:] > idx[:-1])  # profile by profile, ray by ray
    got = np.zeros(P * n_rays, dtype=bool)
    got[idx] = True
    assert np.array_equal(got[~near], keep[~near])
    both = keep[idx]
    bound = TOL * EPS * (D + D**2 / (radius * np.maximum(cos[idx], 1e-300)))
    assert np.all((np.abs(exact - t[idx]) <= bound)[both])
    np.testing.assert_array_equal(measured, exact + z[idx] * sigma)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(0, 40),
    bad=st.sampled_from(["none", "range", "nan_ray", "zero_ray", "scaled"]),
)
def test_scan_summary_matches_numpy(seed, n, bad) -> None:
    """Profile bounds, finiteness, the shortest ray and unit length: numpy's figures."""
    rng = np.random.default_rng(seed)
    profile = rng.integers(0, 9, size=n)
    phi = rng.uniform(-1.0, 1.0, size=n)
    rays = np.column_stack([np.sin(phi), np.zeros_like(phi), np.cos(phi)])
    ranges = rng.uniform(0.1, 2.0, size=n)
    if n and bad == "range":
        ranges[rng.integers(n)] = -0.5 if rng.random() < 0.5 else np.inf
    elif n and bad == "nan_ray":
        rays[rng.integers(n), rng.integers(3)] = np.nan
    elif n and bad == "zero_ray":
        rays[rng.integers(n)] = 0.0
    elif bad == "scaled":
        rays = rays * rng.uniform(0.5, 2.0, size=(n, 1))
    lo, hi, finite, shortest, length, unit = measurement_jit.scan_summary(profile, rays, ranges)
    if n:
        assert (lo, hi) == (profile.min(), profile.max())
    ok = bool(np.all(np.isfinite(ranges)) and np.all(ranges > 0) and np.all(np.isfinite(rays)))
    assert finite == ok
    if not ok:
        return
    norms = np.sqrt(np.einsum("ij,ij->i", rays, rays))
    assert unit == bool(np.all(norms == 1.0))
    if n:
        assert shortest == int(np.argmin(norms)) and length == norms.min()
