"""Compiled Levenberg-Marquardt step of the cylinder fit: the damped solve, the move and the new basis.

One call per trial step of :meth:`~bushing_pin.scan.cylinder_lm.Lm.run` on the fast path (outside
:func:`bushing_pin.fastpath.reference`), in place of ``np.linalg.solve``,
:func:`~bushing_pin.scan.cylinder_model.apply_step` and :func:`~bushing_pin.scan.cylinder_model.perp_basis`:

* the damped normal equations ``(A + lam diag(a)) s = -g``, ``a_k = max(A_kk, 1e-300)``, solved by Gaussian
  elimination with partial pivoting (LAPACK ``gesv``'s method; the two agree to rounding; an exactly zero pivot
  is a singular matrix, as ``gesv`` says);
* the move (5 parameters: tilts of ``d`` towards ``e1, e2`` (rad), shifts of ``p`` along them (m), radius (m)):
  ``d' = (d + s_0 e1 + s_1 e2) / |.|``, ``p'' = p + s_2 e1 + s_3 e2``, ``p' = p'' + ((ref - p'') . d') d'``,
  ``R' = R + s_4``;
* the basis of ``d'`` (:func:`~bushing_pin.scan.cylinder_model.perp_basis`): ``e1 = (0, z, -y)`` if ``|x| < 0.9``
  else ``(-z, 0, x)``, normalised, ``e2 = d' x e1``, as the rows ``(e1, e2, d')`` the residual pass takes.

Every operation is the NumPy code's, in the order written; the 3-vector norms are ``sqrt`` of sequential sums.
"""

from __future__ import annotations

import math

import numpy as np

from bushing_pin.jit import kernel


@kernel
def basis_rows(d: np.ndarray) -> np.ndarray:
    """The rows ``(e1, e2, d)`` ``(3, 3)`` of :func:`~bushing_pin.scan.cylinder_model.perp_basis`.

    Args:
        d: ``(3,)`` unit axis direction.

    Returns:
        ``(3, 3)`` the rows ``e1, e2, d``.
    """
    B = np.empty((3, 3))
    x, y, z = d[0], d[1], d[2]
    if abs(x) < 0.9:
        a, b, c = 0.0, z, -y
    else:
        a, b, c = -z, 0.0, x
    nrm = math.sqrt(a * a + b * b + c * c)
    a, b, c = a / nrm, b / nrm, c / nrm
    B[0, 0], B[0, 1], B[0, 2] = a, b, c
    B[1, 0], B[1, 1], B[1, 2] = y * c - z * b, z * a - x * c, x * b - y * a
    B[2, 0], B[2, 1], B[2, 2] = x, y, z
    return B


@kernel
def damped_step(
    A: np.ndarray, g: np.ndarray, lam: float, p: np.ndarray, B: np.ndarray, R: float, ref: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, int]:
    """One Levenberg-Marquardt trial step from ``(p, d, R)``.

    Args:
        A: ``(5, 5)`` ``J^T W J``.
        g: ``(5,)`` ``J^T W r``.
        lam: the damping (relative to the diagonal).
        p: ``(3,)`` axis point (m).
        B: ``(3, 3)`` rows ``e1, e2, d``: the basis of the linearisation.
        R: radius (m).
        ref: ``(3,)`` the point the new axis point is quoted at (m).

    Returns:
        ``(p' (3,), B' (3, 3), R', step (5,), status)``: the moved cylinder, its basis rows ``(e1', e2', d')`` and
        the step; ``status`` 0, or 1 (a singular damped matrix: nothing else is computed), or 2 (a non-finite step).
    """
    M = np.empty((5, 6))
    for i in range(5):
        for j in range(5):
            M[i, j] = A[i, j]
        M[i, i] = A[i, i] + lam * max(A[i, i], 1e-300)
        M[i, 5] = g[i]
    for k in range(5):  # elimination with partial pivoting
        piv = k
        big = abs(M[k, k])
        for i in range(k + 1, 5):
            if abs(M[i, k]) > big:
                piv, big = i, abs(M[i, k])
        if big == 0.0:
            return p.copy(), B.copy(), R, np.zeros(5), 1
        if piv != k:
            for j in range(k, 6):
                M[k, j], M[piv, j] = M[piv, j], M[k, j]
        for i in range(k + 1, 5):
            f = M[i, k] / M[k, k]
            for j in range(k + 1, 6):
                M[i, j] -= f * M[k, j]
    step = np.empty(5)
    for k in range(4, -1, -1):
        s = M[k, 5]
        for j in range(k + 1, 5):
            s -= M[k, j] * step[j]
        step[k] = s / M[k, k]
    for k in range(5):
        step[k] = -step[k]
    status = 0
    for k in range(5):
        if not math.isfinite(step[k]):
            status = 2
    if status:
        return p.copy(), B.copy(), R, step, status
    d = np.empty(3)
    q = np.empty(3)
    for i in range(3):
        d[i] = B[2, i] + step[0] * B[0, i] + step[1] * B[1, i]
        q[i] = p[i] + step[2] * B[0, i] + step[3] * B[1, i]
    nrm = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    for i in range(3):
        d[i] = d[i] / nrm
    t = (ref[0] - q[0]) * d[0] + (ref[1] - q[1]) * d[1] + (ref[2] - q[2]) * d[2]
    for i in range(3):
        q[i] = q[i] + t * d[i]
    E = basis_rows(d)
    return q, E, R + step[4], step, 0
