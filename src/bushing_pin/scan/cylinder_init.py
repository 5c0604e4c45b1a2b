"""Global start of the cylinder fit: candidate cylinders from several axes, without sensor normals.

Candidate axes (all on an even subsample of at most :data:`INIT_POINTS` points):

* the three principal axes of the cloud (a long cylinder's axis is the first; a short, wide one's
  the last);
* the principal direction of estimated surface normals (PCA normals of local neighbourhoods, k
  nearest neighbours): every normal of a cylinder is perpendicular to the axis, so the axis is the
  eigenvector of ``sum n n^T`` with the smallest eigenvalue. Works on short cylinders seen from one
  side (a mug, a can), where the principal axes say little;
* a RANSAC over the normals: the cross product of two normals is an axis candidate; the ones most
  normals are perpendicular to (within 3 deg) win. Robust to the outliers' and the edges' normals;
* a coarse set of directions on the half sphere (:data:`GRID_DIRECTIONS`, in the cloud's principal
  frame): profile data (a line profiler's lines, far apart) has no surface neighbourhoods, so its
  normals may say nothing; the grid leaves no axis more than ~10 deg from a candidate;
* the caller's axis (the scene's bushing axis) when given.

For each candidate the points are projected on the plane normal to it and a circle is fitted
robustly (:func:`fit_circle_2d`: least quantile of squares over 3-point circles, then reweighted
algebraic and geometric fits); the candidate's score is the :data:`SCORE_QUANTILE` quantile of the
absolute residuals (m), the least-quantile-of-squares cost, which no fraction of gross outliers
below a quarter can drive. The
residual is not divided by the radius: seen along a wrong axis a short partial arc projects to a
flat curve, whose circle is huge and whose residual *relative to that radius* is small (a real
Kinect can: 1.6 m "radius" at 0.025 against the true axis's 0.057), while in metres the true axis
is 3x better (2.0 vs 5.8 mm). :func:`candidate_starts` returns the best few distinct candidates;
the fit refines each and keeps the one of least robust cost.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from bushing_pin import fastpath
from bushing_pin.errors import DegenerateInput
from bushing_pin.order_statistics import partition_median, partition_quantile
from bushing_pin.scan.cylinder_circle_jit import fit_circle
from bushing_pin.scan.cylinder_model import perp_basis

_MAD_TO_SIGMA = 1.4826
#: Quantile of the absolute residuals that scores a candidate (least quantile of squares): the median
#: would let a cylinder through two of three profiles beat the true one (a third of the points
#: "outliers"); at 0.75 up to a quarter may be gross (real scans: 12-16 % trimmed).
SCORE_QUANTILE = 0.75
#: Points used by the initialisation (an even subsample of larger clouds).
INIT_POINTS = 1500
#: Neighbours per local plane of the normal estimate.
NORMAL_NEIGHBOURS = 12
#: Directions of the coarse half-sphere set of candidate axes (spacing about 10 deg).
GRID_DIRECTIONS = 120
#: 3-point circles tried per candidate axis by the least-quantile-of-squares circle fit.
CIRCLE_SAMPLES = 24
#: Points of the coarse scoring of every candidate axis, and the axes it passes on to the full circle fit.
COARSE_POINTS, REFINED = 300, 12
#: Candidates handed to the refinement (distinct by more than :data:`DISTINCT_DEG`).
KEEP = 4
DISTINCT_DEG = 5.0

_NO_SAMPLES = np.empty((0, 3), dtype=np.int64)


def _circle_lmeds(uv: np.ndarray, rng: np.random.Generator, samples: int) -> tuple[np.ndarray, float] | None:
    """Least quantile of squares over circles through 3 random points: ``(centre, radius)`` or ``None``."""
    n = len(uv)
    idx = rng.integers(0, n, size=(samples, 3))
    a, b, c = uv[idx[:, 0]], uv[idx[:, 1]], uv[idx[:, 2]]
    ab, ac = b - a, c - a
    det = 2.0 * (ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0])
    ok = np.abs(det) > 1e-12 * np.maximum(np.sum(ab * ab, axis=1), 1e-300)
    if not ok.any():
        return None
    a, ab, ac, det = a[ok], ab[ok], ac[ok], det[ok]
    sab, sac = np.sum(ab * ab, axis=1), np.sum(ac * ac, axis=1)
    cx = (ac[:, 1] * sab - ab[:, 1] * sac) / det
    cy = (ab[:, 0] * sac - ac[:, 0] * sab) / det
    centres = a + np.column_stack([cx, cy])
    radii = np.hypot(cx, cy)
    res = np.abs(np.hypot(uv[None, :, 0] - centres[:, 0:1], uv[None, :, 1] - centres[:, 1:2]) - radii[:, None])
    best = int(np.argmin(partition_quantile(res, SCORE_QUANTILE)))
    return centres[best], float(radii[best])


def fit_circle_2d(
    uv: np.ndarray, iters: int = 8, rng: np.random.Generator | None = None, samples: int = CIRCLE_SAMPLES
) -> tuple[np.ndarray, float, np.ndarray]:
    """Robust circle fit in 2-D: the best of Kasa and a least-quantile-of-squares start, then reweighted fits.

    Returns centre ``(2,)``, radius, and the ``(N,)`` residuals of all points (m).
    """
    return _scored_circle(uv, iters, rng, samples)[:3]


def _scored_circle(
    uv: np.ndarray, iters: int, rng: np.random.Generator | None, samples: int
) -> tuple[np.ndarray, float, np.ndarray, float]:
    """:func:`fit_circle_2d` and the :data:`SCORE_QUANTILE` quantile of its absolute residuals (m).

    On the fast path one compiled call (:func:`~bushing_pin.scan.cylinder_circle_jit.fit_circle`) on the same
    draws of ``rng``; where it declines (a non-finite residual) the reference from the same generator state.
    """
    if fastpath.fast():
        u, v = np.ascontiguousarray(uv[:, 0], dtype=float), np.ascontiguousarray(uv[:, 1], dtype=float)
        state = None
        idx = _NO_SAMPLES
        if rng is not None and len(uv) >= 3:
            state = rng.bit_generator.state
            idx = rng.integers(0, len(uv), size=(samples, 3))
        c, r, score, res, done = fit_circle(u, v, idx, int(iters), SCORE_QUANTILE)
        if done:
            return c, abs(float(r)), res, float(score)
        if rng is not None and state is not None:
            rng.bit_generator.state = state  # the reference draws the same samples
    c, r, res = _fit_circle_reference(uv, iters, rng, samples)
    return c, r, res, float(partition_quantile(np.abs(res), SCORE_QUANTILE))


def _fit_circle_reference(
    uv: np.ndarray, iters: int, rng: np.random.Generator | None, samples: int
) -> tuple[np.ndarray, float, np.ndarray]:
    """:func:`fit_circle_2d`'s reference arithmetic (NumPy)."""
    u, v = uv[:, 0], uv[:, 1]
    A = np.column_stack([u, v, np.ones_like(u)])
    sol, *_ = np.linalg.lstsq(A, u * u + v * v, rcond=None)
    c = 0.5 * sol[:2]
    r = float(np.sqrt(max(sol[2] + c @ c, 1e-300)))
    starts = [(c, r)]
    if rng is not None and len(uv) >= 3:
        lmeds = _circle_lmeds(uv, rng, samples)
        if lmeds is not None:
            starts.append(lmeds)
    best = None
    for c, r in starts:
        c, r = _refine_circle(u, v, np.asarray(c, float), float(r), iters)
        res = np.hypot(u - c[0], v - c[1]) - r
        score = float(partition_quantile(np.abs(res), SCORE_QUANTILE))
        if np.isfinite(score) and (best is None or score < best[0]):
            best = (score, c, r, res)
    if best is None:
        return c, float("inf"), np.full(len(u), np.inf)
    return best[1], abs(best[2]), best[3]


