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
    j0 = j1 = j2 = j3 = j4 = 0.0
    sw = 1.0
    inv_radius = 1.0 / max(abs(R), 1e-300)
    cost = 0.0
    X = np.empty((6, _BLOCK))  # one block's weighted rows: the sums in a second, short loop
    for start in range(0, n, _BLOCK):
        stop = min(start + _BLOCK, n)
        for i in range(start, stop):
            y0, y1, y2 = P[i, 0] - p[0], P[i, 1] - p[1], P[i, 2] - p[2]
            uu = B[0, 0] * y0 + B[0, 1] * y1 + B[0, 2] * y2
            vv = B[1, 0] * y0 + B[1, 1] * y1 + B[1, 2] * y2
            ww = B[2, 0] * y0 + B[2, 1] * y1 + B[2, 2] * y2
            if not rays:
                rho = math.sqrt(uu * uu + vv * vv)
                r = rho - R
                c = 1.0
                if jacobian:
                    q = -1.0 / max(rho, 1e-300)
                    j2 = uu * q
                    j3 = vv * q
                    j0 = ww * j2
                    j1 = ww * j3
                    j4 = -1.0
            else:
                x0, x1, x2 = D[i, 0], D[i, 1], D[i, 2]
                a1 = B[0, 0] * x0 + B[0, 1] * x1 + B[0, 2] * x2
                a2 = B[1, 0] * x0 + B[1, 1] * x1 + B[1, 2] * x2
                a3 = B[2, 0] * x0 + B[2, 1] * x1 + B[2, 2] * x2
                if figures:
                    rho = math.sqrt(uu * uu + vv * vv)
                    radial[i] = rho - R
                    face[i] = (uu * a1 + vv * a2) / max(rho, 1e-300)
                aa = a1 * a1 + a2 * a2
                bb = uu * a1 + vv * a2
                cc = uu * uu + vv * vv - R * R
                disc = bb * bb - aa * cc
                root = math.sqrt(abs(disc))
                miss = disc < 0.0
                if miss:  # the ray's closest approach to the axis
                    lam = -bb / max(aa, 1e-300)
                elif bb < 0.0:
                    den = root - bb
                    lam = cc / (den if den != 0.0 else 1e-300)
                else:
                    lam = -(bb + root) / max(aa, 1e-300)
                hu, hv, hw = uu + lam * a1, vv + lam * a2, ww + lam * a3
                r = -lam
                if miss:  # continuous at tangency: -lam + (distance - R) / MIN_COS
                    hrho = math.sqrt(hu * hu + hv * hv)
                    c = MIN_COS
                    r += (hrho - R) / MIN_COS
                    inv = 1.0 / max(hrho, 1e-300)
                else:  # on the surface: |(hu, hv)| = R and (hu, hv) . (a_1, a_2) = bb + lam aa = -root
                    c = max(root * inv_radius, MIN_COS)
                    inv = inv_radius
                if jacobian:  # d(-lam) = d(radial at the hit) / -(n . u), n . u < 0 at an entry; a miss the opposite
                    j4 = 1.0 / c
                    q = inv * j4
                    if miss:
                        q = -q
                        j4 = -j4
                    j2 = hu * q
                    j3 = hv * q
                    j0 = hw * j2
                    j1 = hw * j3
            res[i] = r
            cos[i] = c
            if weighted:
                sw = math.sqrt(w[i])
                r = r * sw
            cost += r * r
            if jacobian:
                if keep:
                    JT[0, i], JT[1, i], JT[2, i], JT[3, i], JT[4, i] = j0, j1, j2, j3, j4
                k = i - start
                X[0, k], X[1, k], X[2, k], X[3, k], X[4, k], X[5, k] = j0 * sw, j1 * sw, j2 * sw, j3 * sw, j4 * sw, r
        if jacobian:
            for k in range(stop - start):
                j0, j1, j2, j3, j4, r = X[0, k], X[1, k], X[2, k], X[3, k], X[4, k], X[5, k]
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
