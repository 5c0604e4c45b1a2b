"""The compiled chain pass against the reference arithmetic (:func:`bushing_pin.fastpath.reference`).

Tolerance. The kernel forms the same products as the reference's homogeneous matrices and adjoints in
another order: each entry is a sum of a few dozen products of numbers of order 1 (rotations, unit twists)
and the chain's lengths (metres), so rounding is ~1e-15 of the largest entry; 1e-12 of it leaves a factor
of a thousand and fails on any change of the quantities (a wrong sign, a missing term is ~1e-3 and more).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bushing_pin import fastpath
from bushing_pin.calibration.identification.chain import Chain, se3_exp
from bushing_pin.calibration.identification.markers import Marker

RTOL = 1e-12

MARKERS = (
    "hook_tcp",
    "upper_hook",
    "lower_scanner",
    Marker("prism", "luffing_boom", (0.1, -0.2, 0.05)),  # a nominal offset on a link
    Marker("root", "base_link", (0.3, 0.1, -0.2)),  # fixed to the root: only the base moves it
)


@pytest.fixture(scope="module")
def multi(arm) -> Chain:
    """Five markers, one of them on the root, in a measurement frame away from the root."""
    base = se3_exp(np.array([0.4, -0.3, 0.2, 0.1, -0.2, 0.3]))
    return Chain.from_manipulator(arm, MARKERS, base)


def _close(a: np.ndarray, b: np.ndarray, name: str) -> None:
    np.testing.assert_allclose(a, b, rtol=0, atol=RTOL * max(np.abs(b).max(), 1.0), err_msg=name)


@given(
    seed=st.integers(0, 2**31 - 1),
    kind=st.sampled_from(["position", "pose"]),
    scale=st.sampled_from([0.0, 1e-4, 1e-2, 0.3]),
    n=st.integers(1, 12),
)
def test_kernel_matches_reference(multi, seed, kind, scale, n):
    """Markers, both Jacobians and the point-only Jacobian over random parameters and configurations."""
    rng = np.random.default_rng(seed)
    layout = multi.layout(kind)
    x = rng.normal(size=layout.size) * scale  # 0: the nominal chain (exp6 at the origin)
    Q = multi.random_configurations(rng, n)
    fast = multi.predict(x, Q, layout)
    p_fast, J_fast = multi.point_jacobian(x, Q, layout)
    bare = multi.predict(x, Q, layout, jacobian=False)
    with fastpath.reference():
        ref = multi.predict(x, Q, layout)
    for name in ("R", "p", "J_point", "J_rot"):
        _close(getattr(fast, name), getattr(ref, name), name)
    _close(p_fast, ref.p, "point_jacobian p")
    _close(J_fast, ref.J_point, "point_jacobian J")
    _close(bare.R, ref.R, "R without Jacobian")
    _close(bare.p, ref.p, "p without Jacobian")
    assert bare.J_point is None and bare.J_rot is None


def test_off_path_columns_are_zero(multi):
    """A joint off a marker's path gives exact zeros (the root marker moves with the base only)."""
    layout = multi.layout("pose")
    rng = np.random.default_rng(3)
    pred = multi.predict(rng.normal(size=layout.size) * 1e-2, multi.random_configurations(rng, 4), layout)
    root = multi.marker_index("root")
    common = layout.base_slice.start
    assert not pred.J_point[:, root, :, :common].any()
    assert not pred.J_rot[:, root, :, :common].any()
    assert np.abs(pred.J_point[:, root, :, layout.base_slice]).max() > 0.1
