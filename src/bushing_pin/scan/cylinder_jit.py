"""Compiled kernels of the cylinder fit: residuals, Jacobian rows and normal equations in one pass.

The fit's fast path (:mod:`bushing_pin.scan.cylinder_model` outside :func:`bushing_pin.fastpath.reference`).
For each point ``x_i`` (m) with ray ``u_i`` (unit, optional) and weight ``w_i`` (optional), in the local basis
``B = (e1, e2, d)`` of the current axis through ``p``:

* coordinates ``(u, v, w) = B (x_i - p)`` (m), rays ``(a_1, a_2, a_3) = B u_i``;
* **radial** residual ``r = sqrt(u^2 + v^2) - R`` with the Jacobian row
  ``(w J_3, w J_4, J_3, J_4, -1)``, ``(J_3, J_4) = -(u, v) / rho`` (tilts, shifts, radius);
* **range** residual ``r = -lam``, ``lam`` the ray's entry root of ``aa lam^2 + 2 bb lam + cc = 0``
  (``aa = a_1^2 + a_2^2``, ``bb = u a_1 + v a_2``, ``cc = u^2 + v^2 - R^2``), taken without cancellation
  (``cc / (root - bb)`` when ``bb < 0``, else ``-(bb + root) / aa``); a miss (negative discriminant) takes the
  closest approach ``lam = -bb / aa`` and adds the radial gap over ``MIN_COS``. The Jacobian row is the radial
  one at the entry point ``h = (u, v, w) + lam a`` divided by ``-(n . u)``, ``|n . u|`` clamped at ``MIN_COS``
  (the sign reversed for a miss). At a hit ``|(h_u, h_v)| = R`` and ``(h_u, h_v) . (a_1, a_2) = bb + lam aa =
  -root``: ``|n . u| = root / R`` without the entry point's distance to the axis (the reference computes it,
  ``sqrt(h_u^2 + h_v^2)``: the two agree to rounding);
* the normal equations accumulate point after point: ``cost = sum (sqrt(w_i) r_i)^2``,
  ``A = sum (sqrt(w_i) J_i)^T (sqrt(w_i) J_i)`` ``(5, 5)`` (upper triangle, mirrored),
  ``g = sum (sqrt(w_i) J_i)^T (sqrt(w_i) r_i)`` ``(5,)``.

Every operation is the reference's (:func:`~bushing_pin.scan.cylinder_model.residual_and_jacobian`) in another
order (scalar dot products instead of matrix products, sequential sums instead of NumPy's pairwise ones):
the figures agree to rounding. The rows' products (:func:`row_sums`) take the same operations point after point
as :func:`evaluate`'s, so a reweighting of rows already evaluated gives :func:`evaluate`'s figures bit for bit.

Layout: :func:`evaluate` runs in blocks of :data:`_BLOCK` points. Each block's points (and rays) are copied into
a structure-of-arrays scratch ``(6, _BLOCK)``; the element-wise part (:func:`_radial_rows`, :func:`_range_rows`)
reads the basis and the axis point from hoisted scalars and picks each branch's value with selects (the hit, the
miss and the two root forms are all computed, then one is taken), so that LLVM vectorises it without
``fastmath``: every value is the branch's own, operation for operation, whatever the vector width. The sums run
in a second, short loop over the block's rows, point after point.

Optional inputs are passed as empty arrays (no rays: ``D`` ``(0, 3)``; no weights: ``w`` ``(0,)``; outputs not
wanted: ``(0,)`` or ``(5, 0)``), so that each kernel has a single type signature.
"""

from __future__ import annotations

import math

import numpy as np

from bushing_pin.jit import kernel

#: Smallest |n . u| of the range Jacobian (:data:`bushing_pin.scan.cylinder_model.MIN_COS`).
MIN_COS = 0.1
#: Points per block of :func:`evaluate` (its rows' products in a second loop over the block).
_BLOCK = 256


#: ``1 / MIN_COS``: the range Jacobian's ``1 / |n . u|`` for a miss.
_INV_MIN_COS = 1.0 / MIN_COS


@kernel
def _weigh(X: np.ndarray, m: int, w: np.ndarray, start: int) -> None:
    """Rows ``J_0 .. J_4, r`` times ``sqrt(w_i)``, ``w`` ``(n,)`` the weights, the block from ``start``."""
    for k in range(m):
        sw = math.sqrt(w[start + k])
        X[0, k] = X[0, k] * sw
        X[1, k] = X[1, k] * sw
        X[2, k] = X[2, k] * sw
        X[3, k] = X[3, k] * sw
        X[4, k] = X[4, k] * sw
        X[5, k] = X[5, k] * sw


