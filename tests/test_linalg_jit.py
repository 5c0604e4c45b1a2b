"""The compiled pivoting (:mod:`bushing_pin.linalg_jit`) against the NumPy loops it replaces.

The pivots decide which parameters are identified: the kernel must choose the columns the reference chooses,
in its order. Both compute the same norms to rounding (~1e-16 of unit columns); what decides is the tie band
(1e-9) and the floors (1e-7 for a group, the rank's singular-value gap), so exact ties (unit columns at the
first pivot, duplicated integer columns) and dependent columns (a later group's column a combination of an
earlier group's) are the cases to try. Beyond the numerical rank with a zero floor the greedy rule ranks
rounding noise (either implementation's), which ``column_basis`` never asks for: the limit here is the rank.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from bushing_pin import fastpath
from bushing_pin.linalg import _pivots, column_basis, pivoted_columns
from bushing_pin.linalg_jit import pivot_pass

KINDS = ("gaussian", "rank-deficient", "unit columns", "small integers", "graded", "duplicates")
GROUPS = ("offset", "base", "tool", "placement", "other")


def _matrix(rng: np.random.Generator, kind: str) -> np.ndarray:
    k, n = int(rng.integers(1, 40)), int(rng.integers(1, 50))
    A = rng.normal(size=(k, n))
    if kind == "rank-deficient":
        r = int(rng.integers(1, max(2, min(k, n))))
        A = rng.normal(size=(k, r)) @ rng.normal(size=(r, n))
    elif kind == "unit columns":
        A /= np.linalg.norm(A, axis=0)
    elif kind == "small integers":
        A = rng.integers(-2, 3, size=(k, n)).astype(float)
    elif kind == "graded":
        A *= np.logspace(-6, 0, n)
    elif kind == "duplicates":  # columns repeated, scaled and combined across the groups
        src = rng.integers(0, n, size=n // 2)
        A[:, n - n // 2 :] = A[:, src] * rng.choice([-2.0, 1.0, 3.0], size=src.size)
        if n >= 3:
            A[:, 0] = A[:, 1] - A[:, 2]
    return A


def _rank(A: np.ndarray) -> int:
    """``column_basis``'s rank of the unit-scaled columns (limit of the pivoting)."""
    norms = np.linalg.norm(A, axis=0)
    U = A / np.where(norms > 0, norms, 1.0)
    s = np.linalg.svd(U, compute_uv=False)
    return int(np.sum(s > 1e-10 * s[0])) if s.size and s[0] > 0 else 0


@given(seed=st.integers(0, 2**31 - 1), kind=st.sampled_from(KINDS), grouped=st.booleans())
def test_grouped_pivots_match_reference(seed, kind, grouped):
    """``_pivots`` compiled and in NumPy: the same columns in the same order, with and without groups."""
    rng = np.random.default_rng(seed)
    A = _matrix(rng, kind)
    norms = np.linalg.norm(A, axis=0)
    U = np.ascontiguousarray(A / np.where(norms > 0, norms, 1.0))
    rank = _rank(A)
    groups = rng.choice(GROUPS, size=A.shape[1]) if grouped else None
    priority = ("offset", "base", "tool", "placement")
    fast = _pivots(U, rank, groups, priority)
    with fastpath.reference():
        ref = _pivots(U, rank, groups, priority)
    assert fast.tolist() == ref.tolist()


@given(seed=st.integers(0, 2**31 - 1), kind=st.sampled_from(KINDS), floor=st.sampled_from([0.0, 1e-7, 0.3]))
def test_plain_pass_is_pivoted_columns(seed, kind, floor):
    """Without groups the kernel is :func:`pivoted_columns` (up to the rank: beyond it both rank noise)."""
    rng = np.random.default_rng(seed)
    A = _matrix(rng, kind)
    limit = int(rng.integers(0, _rank(A) + 1))
    fast = pivot_pass(np.ascontiguousarray(A), np.full(A.shape[1], -1, dtype=np.int64), 0, limit, floor)
    assert fast.tolist() == pivoted_columns(A, limit, floor)


@given(seed=st.integers(0, 2**31 - 1), kind=st.sampled_from(KINDS))
def test_column_basis_matches_reference(seed, kind):
    """The whole base choice on a tall matrix with groups: the same rank, base and combinations to rounding."""
    rng = np.random.default_rng(seed)
    A = np.vstack([_matrix(rng, kind)] * 1)
    A = np.vstack([A, A * 0.5 + rng.normal(size=A.shape) * 1e-3 * (kind != "duplicates")])
    groups = list(rng.choice(GROUPS, size=A.shape[1]))
    kw = {"rank_tol": 1e-10, "zero_tol": 1e-10, "groups": groups, "priority": ("offset", "base", "tool", "placement")}
    fast = column_basis(A, **kw)
    with fastpath.reference():
        ref = column_basis(A, **kw)
    assert fast.rank == ref.rank
    assert fast.base.tolist() == ref.base.tolist()
    np.testing.assert_array_equal(fast.live, ref.live)
    np.testing.assert_allclose(fast.singular_values, ref.singular_values, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(fast.combinations, ref.combinations, rtol=0, atol=1e-9)
