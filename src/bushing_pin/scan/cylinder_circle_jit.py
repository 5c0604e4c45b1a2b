"""Compiled robust circle fit of the cylinder's start: Kasa, 3-point least quantile of squares, refinement.

The arithmetic of :func:`~bushing_pin.scan.cylinder_init.fit_circle_2d` (its reference, inside
:func:`bushing_pin.fastpath.reference`) in one call, for ``n`` projected points ``(u_i, v_i)`` (m):

* **Kasa**: the least-squares solution of ``[u v 1] x = u^2 + v^2``; centre ``x[:2] / 2``, radius
  ``sqrt(max(x_2 + |c|^2, 1e-300))``;
* **least quantile of squares** over the caller's 3-point samples ``idx`` (drawn by the caller's generator, so
  the draws are the reference's): the circle through ``a, b, c`` has the centre ``a + (ox, oy)``,
  ``ox = (ac_y |ab|^2 - ab_y |ac|^2) / det``, ``oy = (ab_x |ac|^2 - ac_x |ab|^2) / det``,
  ``det = 2 (ab_x ac_y - ab_y ac_x)`` (samples with ``|det| <= 1e-12 max(|ab|^2, 1e-300)`` skipped); the one
  of least ``score_quantile`` quantile of ``| |x_i - centre| - radius |`` wins (the first on a tie);
* **refinement** of each start: ``iters`` Gauss-Newton steps on the points within
  ``max(4 * 1.4826 * MAD, 1e-12)`` of the current circle (all points when fewer than 3), the rows
  ``(-du / rho, -dv / rho, -1)`` against ``-(rho - r)``; a non-finite step stops it, so does a step below
  ``1e-12 max(|r|, 1)``; the refined circle of least quantile wins.

Order statistics are NumPy's, bit for bit: the ``k``-th smallest of a multiset is one number whatever the
selection algorithm, so a selection (Lomuto's partitions about medians of three) then NumPy's interpolation
(``b - (b - a)(1 - g)`` for ``g >= 0.5``, else ``a + (b - a) g``; the median's ``(a + b) / 2``) give
:mod:`bushing_pin.order_statistics`' values.
Least squares: Householder QR of the ``(m, 3)`` rows (the solution LAPACK's ``gelsd`` gives, to rounding, when
the problem has full rank); when the rank is in doubt (``||R||_F ||R^-1||_F`` above ``1e-3 / rcond``,
``rcond = eps max(m, 3)`` as NumPy's) or ``m < 3``, ``np.linalg.lstsq`` itself. A non-finite residual in an
order statistic (NumPy's ``nan`` rules), or in a least-squares problem, is left to the reference: the kernel says so and
computes no answer.
"""

from __future__ import annotations

import math

import numpy as np

from bushing_pin.jit import kernel

_MAD_TO_SIGMA = 1.4826
_EPS = 2.220446049250313e-16


