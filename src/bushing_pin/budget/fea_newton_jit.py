"""Compiled Newton iteration of the world's stiffness multipliers (:func:`bushing_pin.budget.commissioning.fea_newton`).

The FEA match's four figures (per load ratio ``n`` of two: the hook's total displacement ``|d_n|`` and its
x component ``|d_n[0]|``) are linear in the four stiffness groups' scales: ``d_n = rest_n + sum_k
P[n, k] exp(s_k)`` (m). Newton's method on ``r = figures / goal - 1`` (4,) with the analytic Jacobian
``d|d_n| / ds_k = (P[n, k] exp(s_k)) . d_n / |d_n|`` and ``d|d_n[0]| / ds_k = sign(d_n[0]) P[n, k, 0] exp(s_k)``
(each row divided by its goal), solved by Gaussian elimination with partial pivoting (4x4). The iteration
stops at ``cost = r . r / 2 <= 1e-28`` (figures at rounding), on a non-finite cost or a singular Jacobian
(failure), or after ``max_iter`` steps (failure). The sums run in index order, so the root agrees with the
numpy formulation to rounding (Newton's last step lands on the same root).
"""

from __future__ import annotations

import math

import numpy as np

from bushing_pin.jit import kernel


@kernel
def _solve4(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, bool]:  # pragma: no cover - compiled
    """``A^-1 b`` of a 4x4 system by Gaussian elimination with partial pivoting; ``False`` when singular.

    Args:
        A: ``(4, 4)`` matrix (overwritten).
        b: ``(4,)`` right-hand side (overwritten).

    Returns:
        ``(x, ok)``: the ``(4,)`` solution and whether every pivot was non-zero and finite.
    """
    n = 4
    for c in range(n):
        p = c
        best = abs(A[c, c])
        for i in range(c + 1, n):
            if abs(A[i, c]) > best:
                best = abs(A[i, c])
                p = i
        if not (best > 0.0) or not math.isfinite(best):
            return b, False
        if p != c:
            for j in range(n):
                A[c, j], A[p, j] = A[p, j], A[c, j]
            b[c], b[p] = b[p], b[c]
        for i in range(c + 1, n):
            f = A[i, c] / A[c, c]
            for j in range(c + 1, n):
                A[i, j] -= f * A[c, j]
            b[i] -= f * b[c]
    x = np.empty(n)
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= A[i, j] * x[j]
        x[i] = acc / A[i, i]
    return x, True


@kernel
def fea_newton_kernel(
    P: np.ndarray, rest: np.ndarray, goal: np.ndarray, start: np.ndarray, max_iter: int
) -> tuple[np.ndarray, bool]:  # pragma: no cover - compiled
    """Newton's method on the four FEA figures (module docstring).

    Args:
        P: ``(2, 4, 3)`` displacement per unit scale of each group, per load ratio (m).
        rest: ``(2, 3)`` displacement of what no group scales, per load ratio (m).
        goal: ``(2, 2)`` target figures ``(total, |x|)`` per load ratio (m).
        start: ``(4,)`` starting log-scales.
        max_iter: most Newton steps.

    Returns:
        ``(s, ok)``: the ``(4,)`` log-scales and whether the cost reached ``1e-28``.
    """
    s = start.copy()
    dd = np.empty((2, 4, 3))
    d = np.empty((2, 3))
    total = np.empty(2)
    r = np.empty(4)
    J = np.empty((4, 4))
    for _ in range(max_iter + 1):
        for n in range(2):
            for j in range(3):
                d[n, j] = rest[n, j]
            for k in range(4):
                e = math.exp(s[k])
                for j in range(3):
                    dd[n, k, j] = P[n, k, j] * e
                    d[n, j] += dd[n, k, j]
            total[n] = math.sqrt(d[n, 0] * d[n, 0] + d[n, 1] * d[n, 1] + d[n, 2] * d[n, 2])
            r[2 * n] = total[n] / goal[n, 0] - 1.0
            r[2 * n + 1] = abs(d[n, 0]) / goal[n, 1] - 1.0
        cost = 0.5 * (r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3])
        if not math.isfinite(cost):
            return s, False
        if cost <= 1e-28:
            return s, True
        for n in range(2):
            sign = 1.0 if d[n, 0] > 0.0 else (-1.0 if d[n, 0] < 0.0 else 0.0)
            for k in range(4):
                dot = dd[n, k, 0] * d[n, 0] + dd[n, k, 1] * d[n, 1] + dd[n, k, 2] * d[n, 2]
                J[2 * n, k] = dot / total[n] / goal[n, 0]
                J[2 * n + 1, k] = sign * dd[n, k, 0] / goal[n, 1]
        h, ok = _solve4(J, r.copy())
        if not ok:
            return s, False
        for k in range(4):
            s[k] -= h[k]
    return s, False