@kernel
def _radial_rows(S: np.ndarray, m: int, p: np.ndarray, B: np.ndarray, R: float, X: np.ndarray) -> None:
    """Radial residuals and unweighted Jacobian rows of a block's ``m`` points.

    Args:
        S: ``(6, _BLOCK)`` the block's point coordinates in rows 0-2 (m) (rows 3-5 unused).
        m: points in the block.
        p: ``(3,)`` axis point (m).
        B: ``(3, 3)`` the local basis' rows.
        R: radius (m).
        X: ``(7, _BLOCK)`` out: rows ``J_0 .. J_4``, ``r`` (m) and ``|n . u|`` (ones), column per point.
    """
    b00, b01, b02 = B[0, 0], B[0, 1], B[0, 2]
    b10, b11, b12 = B[1, 0], B[1, 1], B[1, 2]
    b20, b21, b22 = B[2, 0], B[2, 1], B[2, 2]
    p0, p1, p2 = p[0], p[1], p[2]  # hoisted: the loop then vectorises
    for k in range(m):
        y0, y1, y2 = S[0, k] - p0, S[1, k] - p1, S[2, k] - p2
        uu = b00 * y0 + b01 * y1 + b02 * y2
        vv = b10 * y0 + b11 * y1 + b12 * y2
        ww = b20 * y0 + b21 * y1 + b22 * y2
        rho = math.sqrt(uu * uu + vv * vv)
        q = -1.0 / max(rho, 1e-300)
        j2 = uu * q
        j3 = vv * q
        X[0, k] = ww * j2
        X[1, k] = ww * j3
        X[2, k] = j2
        X[3, k] = j3
        X[4, k] = -1.0
        X[5, k] = rho - R
        X[6, k] = 1.0


@kernel
def _range_rows(S: np.ndarray, m: int, p: np.ndarray, B: np.ndarray, R: float, X: np.ndarray) -> None:
    """Range residuals, ``|n . u|`` and unweighted Jacobian rows of a block's ``m`` points, as :func:`_radial_rows`.

    ``S``'s rows 3-5 are the rays. Branch-free (selects between operands computed for every point, one division
    per figure), so that the loop vectorises; each selected value is the branch's of the module docstring,
    operation for operation.
    """
    b00, b01, b02 = B[0, 0], B[0, 1], B[0, 2]
    b10, b11, b12 = B[1, 0], B[1, 1], B[1, 2]
    b20, b21, b22 = B[2, 0], B[2, 1], B[2, 2]
    p0, p1, p2 = p[0], p[1], p[2]  # hoisted: the loop then vectorises
    inv_radius = 1.0 / max(abs(R), 1e-300)
    for k in range(m):
        y0, y1, y2 = S[0, k] - p0, S[1, k] - p1, S[2, k] - p2
        uu = b00 * y0 + b01 * y1 + b02 * y2
        vv = b10 * y0 + b11 * y1 + b12 * y2
        ww = b20 * y0 + b21 * y1 + b22 * y2
        x0, x1, x2 = S[3, k], S[4, k], S[5, k]
        a1 = b00 * x0 + b01 * x1 + b02 * x2
        a2 = b10 * x0 + b11 * x1 + b12 * x2
        a3 = b20 * x0 + b21 * x1 + b22 * x2
        aa = a1 * a1 + a2 * a2
        bb = uu * a1 + vv * a2
        cc = uu * uu + vv * vv - R * R
        disc = bb * bb - aa * cc
        root = math.sqrt(abs(disc))
        miss = disc < 0.0  # the ray's closest approach to the axis: -bb / aa
        near = bb < 0.0  # cc / (root - bb), else -(bb + root) / aa: no cancellation
        den = root - bb
        den = den if den != 0.0 else 1e-300
        aa = max(aa, 1e-300)
        num = -bb if miss else (cc if near else -(bb + root))
        lam = num / (aa if miss else (den if near else aa))
        hu, hv, hw = uu + lam * a1, vv + lam * a2, ww + lam * a3
        hrho = math.sqrt(hu * hu + hv * hv)
        # a miss: continuous at tangency, -lam + (distance - R) / MIN_COS; a hit: |(hu, hv)| = R, |n . u| = root / R
        c = MIN_COS if miss else max(root * inv_radius, MIN_COS)
        t = 1.0 / (max(hrho, 1e-300) if miss else c)
        # d(-lam) = d(radial at the hit) / -(n . u), n . u < 0 at an entry; a miss the opposite
        j4 = _INV_MIN_COS if miss else t
        q = (t if miss else inv_radius) * j4
        q = -q if miss else q
        j2 = hu * q
        j3 = hv * q
        X[0, k] = hw * j2
        X[1, k] = hw * j3
        X[2, k] = j2
        X[3, k] = j3
        X[4, k] = -j4 if miss else j4
        X[5, k] = -lam + (hrho - R) / MIN_COS if miss else -lam
        X[6, k] = c


