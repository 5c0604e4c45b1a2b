"""Compiled cells of the cylinder fit's residual-structure check: arc sector and axial slice of each inlier.

The arithmetic of :func:`~bushing_pin.scan.cylinder_checks._cells`' fast path, one pass for the coordinates and one
for the bins. For inlier ``x_i`` (m) in the fit's basis ``(e1, e2, d)`` from the axis point ``p``:

* ``(a_i, b_i) = ((x_i - p) . e1, (x_i - p) . e2)``, ``rho_i = max(sqrt(a_i^2 + b_i^2), 1e-300)``;
* the middle of the arc seen: ``(mc, ms)`` the means of ``(a_i, b_i) / rho_i``;
* the angle from it ``phi_i = atan2(b_i mc - a_i ms, a_i mc + b_i ms)`` (rad), binned into ``sectors`` equal
  parts of ``[min phi, max phi]`` (``min(trunc((phi - lo) / (hi - lo) k), k - 1)``, all 0 when ``hi <= lo``);
* the axial coordinate ``(x_i - p) . d`` (m) binned so into ``slices`` parts.

The same operations as the NumPy code (scalar dot products for the matrix-vector products, sequential sums for
the means): the angles agree to rounding, so the bins do, but for an angle within rounding of a bin's edge.
"""

from __future__ import annotations

import math

import numpy as np

from bushing_pin.jit import kernel


@kernel
def cells(P: np.ndarray, p: np.ndarray, B: np.ndarray, sectors: int, slices: int) -> tuple[np.ndarray, np.ndarray]:
    """Arc sector and axial slice of each point.

    Args:
        P: ``(m, 3)`` the inliers (m), ``m >= 1``.
        p: ``(3,)`` the axis point (m).
        B: ``(3, 3)`` rows ``e1, e2, d``: the fit's basis.
        sectors: arc sectors.
        slices: axial slices.

    Returns:
        ``(sector (m,), slice (m,))`` int64 bins.
    """
    m = P.shape[0]
    phi = np.empty(m)
    axial = np.empty(m)
    sc = ss = 0.0
    for i in range(m):
        y0, y1, y2 = P[i, 0] - p[0], P[i, 1] - p[1], P[i, 2] - p[2]
        a = y0 * B[0, 0] + y1 * B[0, 1] + y2 * B[0, 2]
        b = y0 * B[1, 0] + y1 * B[1, 1] + y2 * B[1, 2]
        axial[i] = y0 * B[2, 0] + y1 * B[2, 1] + y2 * B[2, 2]
        rho = max(math.sqrt(a * a + b * b), 1e-300)
        phi[i] = a  # the coordinates until the means are known
        sc += a / rho
        ss += b / rho
    mc, ms = sc / m, ss / m
    for i in range(m):
        y0, y1, y2 = P[i, 0] - p[0], P[i, 1] - p[1], P[i, 2] - p[2]
        a = phi[i]
        b = y0 * B[1, 0] + y1 * B[1, 1] + y2 * B[1, 2]
        phi[i] = math.atan2(b * mc - a * ms, a * mc + b * ms)
    out = np.empty((2, m), dtype=np.int64)

    def bins(x, k, row):  # cylinder_checks._bins: truncation of the non-negative (x - lo) / (hi - lo) k
        lo, hi = x.min(), x.max()
        for i in range(m):
            out[row, i] = 0 if hi <= lo else min(int((x[i] - lo) / (hi - lo) * k), k - 1)

    bins(phi, sectors, 0)
    bins(axial, slices, 1)
    return out[0].copy(), out[1].copy()