def _refine_circle(u, v, c, r, iters):
    """Geometric Gauss-Newton on the points within 4 robust sigma (MAD) of the current circle."""
    for _ in range(iters):
        du, dv = u - c[0], v - c[1]
        rho = np.hypot(du, dv)
        res = rho - r
        mad = partition_median(np.abs(res - partition_median(res)))
        keep = np.abs(res) <= max(4.0 * _MAD_TO_SIGMA * mad, 1e-12)
        if keep.sum() < 3:
            keep[:] = True
        rho_k = np.maximum(rho[keep], 1e-300)
        J = np.column_stack([-du[keep] / rho_k, -dv[keep] / rho_k, -np.ones(keep.sum())])
        step, *_ = np.linalg.lstsq(J, -res[keep], rcond=None)
        if not np.all(np.isfinite(step)):
            break
        c = c + step[:2]
        r = r + step[2]
        if np.abs(step).max() < 1e-12 * max(abs(r), 1.0):
            break
    return c, r


def local_normals(points: np.ndarray, k: int = NORMAL_NEIGHBOURS) -> np.ndarray | None:
    """``(N, 3)`` PCA normals of the ``k`` nearest neighbours of each point, or ``None`` when too few points."""
    if len(points) < 3 * k:
        return None
    _, idx = cKDTree(points).query(points, k=k)
    nb = points[idx] - points[idx].mean(axis=1, keepdims=True)
    _, vecs = np.linalg.eigh(np.einsum("nki,nkj->nij", nb, nb))
    return vecs[:, :, 0]  # smallest eigenvalue: the local plane's normal