@kernel
def _figures(
    P: np.ndarray, D: np.ndarray, p: np.ndarray, B: np.ndarray, R: float, radial: np.ndarray, face: np.ndarray
) -> None:
    """:func:`evaluate`'s ``radial`` ``(n,)`` (m) and ``face`` ``(n,)`` of every point."""
    b00, b01, b02 = B[0, 0], B[0, 1], B[0, 2]
    b10, b11, b12 = B[1, 0], B[1, 1], B[1, 2]
    p0, p1, p2 = p[0], p[1], p[2]  # hoisted: the loop then vectorises
    for i in range(P.shape[0]):
        y0, y1, y2 = P[i, 0] - p0, P[i, 1] - p1, P[i, 2] - p2
        uu = b00 * y0 + b01 * y1 + b02 * y2
        vv = b10 * y0 + b11 * y1 + b12 * y2
        x0, x1, x2 = D[i, 0], D[i, 1], D[i, 2]
        a1 = b00 * x0 + b01 * x1 + b02 * x2
        a2 = b10 * x0 + b11 * x1 + b12 * x2
        rho = math.sqrt(uu * uu + vv * vv)
        radial[i] = rho - R
        face[i] = (uu * a1 + vv * a2) / max(rho, 1e-300)


@kernel
def evaluate(
    P: np.ndarray,
    D: np.ndarray,
    w: np.ndarray,
    p: np.ndarray,
    B: np.ndarray,
    R: float,
    jacobian: bool,
    keep: bool,
    figures: bool,
    res: np.ndarray,
    cos: np.ndarray,
    JT: np.ndarray,
    radial: np.ndarray,
    face: np.ndarray,
) -> tuple[float, np.ndarray, np.ndarray]:
    """Residuals, ``|n . u|`` and (optionally) the normal equations of a cylinder, one pass over the points.

    Args:
        P: ``(n, 3)`` points (m).
        D: ``(n, 3)`` unit rays (range residual) or ``(0, 3)`` (radial residual).
        w: ``(n,)`` weights or ``(0,)`` (all ones).
        p: ``(3,)`` axis point (m).
        B: ``(3, 3)`` rows ``e1, e2, d``: the local basis.
        R: radius (m).
        jacobian: accumulate ``cost, A, g`` (else only the cost).
        keep: write the unweighted Jacobian rows into ``JT`` (needs ``jacobian``).
        figures: write the radial residual and the facing ``n . u`` at the foot into ``radial``, ``face``
            (rays only).
        res: ``(n,)`` out: the unweighted residuals (m).
        cos: ``(n,)`` out: ``|n . u|`` at the entry, clamped at ``MIN_COS`` (ones without rays).
        JT: ``(5, n)`` out with ``keep``: the unweighted ``J^T`` (else ``(5, 0)``).
        radial: ``(n,)`` out with ``figures`` (else ``(0,)``): ``sqrt(u^2 + v^2) - R`` (m).
        face: ``(n,)`` out with ``figures`` (else ``(0,)``): ``(u a_1 + v a_2) / rho``.

    Returns:
        ``(cost (m^2), A (5, 5), g (5,))``; ``A`` and ``g`` zero without ``jacobian``.
    """
    n = P.shape[0]
    rays = D.shape[0] > 0
    weighted = w.shape[0] > 0
    a00 = a01 = a02 = a03 = a04 = a11 = a12 = a13 = a14 = a22 = a23 = a24 = a33 = a34 = a44 = 0.0
    g0 = g1 = g2 = g3 = g4 = 0.0
    cost = 0.0
    S = np.empty((6, _BLOCK))  # one block's points and rays, structure of arrays
    X = np.empty((7, _BLOCK))  # one block's rows
    if figures and rays:
        _figures(P, D, p, B, R, radial, face)
    for start in range(0, n, _BLOCK):
        stop = min(start + _BLOCK, n)
        m = stop - start
        for k in range(m):
            S[0, k], S[1, k], S[2, k] = P[start + k, 0], P[start + k, 1], P[start + k, 2]
        if rays:
            for k in range(m):
                S[3, k], S[4, k], S[5, k] = D[start + k, 0], D[start + k, 1], D[start + k, 2]
            _range_rows(S, m, p, B, R, X)
        else:
            _radial_rows(S, m, p, B, R, X)
        for k in range(m):
            res[start + k], cos[start + k] = X[5, k], X[6, k]
        if keep:
            for k in range(m):
                JT[0, start + k], JT[1, start + k], JT[2, start + k] = X[0, k], X[1, k], X[2, k]
                JT[3, start + k], JT[4, start + k] = X[3, k], X[4, k]
        if weighted:
            _weigh(X, m, w, start)
        if not jacobian:
            for k in range(m):
                cost += X[5, k] * X[5, k]
            continue
        for k in range(m):
            j0, j1, j2, j3, j4, r = X[0, k], X[1, k], X[2, k], X[3, k], X[4, k], X[5, k]
            cost += r * r
            g0 += j0 * r
            g1 += j1 * r
            g2 += j2 * r
            g3 += j3 * r
            g4 += j4 * r
            a00 += j0 * j0
            a01 += j0 * j1
            a02 += j0 * j2
            a03 += j0 * j3
            a04 += j0 * j4
            a11 += j1 * j1
            a12 += j1 * j2
            a13 += j1 * j3
            a14 += j1 * j4
            a22 += j2 * j2
            a23 += j2 * j3
            a24 += j2 * j4
            a33 += j3 * j3
            a34 += j3 * j4
            a44 += j4 * j4
    A = np.empty((5, 5))
    A[0, 0], A[0, 1], A[0, 2], A[0, 3], A[0, 4] = a00, a01, a02, a03, a04
    A[1, 0], A[1, 1], A[1, 2], A[1, 3], A[1, 4] = a01, a11, a12, a13, a14
    A[2, 0], A[2, 1], A[2, 2], A[2, 3], A[2, 4] = a02, a12, a22, a23, a24
    A[3, 0], A[3, 1], A[3, 2], A[3, 3], A[3, 4] = a03, a13, a23, a33, a34
    A[4, 0], A[4, 1], A[4, 2], A[4, 3], A[4, 4] = a04, a14, a24, a34, a44
    return cost, A, np.array([g0, g1, g2, g3, g4])


