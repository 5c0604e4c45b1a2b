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

The blocked products (:func:`normal_equations`, :func:`cylinder_residuals`) run a fused kernel that writes
into a reused per-thread workspace (the Monte Carlo's fast path); inside :func:`bushing_pin.fastpath.reference`
they run :func:`residual_and_jacobian` as before. The two agree to rounding.
"""

from __future__ import annotations

import threading

import numpy as np

from bushing_pin import fastpath

#: Smallest |n . u| used in the range Jacobian (grazing rays would blow it up).
MIN_COS = 0.1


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


_LOCAL = threading.local()
#: Rows of the fused kernel's workspace (:func:`_rows`).
_WORK_ROWS = 23


def _workspace(n: int) -> np.ndarray:
    """A ``(_WORK_ROWS, n)`` scratch array of this thread, reused from call to call.

    Fresh temporaries of a few thousand points each cost more in the allocator (pages mapped and returned)
    than the arithmetic on them; the kernel writes into these rows instead (at most :data:`CHUNK` points).
    """
    buf = getattr(_LOCAL, "buf", None)
    if buf is None or buf.size < _WORK_ROWS * n:
        buf = _LOCAL.buf = np.empty(_WORK_ROWS * max(n, 1024))
    return buf[: _WORK_ROWS * n].reshape(_WORK_ROWS, n)


def _rows(P, D, p, d, R, *, jacobian: bool, basis=None):
    """:func:`residual_and_jacobian` in rows: residuals ``(n,)``, ``J^T`` ``(5, n)`` or ``None``, ``|n . u|`` ``(n,)``.

    The same quantities in another order of operations (coordinates as ``(3, n)`` rows from one product,
    ``sqrt(u^2 + v^2)`` for the distance to the axis, reciprocals multiplied), written into this thread's
    workspace (:func:`_workspace`): they agree to rounding, and the returned arrays are views of the
    workspace, valid until the next call.
    """
    res, cos, miss = _residual_rows(P, D, p, d, R, basis)
    return res, _jacobian_rows(len(P), D is None, miss) if jacobian else None, cos


def _jacobian_rows(n: int, radial: bool, miss: np.ndarray | None) -> np.ndarray:
    """``J^T`` ``(5, n)`` of the residuals :func:`_residual_rows` just left in the workspace (no call between)."""
    W = _workspace(n)
    return _radial_jacobian_rows(W) if radial else _range_jacobian_rows(W, miss)


def _residual_rows(P, D, p, d, R, basis):
    """Residuals ``(n,)``, ``|n . u|`` ``(n,)`` and the missing rays' mask (``None``: none miss) into the workspace."""
    e1, e2 = perp_basis(d) if basis is None else basis
    BT = np.array([e1, e2, d])
    n = len(P)
    W = _workspace(n)
    X, Y = W[20:23], W[0:3]
    np.subtract(P.T, p[:, None], out=X)
    np.matmul(BT, X, out=Y)  # (3, n): u, v, w
    uu, vv = Y[0], Y[1]
    if D is None:
        rho, tmp, res, cos = W[3], W[4], W[5], W[6]
        np.multiply(uu, uu, out=rho)
        np.multiply(vv, vv, out=tmp)
        rho += tmp
        np.sqrt(rho, out=rho)
        np.subtract(rho, R, out=res)
        cos.fill(1.0)
        return res, cos, None
    Ad = W[3:6]
    np.matmul(BT, D.T, out=Ad)  # the rays in the same basis
    a1, a2 = Ad[0], Ad[1]
    aa, bb, cc, disc, root, t1, t2 = W[6], W[7], W[8], W[9], W[10], W[11], W[12]
    np.multiply(a1, a1, out=aa)
    np.multiply(a2, a2, out=t1)
    aa += t1
    np.multiply(uu, a1, out=bb)
    np.multiply(vv, a2, out=t1)
    bb += t1
    np.multiply(uu, uu, out=cc)
    np.multiply(vv, vv, out=t1)
    cc += t1
    cc -= R * R
    np.multiply(bb, bb, out=disc)
    np.multiply(aa, cc, out=t1)
    disc -= t1
    np.abs(disc, out=root)
    np.sqrt(root, out=root)
    # entry root lam = (-bb - root) / aa, written without cancellation: -cc / (bb - root) when bb < 0
    den, lam = t1, t2
    np.subtract(root, bb, out=den)
    den[den == 0.0] = 1e-300
    with np.errstate(divide="ignore", invalid="ignore"):
        np.divide(cc, den, out=den)
        np.add(bb, root, out=lam)
        np.negative(lam, out=lam)
        np.maximum(aa, 1e-300, out=root)
        np.divide(lam, root, out=lam)
    np.copyto(lam, den, where=bb < 0.0)
    miss = disc < 0.0
    any_miss = bool(miss.any())
    if any_miss:  # the ray's closest approach to the axis
        lam[miss] = -bb[miss] / np.maximum(aa[miss], 1e-300)
    H = W[6:9]  # the entry points (3, n)
    np.multiply(Ad, lam, out=H)
    H += Y
    hu, hv = H[0], H[1]
    hrho, inv, cos, res = W[9], W[10], W[11], W[13]
    np.multiply(hu, hu, out=hrho)
    np.multiply(hv, hv, out=inv)
    hrho += inv
    np.sqrt(hrho, out=hrho)
    np.maximum(hrho, 1e-300, out=inv)
    np.divide(1.0, inv, out=inv)
    np.multiply(hu, a1, out=cos)
    np.multiply(hv, a2, out=res)
    cos += res
    cos *= inv
    np.abs(cos, out=cos)
    np.maximum(cos, MIN_COS, out=cos)
    np.negative(lam, out=res)
    if any_miss:  # continuous at tangency: -lam + (distance - R) / MIN_COS
        cos[miss] = MIN_COS
        res[miss] += (hrho[miss] - R) / MIN_COS
    return res, cos, (miss if any_miss else None)


def _radial_jacobian_rows(W: np.ndarray) -> np.ndarray:
    """The radial ``J^T`` ``(5, n)`` from the workspace :func:`_rows` left (its coordinates and distances)."""
    uu, vv, ww, rho, q = W[0], W[1], W[2], W[3], W[4]
    np.maximum(rho, 1e-300, out=q)
    np.divide(-1.0, q, out=q)
    J = W[7:12]
    np.multiply(uu, q, out=J[2])
    np.multiply(vv, q, out=J[3])
    np.multiply(ww, J[2], out=J[0])
    np.multiply(ww, J[3], out=J[1])
    J[4] = -1.0
    return J


def _range_jacobian_rows(W: np.ndarray, miss: np.ndarray | None) -> np.ndarray:
    """The range ``J^T`` ``(5, n)`` from the workspace :func:`_rows` left (entry points, ``1 / rho``, ``|n . u|``)."""
    hu, hv, hw, q, cos = W[6], W[7], W[8], W[10], W[11]
    q /= cos  # d(-lam) = d(radial at the hit) / -(n . u) with n . u < 0 at an entry; a miss the opposite sign
    if miss is not None:
        q[miss] *= -1.0
    J = W[14:19]
    np.multiply(hu, q, out=J[2])
    np.multiply(hv, q, out=J[3])
    np.multiply(hw, J[2], out=J[0])
    np.multiply(hw, J[3], out=J[1])
    np.divide(1.0, cos, out=J[4])
    if miss is not None:
        J[4, miss] *= -1.0
    return J


#: Points per block of the chunked products (memory of the fit: a few blocks of this many points
#: beside the cloud itself, whatever its size).
CHUNK = 1 << 16


def cylinder_residuals(P: np.ndarray, D: np.ndarray | None, p: np.ndarray, d: np.ndarray, R: float):
    """Residuals ``(n,)`` and ``|n . u|`` at the hit ``(n,)`` of :func:`residual_and_jacobian`, in blocks."""
    n = len(P)
    res, cos = np.empty(n), np.empty(n)
    fast = fastpath.fast()
    for a in range(0, n, CHUNK):
        b = min(a + CHUNK, n)
        if fast:
            r, _, c = _rows(P[a:b], None if D is None else D[a:b], p, d, R, jacobian=False)
        else:
            r, _, c, _ = residual_and_jacobian(P[a:b], None if D is None else D[a:b], p, d, R)
        res[a:b], cos[a:b] = r, c
    return res, cos


def normal_equations(P: np.ndarray, D: np.ndarray | None, w: np.ndarray | None, p: np.ndarray, d: np.ndarray, R: float):
    """Weighted cost ``sum w r^2``, ``J^T W J`` ``(5, 5)``, ``J^T W r`` ``(5,)`` and the basis, in blocks.

    The same figures as from :func:`residual_and_jacobian` on all points, with memory for one block of
    :data:`CHUNK` points (a 10 M point cloud needs no ``(N, 5)`` Jacobian).
    """
    n = len(P)
    cost, A, g = 0.0, np.zeros((5, 5)), np.zeros(5)
    basis = perp_basis(d)
    if fastpath.fast():  # the Jacobian's rows (5, n) fused with the products
        for a in range(0, n, CHUNK):
            b = min(a + CHUNK, n)
            r, J, _ = _rows(P[a:b], None if D is None else D[a:b], p, d, R, jacobian=True, basis=basis)
            assert J is not None
            if w is not None:  # in place: the workspace's rows
                sw = _workspace(b - a)[19]
                np.sqrt(w[a:b], out=sw)
                r *= sw
                J *= sw
            cost += float(r @ r)
            A += J @ J.T
            g += J @ r
        return cost, A, g, basis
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

    :func:`cylinder_residuals` without rays and with them, in one pass of the fused kernel on the fast path (the
    distance to the axis from the coordinates the range kernel leaves in the workspace: the same operations,
    the same figures).
    """
    return ray_figures(P, D, p, d, R)[:2]


def ray_figures(P: np.ndarray, D: np.ndarray, p: np.ndarray, d: np.ndarray, R: float):
    """:func:`radial_and_entry_cos` and :func:`facing` ``(n,)`` (``n . u`` at each point's foot), in blocks.

    On the fast path the facing comes from the same pass, ``(u a_1 + v a_2) / rho`` in the local basis (the
    rays' components the range kernel leaves in the workspace): :func:`facing` to rounding.
    """
    if not fastpath.fast():
        radial, cos = cylinder_residuals(P, None, p, d, R)[0], cylinder_residuals(P, D, p, d, R)[1]
        return radial, cos, facing_blocks(P, D, p, d)
    n = len(P)
    radial, cos, face = np.empty(n), np.empty(n), np.empty(n)
    basis = perp_basis(d)
    for a in range(0, n, CHUNK):
        b = min(a + CHUNK, n)
        _, c, _ = _residual_rows(P[a:b], D[a:b], p, d, R, basis)
        cos[a:b] = c
        W = _workspace(b - a)
        # W[0:2]: the points' u, v; W[3:5]: the rays' (untouched by the rest of the range kernel)
        rho, tmp, f = radial[a:b], W[12], face[a:b]
        np.multiply(W[0], W[0], out=rho)
        np.multiply(W[1], W[1], out=tmp)
        rho += tmp
        np.sqrt(rho, out=rho)
        np.multiply(W[0], W[3], out=f)
        np.multiply(W[1], W[4], out=tmp)
        f += tmp
        np.maximum(rho, 1e-300, out=tmp)
        f /= tmp
        rho -= R
    return radial, cos, face


def staged_normal_equations(
    P: np.ndarray, D: np.ndarray | None, w: np.ndarray | None, p, d, R: float, *, keep_rows: bool = False
):
    """``(cost, finish)``: the cost of :func:`normal_equations` now, ``finish()`` its whole tuple.

    A trial step of Levenberg-Marquardt that does not lower the cost needs no Jacobian: on the fast path
    with one block the residuals stay in the workspace and ``finish`` derives ``J^T W J`` and ``J^T W r``
    from them (the same operations as :func:`normal_equations`: the same figures, bit for bit). ``finish``
    must run before any other evaluation of this thread's workspace. With ``keep_rows`` ``finish`` returns a
    fifth item, copies of the unweighted residuals ``(n,)`` and ``J^T`` ``(5, n)`` for
    :func:`weighted_normal_equations` (``None`` off the fast path or for several blocks).
    """
    n = len(P)
    if not fastpath.fast() or n > CHUNK:
        out = normal_equations(P, D, w, p, d, R)
        return out[0], (lambda: (*out, None)) if keep_rows else (lambda: out)
    basis = perp_basis(d)
    r, _, miss = _residual_rows(P, D, p, d, R, basis)
    r_u = r.copy() if keep_rows else None
    sw = None
    if w is not None:
        sw = _workspace(n)[19]
        np.sqrt(w, out=sw)
        r *= sw
    cost = 0.0 + float(r @ r)

    def finish():
        J = _jacobian_rows(n, D is None, miss)
        J_u = J.copy() if keep_rows else None
        if sw is not None:
            J *= sw
        out = (cost, np.zeros((5, 5)) + J @ J.T, np.zeros(5) + J @ r, basis)
        return (*out, (r_u, J_u)) if keep_rows else out

    return cost, finish


def weighted_normal_equations(r: np.ndarray, JT: np.ndarray, w: np.ndarray | None, basis):
    """:func:`normal_equations` from the unweighted residuals ``(n,)`` and ``J^T`` ``(5, n)`` of one block.

    The same operations as its fast path (the same figures, bit for bit): new weights on rows already evaluated.
    """
    if w is not None:
        sw = np.sqrt(w)
        r, JT = r * sw, JT * sw
    return 0.0 + float(r @ r), np.zeros((5, 5)) + JT @ JT.T, np.zeros(5) + JT @ r, basis


def facing_blocks(points: np.ndarray, rays: np.ndarray, p: np.ndarray, d: np.ndarray) -> np.ndarray:
    """:func:`facing` in blocks of :data:`CHUNK` points."""
    out = np.empty(len(points))
    for a in range(0, len(points), CHUNK):
        b = min(a + CHUNK, len(points))
        out[a:b] = facing(points[a:b], rays[a:b], p, d)
    return out
