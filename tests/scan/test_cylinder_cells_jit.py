"""The compiled cells of the residual-structure check (:mod:`bushing_pin.scan.cylinder_cells_jit`) vs the reference.

The kernel's angles agree with the reference's (complex exponentials, NumPy's pairwise means) to rounding, so the
bins are equal but for an angle within rounding of a bin's edge: never for these continuous random clouds (an arc
short of the full circle, whose back would wrap at +-pi by rounding).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from bushing_pin import fastpath
from bushing_pin.scan.cylinder_checks import _cells
from bushing_pin.scan.cylinder_model import perp_basis


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 500), st.floats(0.1, 5.0), st.booleans())
def test_compiled_cells_are_the_reference(seed, n, arc, with_profiles):
    rng = np.random.default_rng(seed)
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    e1, e2 = perp_basis(d)
    p = rng.normal(size=3)
    phi = rng.uniform(0.0, arc, n) + rng.uniform(-np.pi, np.pi)
    radius = rng.uniform(0.01, 1.0) * (1.0 + 0.01 * rng.normal(size=n))
    s = rng.uniform(-0.5, 0.5, n)
    P = p + np.outer(s, d) + (radius * np.cos(phi))[:, None] * e1 + (radius * np.sin(phi))[:, None] * e2
    fit = SimpleNamespace(basis=(e1, e2), point=p, direction=d)
    profiles = np.sort(rng.integers(0, 12, n)) if with_profiles else None
    fast = _cells(fit, P, profiles)
    with fastpath.reference():
        ref = _cells(fit, P, profiles)
    assert fast.dtype == ref.dtype
    np.testing.assert_array_equal(fast, ref)