@kernel
def row_sums(r: np.ndarray, JT: np.ndarray, w: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """:func:`evaluate`'s normal equations from unweighted rows already evaluated, with new weights.

    Args:
        r: ``(n,)`` unweighted residuals (m).
        JT: ``(5, n)`` unweighted ``J^T``.
        w: ``(n,)`` weights or ``(0,)`` (all ones).

    Returns:
        ``(cost (m^2), A (5, 5), g (5,))``: :func:`evaluate`'s, bit for bit, at the rows' cylinder.
    """
    n = r.shape[0]
    weighted = w.shape[0] > 0
    a00 = a01 = a02 = a03 = a04 = a11 = a12 = a13 = a14 = a22 = a23 = a24 = a33 = a34 = a44 = 0.0
    g0 = g1 = g2 = g3 = g4 = 0.0
    cost = 0.0
    for i in range(n):
        ri = r[i]
        j0, j1, j2, j3, j4 = JT[0, i], JT[1, i], JT[2, i], JT[3, i], JT[4, i]
        if weighted:
            sw = math.sqrt(w[i])
            ri = ri * sw
            j0, j1, j2, j3, j4 = j0 * sw, j1 * sw, j2 * sw, j3 * sw, j4 * sw
        cost += ri * ri
        g0 += j0 * ri
        g1 += j1 * ri
        g2 += j2 * ri
        g3 += j3 * ri
        g4 += j4 * ri
        a00 += j0 * j0
        a01 += j0 * j1
        a02 += j0 * j2
        a03 += j0 * j3
        a04 += j0 * j4
        a11 += j1 * j1
        a12 += j1 * j2
        a13 += j1 * j3
        a14 += j1 * j4
        a22 += j2 * j2
        a23 += j2 * j3
        a24 += j2 * j4
        a33 += j3 * j3
        a34 += j3 * j4
        a44 += j4 * j4
    A = np.empty((5, 5))
    A[0, 0], A[0, 1], A[0, 2], A[0, 3], A[0, 4] = a00, a01, a02, a03, a04
    A[1, 0], A[1, 1], A[1, 2], A[1, 3], A[1, 4] = a01, a11, a12, a13, a14
    A[2, 0], A[2, 1], A[2, 2], A[2, 3], A[2, 4] = a02, a12, a22, a23, a24
    A[3, 0], A[3, 1], A[3, 2], A[3, 3], A[3, 4] = a03, a13, a23, a33, a34
    A[4, 0], A[4, 1], A[4, 2], A[4, 3], A[4, 4] = a04, a14, a24, a34, a44
    return cost, A, np.array([g0, g1, g2, g3, g4])
