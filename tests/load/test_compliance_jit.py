"""The compiled virtual-joint geometry and compliance product (:mod:`bushing_pin.load.compliance_jit`) against
the reference arithmetic (one segment at a time, the ``(12, 12)`` compliance matrix times the wrench).

Tolerance: the same products and sums in another order (scalar sums in index order instead of NumPy's matrix
products): rounding, ~1e-16 relative to the largest entry; 1e-12 relative leaves a factor 1e4 and fails on any
change of the arithmetic.
"""

from __future__ import annotations

import functools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from bushing_pin import fastpath
from bushing_pin.load.stiffness import StiffnessModel, compliance_geometry
from bushing_pin.model import Manipulator

unit = st.floats(0.0, 1.0)


@functools.cache
def _arm() -> Manipulator:
    return Manipulator.from_urdf()


def assert_compliance_matches_reference(arm, stiff, q: np.ndarray, W: np.ndarray):
    """Geometry and sag at ``q`` under ``W`` ``(2, 6)``, fast against reference (module tolerance); the reference's."""
    fast = compliance_geometry(arm, q)
    fast_sag = stiff.deflection(arm, q, W)
    with fastpath.reference():
        ref = compliance_geometry(arm, q)
        ref_sag = stiff.deflection(arm, q, W)
    for name in ("joint_jacobian", "segment_jacobians", "segment_lengths", "segment_axes", "segment_tips"):
        a, b = getattr(fast, name), getattr(ref, name)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * max(1.0, np.abs(b).max()), err_msg=name)
    np.testing.assert_allclose(fast_sag, ref_sag, rtol=0, atol=1e-12 * max(np.abs(ref_sag).max(), 1e-300))
    return ref, ref_sag


@settings(max_examples=40, deadline=None)
@given(
    u=st.lists(unit, min_size=7, max_size=7),
    w=st.lists(st.floats(-1e5, 1e5), min_size=12, max_size=12),
    scale=st.lists(st.floats(0.2, 5.0), min_size=31, max_size=31),
)
def test_compiled_springs_and_product_are_the_reference(u, w, scale) -> None:
    arm = _arm()
    stiff = StiffnessModel.from_sections(arm)
    stiff = stiff.with_theta(stiff.theta * np.asarray(scale))
    q = arm.lower + np.asarray(u) * (arm.upper - arm.lower)
    W = np.asarray(w).reshape(2, 6)
    ref, ref_sag = assert_compliance_matches_reference(arm, stiff, q, W)
    # the product alone, on the reference's geometry
    product = stiff.compliance_times(ref, W.reshape(12))
    np.testing.assert_allclose(product, ref_sag.reshape(12), rtol=0, atol=1e-12 * max(np.abs(ref_sag).max(), 1e-300))