def normal_axis(points: np.ndarray, k: int = NORMAL_NEIGHBOURS) -> np.ndarray | None:
    """Axis estimate from local PCA normals ``(3,)``, or ``None`` when the cloud is too small."""
    normals = local_normals(points, k)
    if normals is None:
        return None
    _, axes = np.linalg.eigh(normals.T @ normals)
    return axes[:, 0]


def ransac_normal_axes(normals: np.ndarray, rng: np.random.Generator, samples: int = 200, keep: int = 2) -> list:
    """Axes perpendicular to the most normals: cross products of random normal pairs, voted (3 deg band)."""
    n = len(normals)
    i, j = rng.integers(0, n, samples), rng.integers(0, n, samples)
    axes = np.cross(normals[i], normals[j])
    norm = np.linalg.norm(axes, axis=1)
    ok = norm > np.sin(np.radians(20.0))
    if not ok.any():
        return []
    axes = axes[ok] / norm[ok, None]
    votes = (np.abs(normals @ axes.T) < np.sin(np.radians(3.0))).sum(axis=0)
    order = np.argsort(-votes)
    return [axes[k] for k in order[:keep]]


def half_sphere(n: int) -> np.ndarray:
    """``(n, 3)`` nearly even unit vectors on the half sphere ``z >= 0`` (Fibonacci lattice)."""
    k = np.arange(n) + 0.5
    z = 1.0 - k / n
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    s = np.sqrt(1.0 - z * z)
    return np.column_stack([s * np.cos(phi), s * np.sin(phi), z])


def _check_spread(s: np.ndarray, n: int) -> None:
    if s[1] <= 1e-9 * s[0]:
        raise DegenerateInput(
            f"the {n} points lie on a line (singular values {s[0]:.3g}, {s[1]:.3g}, "
            f"{s[2]:.3g} m); a cylinder needs a curved surface"
        )
    if s[2] <= 1e-9 * s[0]:
        raise DegenerateInput(
            f"the {n} points lie on a plane (singular values {s[0]:.3g}, {s[1]:.3g}, "
            f"{s[2]:.3g} m); a cylinder needs a curved surface"
        )


