"""Compiled column pivoting: the base-column choice of :func:`bushing_pin.linalg.column_basis` in one pass.

The fast path of the group-by-group pivoting behind ``column_basis`` (its NumPy reference, inside
:func:`bushing_pin.fastpath.reference`, runs :func:`bushing_pin.linalg.pivoted_columns` per group and a
Householder QR of the columns kept between groups). The same greedy rule, step by step:

* the norm of every remaining column of the working matrix ``W`` (``sqrt`` of the sum of its squares, row by
  row), ``-inf`` for the columns already chosen;
* the choice of :func:`~bushing_pin.decisions.argbest`: the lowest index whose norm is within
  ``TIE_RTOL * max(|best|, 1)`` of the largest finite one (no finite norm: the first largest, NaN counting as
  ``-inf``); stop when its norm is not above ``floor``;
* its direction by classical Gram-Schmidt applied twice against the directions already chosen,
  ``q = w - Q (Q^T w)``, ``q = q - Q (Q^T q)``, ``q /= |q|``, then ``W -= q (q^T W)``.

Groups (``column_basis`` with a priority order): each group's columns, with the span of the columns kept by
the earlier groups projected out once (``V - Qk (Qk^T V)``), are pivoted with ``floor = 1e-7``; ``Qk`` is the
orthonormal basis of the kept columns in the order kept. The reference takes it from a Householder QR of those
columns; here it is the pivoting's own Gram-Schmidt directions of the same columns in the same order: the same
nested spans (a sign per column apart, which a projection does not see), to rounding. When the groups do not
fill the rank, one pass over all columns without a floor (as the reference).

The sums run in index order instead of BLAS's blocked order: norms and residuals agree with the NumPy loop to
rounding (~1e-16 of unit columns), far inside the tie band (1e-9) and the floors that decide (1e-7 for a group;
``column_basis`` asks for no more columns than the rank, whose singular values are far above rounding), so
the same columns are chosen in the same order. (Past the rank with a zero floor the greedy rule ranks
rounding noise: there the two may differ, which is why :func:`bushing_pin.linalg.pivoted_columns` itself
stays NumPy.) No ``fastmath``: the result does not depend on the CPU.
"""

from __future__ import annotations

import math

import numpy as np

from bushing_pin.decisions import TIE_RTOL
from bushing_pin.jit import kernel

#: The floor of a group's pivots (unit-scaled columns), as in :func:`bushing_pin.linalg.column_basis`.
GROUP_FLOOR = 1e-7


@kernel
def pivot_pass(M: np.ndarray, group: np.ndarray, n_groups: int, limit: int, floor: float) -> np.ndarray:
    """Greedy column pivoting of ``M``, group by group when ``n_groups > 0`` (module docstring).

    Args:
        M: ``(k, n)`` float64 columns to choose from (not modified).
        group: ``(n,)`` int64 priority rank of each column's group (0 enters first), -1 for a column whose
            group is not in the order (ignored when ``n_groups`` is 0).
        n_groups: number of groups in the priority order; 0: one plain pass
            (:func:`bushing_pin.linalg.pivoted_columns` ``(M, limit, floor)``).
        limit: at most this many columns (``column_basis``: the rank; the groups must fill it, else one plain
            pass over all columns replaces their choice).
        floor: the plain pass stops when the best remaining norm is at or below this (same unit as the
            columns); the groups' floor is :data:`GROUP_FLOOR`.

    Returns:
        ``(count,)`` int64 column indices in the order chosen.
    """
    rows, n = M.shape
    capacity = max(min(limit, n, rows), 0)
    kept = np.empty(max(capacity, 1), np.int64)
    Qk = np.empty((rows, max(capacity, 1)))  # the kept directions, in the order kept
    norms = np.empty(n)
    taken = np.empty(n, np.bool_)
    t = np.empty(max(capacity, 1))
    q = np.empty(rows)
    n_kept = 0
    for stage in range(n_groups + 1):
        if stage < n_groups:
            size = 0
            for c in range(n):
                if group[c] == stage:
                    size += 1
            if size == 0 or n_kept >= limit:
                continue
            stage_floor = GROUP_FLOOR
        else:
            if n_groups > 0 and n_kept == limit:
                break
            n_kept = 0  # no groups, or they did not fill the limit: one pass over all columns
            size = n
            stage_floor = floor
        cols = np.empty(size, np.int64)
        size = 0
        for c in range(n):
            if stage == n_groups or group[c] == stage:
                cols[size] = c
                size += 1
        # the working columns, with the span of the columns already kept projected out: V - Qk (Qk^T V)
        W = np.empty((rows, size))
        for c in range(size):
            for a in range(n_kept):
                s = 0.0
                for i in range(rows):
                    s += Qk[i, a] * M[i, cols[c]]
                t[a] = s
            for i in range(rows):
                s = 0.0
                for a in range(n_kept):
                    s += Qk[i, a] * t[a]
                W[i, c] = M[i, cols[c]] - s
            taken[c] = False
        start = n_kept
        steps = min(limit - start, size, rows, capacity - start)
        for j in range(steps):
            for c in range(size):
                norms[c] = 0.0
            for i in range(rows):
                for c in range(size):
                    norms[c] += W[i, c] * W[i, c]
            best, finite = -np.inf, False
            for c in range(size):
                norms[c] = -np.inf if taken[c] else math.sqrt(norms[c])
                if np.isfinite(norms[c]) and (not finite or norms[c] > best):
                    best, finite = norms[c], True
            k = -1
            if finite:  # argbest: the lowest index within the tie band of the largest finite norm
                band = TIE_RTOL * max(abs(best), 1.0)
                for c in range(size):
                    if k < 0 and np.isfinite(norms[c]) and norms[c] >= best - band:
                        k = c
            else:  # no finite norm: NumPy's arg-max, NaN counting as -inf
                k, top = 0, -np.inf
                for c in range(size):
                    if not np.isnan(norms[c]) and norms[c] > top:
                        k, top = c, norms[c]
            if not norms[k] > stage_floor:
                break
            for i in range(rows):
                q[i] = W[i, k]
            for _ in range(2):  # classical Gram-Schmidt against this pass's directions, twice
                for a in range(j):
                    s = 0.0
                    for i in range(rows):
                        s += Qk[i, start + a] * q[i]
                    t[a] = s
                for i in range(rows):
                    s = 0.0
                    for a in range(j):
                        s += Qk[i, start + a] * t[a]
                    q[i] -= s
            s = 0.0
            for i in range(rows):
                s += q[i] * q[i]
            s = math.sqrt(s)
            for i in range(rows):
                q[i] /= s
                Qk[i, start + j] = q[i]
            for c in range(size):  # W -= q (q^T W)
                s = 0.0
                for i in range(rows):
                    s += q[i] * W[i, c]
                for i in range(rows):
                    W[i, c] -= q[i] * s
            taken[k] = True
            kept[n_kept] = cols[k]
            n_kept += 1
    return kept[:n_kept].copy()
