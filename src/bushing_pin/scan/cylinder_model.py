"""Geometry of the cylinder fit: minimal parameterisation, residuals and their Jacobians.

A cylinder is an axis point ``p`` (m), a unit direction ``d`` and a radius ``R`` (m). Each
iteration linearises about the current estimate in 5 parameters: two tilts of ``d`` towards the
unit vectors ``e1, e2`` normal to it (rad), two shifts of ``p`` along ``e1, e2`` (m) and the
radius (m); :func:`apply_step` moves the estimate and re-quotes the point at a reference point
(the cloud centroid), so the parameterisation never degenerates.

Residuals (m):

* **radial**: ``rho - R`` with ``rho = |(x - p) x d|``, the orthogonal distance to the surface
  (never ``rho^2 - R^2``, whose minimiser is biased on partial arcs);
* **range** (a point measured along a known ray ``u``): minus the signed distance along the ray
  from the point to the ray's entry into the cylinder, the quantity a range sensor gets wrong;
  its Jacobian is the radial one at the entry point divided by ``n . u`` (``n`` the outward normal).
  A ray that misses the current cylinder continues the residual from the touching ray
  (``-lam`` at the closest approach plus the radial gap divided by :data:`MIN_COS`), so the cost
  has no jump where a grazing ray starts to miss.

The products (:func:`normal_equations`, :func:`cylinder_residuals`, :func:`ray_figures`) run one compiled pass
over the points (:mod:`bushing_pin.scan.cylinder_jit`, the Monte Carlo's fast path); inside
:func:`bushing_pin.fastpath.reference` they run :func:`residual_and_jacobian` in blocks as before. The two agree
to rounding.
"""

from __future__ import annotations

import numpy as np

from bushing_pin import fastpath
from bushing_pin.scan import cylinder_jit
from bushing_pin.scan.cylinder_jit import evaluate

#: Smallest |n . u| used in the range Jacobian (grazing rays would blow it up).
MIN_COS = cylinder_jit.MIN_COS