@kernel
def fit_circle(
    u: np.ndarray, v: np.ndarray, idx: np.ndarray, iters: int, score_quantile: float
) -> tuple[np.ndarray, float, float, np.ndarray, bool]:
    """The robust circle fit of ``n`` points in the plane, one call.

    Args:
        u: ``(n,)`` first coordinates (m), ``n >= 1``.
        v: ``(n,)`` second coordinates (m).
        idx: ``(S, 3)`` int64 indices of the 3-point samples, or ``(0, 3)`` (no least-quantile start).
        iters: Gauss-Newton steps of each refinement at most.
        score_quantile: the quantile of the absolute residuals that scores a circle, in ``[0, 1]``.

    Returns:
        ``(centre (2,), radius (signed, m), score (m), residuals (n,) (m), done)``: the best refined circle, its
        quantile of the absolute residuals and its residuals ``|x_i - centre| - radius``. ``done`` is ``False``
        when a non-finite residual reached an order statistic; the other outputs are then meaningless.
    """
    n = u.shape[0]
    M = np.empty((n, 3))  # rows of the current least-squares problem
    y = np.empty(n)
    Q = np.empty((n, 3))  # the QR's working copies
    z = np.empty(n)
    res = np.empty(n)
    out = np.empty(n)
    absr = np.empty(n)
    rho = np.empty(n)

    work = np.empty(n)

    def select(a, k):  # the k-th smallest of a (finite), a's values permuted into work around it
        m = a.shape[0]
        work[:m] = a
        lo, hi, rounds = 0, m - 1, 0
        while hi > lo:
            if rounds == 48:  # a pathological sequence of pivots (many equal values): sort the rest
                work[lo : hi + 1].sort()
                break
            rounds += 1
            mid = (lo + hi) // 2  # the median of three as the pivot, moved to the end
            x0, x1, x2 = work[lo], work[mid], work[hi]
            if x0 < x1:
                piv = mid if x1 < x2 else (hi if x0 < x2 else lo)
            else:
                piv = lo if x0 < x2 else (hi if x1 < x2 else mid)
            pivot = work[piv]
            work[piv] = work[hi]
            work[hi] = pivot
            b = lo  # Lomuto's partition without branches: work[lo:b] < pivot <= work[b:j]
            for j in range(lo, hi):
                t = work[j]
                work[j] = work[b]
                work[b] = t
                b += t < pivot
            work[hi] = work[b]
            work[b] = pivot
            if k == b:
                break
            if k < b:
                hi = b - 1
            else:
                lo = b + 1
        return work[k]

    def quantile(a, q):  # partition_quantile of a finite 1-D array
        m = a.shape[0]
        virtual = (m - 1) * q
        lo = math.floor(virtual)
        hi = min(lo + 1, m - 1)
        gamma = virtual - lo
        x0 = select(a, lo)
        x1 = x0
        if hi != lo:
            x1 = work[hi]
            for k in range(hi + 1, m):
                x1 = min(x1, work[k])
        diff = x1 - x0
        return x1 - diff * (1.0 - gamma) if gamma >= 0.5 else x0 + diff * gamma

    def median(a):  # partition_median of a finite 1-D array
        m = a.shape[0]
        h = m // 2
        upper = select(a, h)
        if m % 2:
            return upper
        below = work[0]
        for k in range(1, h):
            below = max(below, work[k])
        return (below + upper) / 2.0

    def lstsq(m):  # least squares of M[:m] x = y[:m]; (x, False) when they are not finite
        x = np.zeros(3)
        rcond = _EPS * max(m, 3)
        total = 0.0
        for i in range(m):
            total += abs(M[i, 0]) + abs(M[i, 1]) + abs(y[i])
        if not math.isfinite(total):
            return x, False
        if m >= 3:
            Rm = np.zeros((3, 3))
            full = True
            for i in range(m):
                Q[i, 0], Q[i, 1], Q[i, 2], z[i] = M[i, 0], M[i, 1], M[i, 2], y[i]
            for k in range(3):  # Householder reflection of column k below the diagonal
                s = 0.0
                for i in range(k, m):
                    s += Q[i, k] * Q[i, k]
                nrm = math.sqrt(s)
                if nrm == 0.0:
                    full = False
                    break
                x0 = Q[k, k]
                alpha = -nrm if x0 >= 0.0 else nrm
                Q[k, k] = x0 - alpha
                vv = 2.0 * nrm * (nrm + abs(x0))  # |x - alpha e_k|^2
                for j in range(k + 1, 3):
                    dot = 0.0
                    for i in range(k, m):
                        dot += Q[i, k] * Q[i, j]
                    f = 2.0 * dot / vv
                    for i in range(k, m):
                        Q[i, j] -= f * Q[i, k]
                dot = 0.0
                for i in range(k, m):
                    dot += Q[i, k] * z[i]
                f = 2.0 * dot / vv
                for i in range(k, m):
                    z[i] -= f * Q[i, k]
                Rm[k, k] = alpha
                for j in range(k + 1, 3):
                    Rm[k, j] = Q[k, j]
            if full:  # ||R^-1||_F from the triangular inverse; the rank is full with a margin when small
                i00, i11, i22 = 1.0 / Rm[0, 0], 1.0 / Rm[1, 1], 1.0 / Rm[2, 2]
                i01 = -Rm[0, 1] * i00 * i11
                i12 = -Rm[1, 2] * i11 * i22
                i02 = -(Rm[0, 1] * i12 + Rm[0, 2] * i22) * i00
                inv_f = math.sqrt(i00 * i00 + i11 * i11 + i22 * i22 + i01 * i01 + i12 * i12 + i02 * i02)
                r_f = 0.0
                for a in range(3):
                    for b in range(a, 3):
                        r_f += Rm[a, b] * Rm[a, b]
                full = math.isfinite(inv_f) and math.sqrt(r_f) * inv_f < 1e-3 / rcond
            if full:
                x[2] = z[2] / Rm[2, 2]
                x[1] = (z[1] - Rm[1, 2] * x[2]) / Rm[1, 1]
                x[0] = (z[0] - Rm[0, 1] * x[1] - Rm[0, 2] * x[2]) / Rm[0, 0]
                return x, True
        return np.linalg.lstsq(M[:m].copy(), y[:m].copy(), rcond)[0], True

    total = 0.0
    for i in range(n):
        total += abs(u[i]) + abs(v[i])
    if not math.isfinite(total):  # non-finite points: the reference's business
        return np.zeros(2), 0.0, 0.0, out, False
    # the starts: Kasa's circle, then the least quantile of squares over the samples
    for i in range(n):
        M[i, 0], M[i, 1], M[i, 2] = u[i], v[i], 1.0
        y[i] = u[i] * u[i] + v[i] * v[i]
    sol, ok = lstsq(n)
    if not ok:
        return np.zeros(2), 0.0, 0.0, out, False
    starts = np.empty((2, 3))
    starts[0, 0], starts[0, 1] = 0.5 * sol[0], 0.5 * sol[1]
    starts[0, 2] = math.sqrt(max(sol[2] + (starts[0, 0] * starts[0, 0] + starts[0, 1] * starts[0, 1]), 1e-300))
    n_starts = 1
    best_q = math.inf
    for s in range(idx.shape[0]):
        i0, i1, i2 = idx[s, 0], idx[s, 1], idx[s, 2]
        abx, aby = u[i1] - u[i0], v[i1] - v[i0]
        acx, acy = u[i2] - u[i0], v[i2] - v[i0]
        det = 2.0 * (abx * acy - aby * acx)
        sab = abx * abx + aby * aby
        if not abs(det) > 1e-12 * max(sab, 1e-300):
            continue
        sac = acx * acx + acy * acy
        ox = (acy * sab - aby * sac) / det
        oy = (abx * sac - acx * sab) / det
        cx, cy, rad = u[i0] + ox, v[i0] + oy, math.sqrt(ox * ox + oy * oy)
        total = 0.0  # non-finite exactly when a residual is
        for i in range(n):
            du, dv = u[i] - cx, v[i] - cy
            absr[i] = abs(math.sqrt(du * du + dv * dv) - rad)
            total += absr[i]
        if not math.isfinite(total):
            return starts[0, :2].copy(), 0.0, 0.0, out, False
        q = quantile(absr, score_quantile)
        if q < best_q or n_starts == 1:
            best_q = q
            starts[1, 0], starts[1, 1], starts[1, 2] = cx, cy, rad
            n_starts = 2

    best_c = np.zeros(2)
    best_r = 0.0
    best_score = math.inf
    found = False
    for s in range(n_starts):
        c0, c1, r = starts[s, 0], starts[s, 1], starts[s, 2]
        for _ in range(iters):
            total = 0.0
            for i in range(n):
                du, dv = u[i] - c0, v[i] - c1
                rho[i] = math.sqrt(du * du + dv * dv)
                res[i] = rho[i] - r
                total += abs(res[i])
            if not math.isfinite(total):
                return best_c, 0.0, 0.0, out, False
            med = median(res)
            for i in range(n):
                absr[i] = abs(res[i] - med)
            thr = max(4.0 * _MAD_TO_SIGMA * median(absr), 1e-12)
            m = 0
            for i in range(n):
                if abs(res[i]) <= thr:
                    m += 1
            every = m < 3
            m = 0
            for i in range(n):
                if every or abs(res[i]) <= thr:
                    rk = max(rho[i], 1e-300)
                    M[m, 0], M[m, 1], M[m, 2] = -(u[i] - c0) / rk, -(v[i] - c1) / rk, -1.0
                    y[m] = -res[i]
                    m += 1
            step, ok = lstsq(m)
            if not ok:
                return best_c, 0.0, 0.0, out, False
            if not (math.isfinite(step[0]) and math.isfinite(step[1]) and math.isfinite(step[2])):
                break
            c0, c1 = c0 + step[0], c1 + step[1]
            r = r + step[2]
            if max(abs(step[0]), abs(step[1]), abs(step[2])) < 1e-12 * max(abs(r), 1.0):
                break
        total = 0.0
        for i in range(n):
            du, dv = u[i] - c0, v[i] - c1
            res[i] = math.sqrt(du * du + dv * dv) - r
            absr[i] = abs(res[i])
            total += absr[i]
        if not math.isfinite(total):
            return best_c, 0.0, 0.0, out, False
        score = quantile(absr, score_quantile)
        if not math.isfinite(score):
            return best_c, 0.0, 0.0, out, False
        if not found or score < best_score:
            found = True
            best_score, best_r = score, r
            best_c[0], best_c[1] = c0, c1
            out[:] = res
    return best_c, best_r, best_score, out, True
