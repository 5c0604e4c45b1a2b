"""The one identifiability routine (column_basis) against matrices with a known structure."""

from __future__ import annotations

import numpy as np
import pytest

from bushing_pin.linalg import column_basis


def _matrix(rng: np.random.Generator) -> np.ndarray:
    """Columns: 4 independent, then c4 = c0 - 3 c2 (dependent), then a zero column, then c6 = 1e3 c1."""
    B = rng.normal(size=(40, 4))
    return np.column_stack([B, B[:, 0] - 3.0 * B[:, 2], np.zeros(40), 1e3 * B[:, 1]])


@pytest.mark.parametrize("seed", range(5))
def test_rank_base_and_combinations(seed):
    A = _matrix(np.random.default_rng(seed))
    cb = column_basis(A, rank_tol=1e-10, zero_tol=1e-10)
    assert cb.rank == 4
    assert cb.live.tolist() == [True, True, True, True, True, False, True]
    unit = A / np.where(np.linalg.norm(A, axis=0) > 0, np.linalg.norm(A, axis=0), 1.0)
    for i in np.flatnonzero(cb.live):  # every live column is its combination of the base
        np.testing.assert_allclose(unit[:, cb.base] @ cb.combinations[:, i], unit[:, i], atol=1e-10)
    assert len(set(cb.base.tolist()) & {0, 2, 4}) == 2 and len(set(cb.base.tolist()) & {1, 6}) == 1


def test_groups_enter_in_priority_order():
    A = _matrix(np.random.default_rng(7))
    groups = ["a", "b", "a", "a", "first", "a", "second"]
    cb = column_basis(A, rank_tol=1e-10, zero_tol=1e-10, groups=groups, priority=("first", "second", "a", "b"))
    assert {4, 6} <= set(cb.base.tolist())  # the named quantities are kept; c0 or c2 and c1 are absorbed
    assert 1 not in cb.base


def test_candidates_and_empty():
    A = _matrix(np.random.default_rng(1))
    cb = column_basis(A, rank_tol=1e-10, zero_tol=1e-10, candidates=np.array([0, 1]))
    assert cb.rank == 2 and cb.base.tolist() == [0, 1]
    none = column_basis(np.zeros((5, 3)), rank_tol=1e-10, zero_tol=1e-10)
    assert none.rank == 0 and none.base.size == 0 and not none.live.any()


def _greedy_reference(M: np.ndarray, limit: int, floor: float) -> list[int]:
    """The pivoting loop as first written (np.linalg.norm, np.outer, argbest): what pivoted_columns must choose."""
    from bushing_pin.decisions import argbest

    W = np.array(M, dtype=float, copy=True)
    chosen: list[int] = []
    Q = np.zeros((W.shape[0], 0))
    for _ in range(min(limit, W.shape[1], W.shape[0])):
        norms = np.sqrt(np.einsum("ij,ij->j", W, W))
        norms[chosen] = -np.inf
        k = argbest(norms)
        if not norms[k] > floor:
            break
        q = W[:, k] - Q @ (Q.T @ W[:, k])
        q = q - Q @ (Q.T @ q)
        q /= np.linalg.norm(q)
        Q = np.column_stack([Q, q])
        W = W - np.outer(q, q @ W)
        chosen.append(k)
    return chosen


@pytest.mark.parametrize("kind", ["gaussian", "rank-deficient", "unit columns", "small integers", "graded", "nan"])
def test_pivots_are_the_greedy_loops(kind):
    """The inlined tie rule and in-place deflation choose the columns the plain loop chooses, in its order.

    Unit columns all tie at the first pivot, small integers give exact ties and duplicates, graded columns
    reach the floor, a NaN column takes argbest's path: any change of the pivot rule fails here.
    """
    from bushing_pin.linalg import pivoted_columns

    rng = np.random.default_rng(
        ["gaussian", "rank-deficient", "unit columns", "small integers", "graded", "nan"].index(kind)
    )
    for _ in range(60):
        k, n = int(rng.integers(1, 30)), int(rng.integers(1, 40))
        A = rng.normal(size=(k, n))
        if kind == "rank-deficient":
            r = int(rng.integers(1, max(2, min(k, n))))
            A = rng.normal(size=(k, r)) @ rng.normal(size=(r, n))
        elif kind == "unit columns":
            A /= np.linalg.norm(A, axis=0)
        elif kind == "small integers":
            A = rng.integers(-2, 3, size=(k, n)).astype(float)
        elif kind == "graded":
            A *= np.logspace(-9, 0, n)
        elif kind == "nan":
            A[:, int(rng.integers(n))] = np.nan
        for floor in (0.0, 1e-7):
            limit = int(rng.integers(1, n + 2))
            assert pivoted_columns(A, limit, floor) == _greedy_reference(A, limit, floor)