def perp_basis(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing ``d`` to a right-handed orthonormal basis ``(e1, e2, d)``."""
    x, y, z = float(d[0]), float(d[1]), float(d[2])
    e1 = np.array([0.0, z, -y]) if abs(x) < 0.9 else np.array([-z, 0.0, x])  # d x e_x, or d x e_y
    e1 /= np.linalg.norm(e1)
    a, b, c = e1
    return e1, np.array([y * c - z * b, z * a - x * c, x * b - y * a])


def local_coordinates(points: np.ndarray, p: np.ndarray, d: np.ndarray, e1: np.ndarray, e2: np.ndarray):
    """``(u, v, w, rho)``: coordinates of ``points`` along ``e1, e2, d`` from ``p`` and the distance to the axis."""
    y = points - p
    uu, vv, ww = y @ e1, y @ e2, y @ d
    return uu, vv, ww, np.sqrt(uu * uu + vv * vv)


def radial_jacobian(uu: np.ndarray, vv: np.ndarray, ww: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """d(rho - R)/d(tilt1, tilt2, shift1, shift2, R) at zero perturbation, ``(N, 5)``."""
    inv = 1.0 / np.maximum(rho, 1e-300)
    J = np.empty((len(uu), 5))
    np.multiply(uu, -inv, out=J[:, 2])
    np.multiply(vv, -inv, out=J[:, 3])
    np.multiply(ww, J[:, 2], out=J[:, 0])
    np.multiply(ww, J[:, 3], out=J[:, 1])
    J[:, 4] = -1.0
    return J


def apply_step(p: np.ndarray, d: np.ndarray, e1: np.ndarray, e2: np.ndarray, step: np.ndarray, ref: np.ndarray):
    """Move ``(p, d)`` by a 5-parameter step; the new point is the foot of ``ref`` on the new axis."""
    d_new = d + step[0] * e1 + step[1] * e2
    d_new = d_new / np.linalg.norm(d_new)
    p_new = p + step[2] * e1 + step[3] * e2
    return p_new + ((ref - p_new) @ d_new) * d_new, d_new


def facing(points: np.ndarray, rays: np.ndarray, p: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``(N,)`` ``n . u``: the outward surface normal at each point's foot dotted with its ray.

    Negative where the ray meets the surface from outside (a first hit); positive where it arrives
    from inside the cylinder, i.e. the point was seen through an opening (an inner wall) and
    contradicts the first-hit model of a closed cylinder.
    """
    y = points - p
    radial = y - np.outer(y @ d, d)
    n = radial / np.maximum(np.linalg.norm(radial, axis=1, keepdims=True), 1e-300)
    return np.einsum("ij,ij->i", n, rays)


def residual_and_jacobian(P: np.ndarray, D: np.ndarray | None, p: np.ndarray, d: np.ndarray, R: float):
    """Residuals ``(n,)``, Jacobian ``(n, 5)``, ``|n . u|`` at the hit ``(n,)`` and the basis ``(e1, e2)``.

    Without rays (``D is None``): the radial residual (``|n . u|`` is all ones). With rays: the range
    residual along each ray to its entry into the current cylinder, continued past tangency for a
    ray that misses (module docstring).
    """
    e1, e2 = perp_basis(d)
    B = np.vstack([e1, e2, d]).T
    Y = (P - p) @ B
    uu, vv, ww = Y[:, 0], Y[:, 1], Y[:, 2]
    if D is None:
        rho = np.hypot(uu, vv)
        return rho - R, radial_jacobian(uu, vv, ww, rho), np.ones(len(P)), (e1, e2)
    A = D @ B
    a1, a2, a3 = A[:, 0], A[:, 1], A[:, 2]
    aa = a1 * a1 + a2 * a2
    bb = uu * a1 + vv * a2
    cc = uu * uu + vv * vv - R * R
    disc = bb * bb - aa * cc
    hit = disc >= 0.0
    root = np.sqrt(np.abs(disc))
    # entry root lam = (-bb - root) / aa, written without cancellation: -cc / (bb - root) when bb < 0
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(
            bb < 0.0, cc / np.where(root - bb == 0.0, 1e-300, root - bb), -(bb + root) / np.maximum(aa, 1e-300)
        )
    miss = ~hit
    # a miss: the ray's closest approach to the axis (where it would touch a cylinder of that radius)
    lam[miss] = -bb[miss] / np.maximum(aa[miss], 1e-300)
    hu, hv, hw = uu + lam * a1, vv + lam * a2, ww + lam * a3
    hrho = np.hypot(hu, hv)
    ndotu = (hu * a1 + hv * a2) / np.maximum(hrho, 1e-300)
    cos = np.maximum(np.abs(ndotu), MIN_COS)
    cos[miss] = MIN_COS
    res = -lam
    J = radial_jacobian(hu, hv, hw, hrho)
    J /= -cos[:, None]  # d(-lam) = d(radial at the hit) / -(n . u) with n . u < 0 at an entry
    if miss.any():  # continuous at tangency: -lam + (distance - R) / MIN_COS, 0 extra at the touching radius
        res[miss] += (hrho[miss] - R) / MIN_COS
        J[miss] *= -1.0
    return res, J, cos, (e1, e2)


_NO_RAYS, _NO_WEIGHTS, _NO_ROWS = np.empty((0, 3)), np.empty(0), np.empty((5, 0))


def _kernel_inputs(P, D, w, p, d, basis) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`~bushing_pin.scan.cylinder_jit.evaluate`'s array inputs: contiguous float64, empty for ``None``."""
    e1, e2 = basis
    return (
        np.ascontiguousarray(P, dtype=float),
        _NO_RAYS if D is None else np.ascontiguousarray(D, dtype=float),
        _NO_WEIGHTS if w is None else np.ascontiguousarray(w, dtype=float),
        np.ascontiguousarray(p, dtype=float),
        np.array([e1, e2, d], dtype=float),
    )


def _sums(P, D, w, p, d, R, basis, keep: bool):
    """The compiled pass: ``(cost, A, g, r (n,), J^T (5, n) or None)``, the rows unweighted."""
    n = len(P)
    r, cos = np.empty(n), np.empty(n)
    JT = np.empty((5, n)) if keep else _NO_ROWS
    cost, A, g = evaluate(
        *_kernel_inputs(P, D, w, p, d, basis), float(R), True, keep, False, r, cos, JT, _NO_WEIGHTS, _NO_WEIGHTS
    )
    return float(cost), A, g, r, (JT if keep else None)


#: Points per block of the reference's chunked products (memory of the fit: a few blocks of this many points
#: beside the cloud itself, whatever its size; the compiled pass needs none).
CHUNK = 1 << 16


def cylinder_residuals(P: np.ndarray, D: np.ndarray | None, p: np.ndarray, d: np.ndarray, R: float):
    """Residuals ``(n,)`` and ``|n . u|`` at the hit ``(n,)`` of :func:`residual_and_jacobian`, in blocks."""
    n = len(P)
    res, cos = np.empty(n), np.empty(n)
    if fastpath.fast():
        inputs = _kernel_inputs(P, D, None, p, d, perp_basis(d))
        evaluate(*inputs, float(R), False, False, False, res, cos, _NO_ROWS, _NO_WEIGHTS, _NO_WEIGHTS)
        return res, cos
    for a in range(0, n, CHUNK):
        b = min(a + CHUNK, n)
        r, _, c, _ = residual_and_jacobian(P[a:b], None if D is None else D[a:b], p, d, R)
        res[a:b], cos[a:b] = r, c
    return res, cos


def normal_equations(P: np.ndarray, D: np.ndarray | None, w: np.ndarray | None, p: np.ndarray, d: np.ndarray, R: float):
    """Weighted cost ``sum w r^2``, ``J^T W J`` ``(5, 5)``, ``J^T W r`` ``(5,)`` and the basis.

    The same figures as from :func:`residual_and_jacobian` on all points, with memory for one block of
    :data:`CHUNK` points (a 10 M point cloud needs no ``(N, 5)`` Jacobian); on the fast path one compiled pass
    over the points (:func:`~bushing_pin.scan.cylinder_jit.evaluate`: no Jacobian stored at all).
    """
    basis = perp_basis(d)
    if fastpath.fast():
        return (*_sums(P, D, w, p, d, R, basis, False)[:3], basis)
    n = len(P)
    cost, A, g = 0.0, np.zeros((5, 5)), np.zeros(5)
    for a in range(0, n, CHUNK):
        b = min(a + CHUNK, n)
        r, J, _, basis = residual_and_jacobian(P[a:b], None if D is None else D[a:b], p, d, R)
        if w is not None:
            sw = np.sqrt(w[a:b])
            r, J = r * sw, J * sw[:, None]
        cost += float(r @ r)
        A += J.T @ J
        g += J.T @ r
    return cost, A, g, basis


def radial_and_entry_cos(P: np.ndarray, D: np.ndarray, p: np.ndarray, d: np.ndarray, R: float):
    """The radial residuals ``(n,)`` and the rays' ``|n . u|`` at their entries ``(n,)``, in blocks.

    :func:`cylinder_residuals` without rays and with them, in one compiled pass on the fast path (the same
    operations, the same figures).
    """
    return ray_figures(P, D, p, d, R)[:2]


def ray_figures(P: np.ndarray, D: np.ndarray, p: np.ndarray, d: np.ndarray, R: float):
    """:func:`radial_and_entry_cos` and :func:`facing` ``(n,)`` (``n . u`` at each point's foot).

    On the fast path the facing comes from the same pass, ``(u a_1 + v a_2) / rho`` in the local basis:
    :func:`facing` to rounding.
    """
    if not fastpath.fast():
        radial, cos = cylinder_residuals(P, None, p, d, R)[0], cylinder_residuals(P, D, p, d, R)[1]
        return radial, cos, facing_blocks(P, D, p, d)
    n = len(P)
    res, radial, cos, face = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    inputs = _kernel_inputs(P, D, None, p, d, perp_basis(d))
    evaluate(*inputs, float(R), False, False, True, res, cos, _NO_ROWS, radial, face)
    return radial, cos, face


def staged_normal_equations(
    P: np.ndarray, D: np.ndarray | None, w: np.ndarray | None, p, d, R: float, *, keep_rows: bool = False
):
    """``(cost, finish)``: the cost of :func:`normal_equations` now, ``finish()`` its whole tuple.

    The reference's Levenberg-Marquardt trial step (the fast path's is
    :meth:`~bushing_pin.scan.cylinder_lm.Lm.run`'s compiled loop). With ``keep_rows`` ``finish`` returns a fifth
    item, ``None`` (the reference keeps no rows).
    """
    out = normal_equations(P, D, w, p, d, R)
    return out[0], (lambda: (*out, None)) if keep_rows else (lambda: out)


def facing_blocks(points: np.ndarray, rays: np.ndarray, p: np.ndarray, d: np.ndarray) -> np.ndarray:
    """:func:`facing` in blocks of :data:`CHUNK` points."""
    out = np.empty(len(points))
    for a in range(0, len(points), CHUNK):
        b = min(a + CHUNK, len(points))
        out[a:b] = facing(points[a:b], rays[a:b], p, d)
    return out
