"""The compiled sphere kernels (:mod:`bushing_pin.calibration.hand_eye.kernel_jit`) against the reference arithmetic.

Random scanner placements looking at a sphere from ``D = ratio * r`` away, fans through and around it, the
returns in profile order or shuffled, some profiles without returns. The reference
(:class:`~bushing_pin.calibration.hand_eye.measurement.RangeModel` inside :func:`bushing_pin.fastpath.reference`)
computes the same quantities in another order, so they differ by rounding, amplified near grazing: the
discriminant ``b^2 - |m|^2 + r^2`` of terms ``~D^2`` is ``(r cos)^2``, so an error of a few ``eps D^2`` in it
moves the range by ``eps D^2 / (r |cos|)``, the incidence by that over ``r`` and a Jacobian row (``~1 / cos``)
by ``eps (D / r)^2 / cos^2`` relative. The tolerances below are those bounds with a factor 64 (``TOL``);
returns within 0.1 of tangency (and misses, whose rows have an arbitrary sign in both) are left out.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from hypothesis import given, settings
from hypothesis import strategies as st

from bushing_pin import fastpath
from bushing_pin.calibration.hand_eye.artefact import ArtefactPrior, SphereArtefact
from bushing_pin.calibration.hand_eye.measurement import RangeModel

EPS = np.finfo(float).eps
TOL = 64.0


def _scene(seed: int, radius: float, ratio: float, spread: float, shuffled: bool):
    """``(RangeModel, D)``: random profiles of a sphere of ``radius`` seen from ``ratio * radius`` (m)."""
    rng = np.random.default_rng(seed)
    D = ratio * radius
    centre = rng.normal(size=3)
    n_profiles = int(rng.integers(1, 7))
    R = np.array([pin.exp3(rng.normal(size=3) * 2.0) for _ in range(n_profiles)])
    cs = rng.normal(size=(n_profiles, 3))
    cs *= D / np.linalg.norm(cs, axis=1, keepdims=True)  # the centre in each scanner frame
    p = centre - np.einsum("kij,kj->ki", R, cs)
    counts = rng.integers(0, 40, size=n_profiles)
    counts[0] = max(counts[0], 5)
    profile = np.repeat(np.arange(n_profiles), counts)
    rays = cs[profile] / D + rng.normal(size=(len(profile), 3)) * spread / ratio  # through the sphere, a few past
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    if shuffled:
        order = rng.permutation(len(profile))
        rays, profile = rays[order], profile[order]
    prior = ArtefactPrior(SphereArtefact(centre, radius), np.eye(3) * 1e-8)
    return RangeModel(R, p, rays, prior, profile), D, rng


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    radius=st.floats(0.02, 0.15),
    ratio=st.floats(1.5, 20.0),
    spread=st.floats(0.0, 1.2),
    shuffled=st.booleans(),
    step=st.floats(0.0, 5e-3),
)
def test_sphere_kernels_match_reference(seed, radius, ratio, spread, shuffled, step) -> None:
    """Ranges, incidences, Jacobian rows and per-profile normal equations: the reference's to rounding."""
    model, D, rng = _scene(seed, radius, ratio, spread, shuffled)
    x = np.concatenate([rng.normal(size=6) * step, rng.normal(size=3) * step * 0.1])
    assert model.kernel is not None
    t1, cos1, J1 = model.ranges(x), model.cosines(x), model.jacobian(x)
    with fastpath.reference():
        t0, cos0, J0 = model.ranges(x), model.cosines(x), model.jacobian(x)
    seen = cos0 >= 0.1  # hits away from tangency
    c = np.maximum(cos0, 0.1)
    assert np.all(np.abs(t1 - t0)[seen] <= TOL * EPS * (D + D**2 / (radius * c))[seen])
    assert np.all(np.abs(cos1 - cos0)[seen] <= TOL * EPS * (1.0 + (D / radius) ** 2 / c)[seen])
    rel = TOL * EPS * (1.0 + (D / radius) ** 2 / c**2)  # per row, relative to the row's size
    size = np.abs(J0).max(axis=1)
    assert np.all((np.abs(J1 - J0).max(axis=1) <= rel * size)[seen])

    if seen.sum() == 0:
        return
    sub = model.subset(seen)
    f = rng.normal(size=int(seen.sum()))
    profiles, H, g = sub.normal(x, f)
    with fastpath.reference():
        J = sub.jacobian(x)
    assert np.array_equal(profiles, np.unique(sub.profile))
    rel_s, size_s = rel[seen], size[seen]
    for i, k in enumerate(profiles):
        rows = sub.profile == k
        Jk, fk, rk, sk = J[rows], f[rows], rel_s[rows], size_s[rows]
        np.testing.assert_array_equal(H[i], H[i].T)
        # the rows' errors (rk sk each) through the products, and the sums' rounding in another order
        n = int(rows.sum())
        bound = 2.0 * np.sum(rk * sk**2) + TOL * EPS * n * np.sum(sk**2)
        assert np.all(np.abs(H[i] - Jk.T @ Jk) <= bound)
        bound = np.sum(rk * sk * np.abs(fk)) + TOL * EPS * n * np.sum(sk * np.abs(fk))
        assert np.all(np.abs(g[i] - Jk.T @ fk) <= bound)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), radius=st.floats(0.02, 0.15), ratio=st.floats(1.5, 20.0))
def test_planar_fan_sums_are_the_general_ones(seed, radius, ratio) -> None:
    """A fan in the scanner's x-z plane (``u_y = 0``): the sums without ``z_2`` are the general ones, bit for bit."""
    model, _, rng = _scene(seed, radius, ratio, 0.3, False)
    rays = model.rays.copy()
    rays[:, 1] = 0.0
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    planar = RangeModel(model.R, model.p, rays, model.prior, model.profile)
    kernel = planar.kernel
    assert kernel is not None and kernel.planar
    x = rng.normal(size=9) * 1e-3
    f = rng.normal(size=len(rays))
    fast = kernel.normal_sums(x, f)
    kernel.planar = False
    kernel._xn = None  # not the cached sums
    general = kernel.normal_sums(x, f)
    for a, b in zip(fast, general, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(fast[3], fast[1].sum(axis=0))  # the sums over the profiles, in their order
    np.testing.assert_array_equal(fast[4], fast[2].sum(axis=0))