def _coarse_scores(y: np.ndarray, axes: np.ndarray, extent: float, rng: np.random.Generator) -> np.ndarray:
    """``(K,)`` quantile of the absolute residuals (m) of the best of the Kasa and 3-point circles along each axis.

    All axes at once: the points projected on each axis's normal plane ``(K, n, 2)``, Kasa's linear
    fit per axis and :data:`CIRCLE_SAMPLES` circles through 3 random points per axis.
    """
    n = len(y)
    a = axes / np.linalg.norm(axes, axis=1, keepdims=True)
    helper = np.where(np.abs(a[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = np.cross(a, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(a, e1)
    u, v = y @ e1.T, y @ e2.T  # (n, K)
    # Kasa: [u v 1] x = u^2 + v^2 per axis
    M = np.stack([u, v, np.ones_like(u)], axis=-1).transpose(1, 0, 2)  # (K, n, 3)
    rhs = (u * u + v * v).T  # (K, n)
    sol = np.linalg.solve(
        np.einsum("kni,knj->kij", M, M) + 1e-300 * np.eye(3), np.einsum("kni,kn->ki", M, rhs)[..., None]
    )[..., 0]
    cx, cy = 0.5 * sol[:, 0], 0.5 * sol[:, 1]
    r = np.sqrt(np.maximum(sol[:, 2] + cx * cx + cy * cy, 1e-300))
    centres = [np.column_stack([cx, cy])[:, None, :]]
    radii = [r[:, None]]
    idx = rng.integers(0, n, size=(CIRCLE_SAMPLES, 3))
    A = np.stack([u[idx[:, 0]], v[idx[:, 0]]], axis=-1)  # (S, K, 2)
    B = np.stack([u[idx[:, 1]], v[idx[:, 1]]], axis=-1) - A
    C = np.stack([u[idx[:, 2]], v[idx[:, 2]]], axis=-1) - A
    det = 2.0 * (B[..., 0] * C[..., 1] - B[..., 1] * C[..., 0])
    det = np.where(np.abs(det) > 1e-300, det, np.inf)
    sb, sc = np.sum(B * B, axis=-1), np.sum(C * C, axis=-1)
    ox = (C[..., 1] * sb - B[..., 1] * sc) / det
    oy = (B[..., 0] * sc - C[..., 0] * sb) / det
    centres.append((A + np.stack([ox, oy], axis=-1)).transpose(1, 0, 2))  # (K, S, 2)
    radii.append(np.hypot(ox, oy).T)
    cen = np.concatenate(centres, axis=1)  # (K, S + 1, 2)
    rad = np.concatenate(radii, axis=1)  # (K, S + 1)
    with np.errstate(invalid="ignore"):
        res = np.abs(np.hypot(u.T[:, None, :] - cen[..., 0:1], v.T[:, None, :] - cen[..., 1:2]) - rad[..., None])
        med = np.quantile(res, SCORE_QUANTILE, axis=2)
    med = np.where(np.isfinite(rad) & (rad <= 1e3 * extent) & np.isfinite(med), med, np.inf)
    return med.min(axis=1)


def _score_axis(y, d, extent, rng):
    e1, e2 = perp_basis(d)
    c, r, _, score = _scored_circle(np.column_stack([y @ e1, y @ e2]), 8, rng, CIRCLE_SAMPLES)
    if not np.isfinite(r) or r > 1e3 * extent:  # a plane seen along this axis
        return None
    return score, c[0] * e1 + c[1] * e2, d, r


def candidate_starts(
    points: np.ndarray, centroid: np.ndarray, extent: float, axis_hint: np.ndarray | None = None
) -> list[tuple[float, np.ndarray, np.ndarray, float]]:
    """The best few distinct starting cylinders ``(score (m), point (3,), direction (3,), radius)``, best first.

    Deterministic (a fixed seed): the same cloud gives the same candidates.

    Raises:
        DegenerateInput: the points lie on a line or a plane (no candidate gives a circle).
    """
    if len(points) > INIT_POINTS:
        points = points[:: int(np.ceil(len(points) / INIT_POINTS))]
    rng = np.random.default_rng(20)
    y = points - centroid
    _, s, vt = np.linalg.svd(y, full_matrices=False)
    _check_spread(s, len(points))
    axes = [vt[0], vt[1], vt[2]]
    if axis_hint is not None:
        axes.insert(0, np.asarray(axis_hint, float) / np.linalg.norm(axis_hint))
    normals = local_normals(points)
    if normals is not None:
        _, ev = np.linalg.eigh(normals.T @ normals)
        axes.append(ev[:, 0])
        axes += ransac_normal_axes(normals, rng)
    axes += list(half_sphere(GRID_DIRECTIONS) @ vt)  # in the cloud's principal frame
    coarse = y[:: max(1, len(y) // COARSE_POINTS)]
    order = np.argsort(_coarse_scores(coarse, np.array(axes), extent, rng), kind="stable")
    scored = [c for c in (_score_axis(y, axes[i], extent, rng) for i in order[:REFINED]) if c is not None]
    if not scored:
        raise DegenerateInput(
            f"the {len(points)} points lie on a plane (no candidate axis gives a circle of radius "
            f"below {1e3 * extent:.3g} m); a cylinder needs a curved surface"
        )
    scored.sort(key=lambda c: c[0])
    kept: list[tuple[float, np.ndarray, np.ndarray, float]] = []
    cos_distinct = np.cos(np.radians(DISTINCT_DEG))
    for score, offset, d, r in scored:
        if all(abs(float(d @ k[2])) < cos_distinct for k in kept):
            kept.append((score, centroid + offset, d, r))
        if len(kept) == KEEP:
            break
    return kept


def hint_start(
    points: np.ndarray, centroid: np.ndarray, extent: float, axis_hint: np.ndarray
) -> list[tuple[float, np.ndarray, np.ndarray, float]]:
    """The hint's candidate alone (the hinted path of the fit): ``[(score, point, direction, radius)]`` or ``[]``.

    The same subsample, spread check and robust circle fit as :func:`candidate_starts` gives the hint.

    Raises:
        DegenerateInput: the points lie on a line or a plane.
    """
    if len(points) > INIT_POINTS:
        points = points[:: int(np.ceil(len(points) / INIT_POINTS))]
    y = points - centroid
    _check_spread(np.linalg.svd(y, compute_uv=False), len(points))
    hint = np.asarray(axis_hint, float) / np.linalg.norm(axis_hint)
    c = _score_axis(y, hint, extent, np.random.default_rng(20))
    return [] if c is None else [(c[0], centroid + c[1], c[2], c[3])]


def initial_guess(points: np.ndarray, centroid: np.ndarray, extent: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Best starting ``(point (3,), direction (3,), radius)`` over the candidate axes (m)."""
    _, p, d, r = candidate_starts(points, centroid, extent)[0]
    return p, d, r
