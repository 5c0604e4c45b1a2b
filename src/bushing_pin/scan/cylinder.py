"""Robust geometric least-squares fit of a cylinder to a point cloud.

The model is an infinite circular cylinder: an axis line (point ``p``, unit direction ``d``) and
a radius ``R`` (m); residuals and the 5-parameter linearisation are in
:mod:`~bushing_pin.scan.cylinder_model`, the starting cylinder in
:mod:`~bushing_pin.scan.cylinder_init`.

Algorithm:

1. **Start**: the best of the principal axes and the surface-normal axis, each with a robust circle
   fit of the projection (no sensor normals needed).
2. **Robust phase** (radial residual, an even subsample): Levenberg-Marquardt on the Cauchy loss
   (iteratively reweighted, scale from the MAD), then points with
   ``|r| > trim * 1.4826 * MAD`` are rejected.
3. **Rays** (when ray directions are known): points whose ray arrives at the surface from inside
   the cylinder (``n . u > 0``: an inner wall seen through an opening) contradict the first-hit
   model and are dropped; the rest are re-trimmed on the range residual along their rays, in units
   of the incidence-dependent noise (:func:`range_sigma_factor`).
4. **Polish**: Levenberg-Marquardt on the inliers: the radial residual, unweighted, or with rays
   the exact range residual, weighted by the noise model (weights refreshed from the estimate
   between full solves, at most 30 rounds, until the cylinder moves less than 1e-9 of its scale).
   When the exact range cost is too rough to converge in :data:`EXACT_BUDGET` iterations (grazing
   rays that start or stop missing, as on real scans) the fit says so and solves the first-order
   form ``(rho - R) / |n . u|`` (``n . u`` where the ray enters the current cylinder) instead; the
   two differ by ``O(r^2 / R)``. Stopping
   rule of each solve: the relative gradient ``max_k |J_k . r| / (|J_k| |r|)`` below
   ``1e-8`` (MINPACK's and SciPy's default), or an (undamped, Gauss-Newton-like) step below
   ``1e-10`` of the scale with a relative cost change below ``1e-14``, or no step lowering the cost
   while the relative gradient is below ``1e-5``.
   The result says which rule stopped it; the iteration budget running out raises
   :class:`~bushing_pin.errors.ConvergenceError` with the figures reached.

The axis point is quoted at the inlier centroid (the foot of the perpendicular from it), where it
is best determined and uncorrelated with the direction; covariance ``s^2 (J^T W J)^-1``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bushing_pin.errors import ConvergenceError, DegenerateInput, InvalidParameter
from bushing_pin.scan.cylinder_init import initial_guess
from bushing_pin.scan.cylinder_model import apply_step, facing, perp_basis, residual_and_jacobian
from bushing_pin.scan.noise import check_incidence_exponent, range_sigma_factor

#: Fewest points accepted by :func:`fit_cylinder` (5 parameters + redundancy).
MIN_POINTS = 10
_MAD_TO_SIGMA = 1.4826
#: Reweighting rounds of the robust phase at most, and its subsample size (it only prepares the trimming).
_ROBUST_ROUNDS = 20
_ROBUST_POINTS = 3000
#: Stopping rule of the polish: relative gradient, relative step, relative cost change.
GTOL, XTOL, FTOL = 1e-8, 1e-10, 1e-14
#: Iterations the exact range cost gets before it counts as too rough (virtual scans need 3-5, the
#: real can 18; the stereo mug's grazing silhouette never converges) and the first-order form is used.
EXACT_BUDGET = 30


@dataclass(frozen=True)
class CylinderFit:
    """Result of :func:`fit_cylinder` (frame of the points, metres).

    Attributes:
        point: ``(3,)`` axis point nearest to the inlier centroid (m).
        direction: ``(3,)`` unit axis direction (sign: largest component positive,
            or along ``reference_direction`` when given).
        radius: cylinder radius (m).
        rms: RMS radial residual of the inliers (m).
        n_points: number of input points.
        n_inliers: points kept after outlier rejection.
        inliers: ``(N,)`` bool mask of the kept points.
        covariance: ``(5, 5)`` covariance of (tilt_1, tilt_2 (rad), shift_1,
            shift_2 (m), radius (m)) in the basis ``basis``.
        basis: ``(2, 3)`` unit vectors e1, e2 perpendicular to ``direction``:
            tilt_k turns the direction towards e_k, shift_k moves the point along e_k.
        iterations: Levenberg-Marquardt iterations used (robust phase + polish).
        converged: the polish met its stopping rule (always True for a returned fit).
        stop_reason: which rule stopped the polish (``"gradient"``, ``"step"``, ``"cost"``, or
            ``"exact"``: RMS residual below 1e-13 of the scale, noise-free data).
        relative_gradient: ``max_k |J_k . r| / (|J_k| |r|)`` at the result (0 = exact stationarity).
        n_inner: points dropped because their ray arrives from inside the cylinder (ray-aware fit).
        inner: ``(N,)`` bool mask of those points, or ``None`` without rays.
        residual: ``"radial"``, ``"range"`` (exact, along the rays) or ``"range, first order"``
            (``(rho - R) / |n . u|``, used when the exact range cost is too rough to converge:
            grazing rays of a real scan).
    """

    point: np.ndarray
    direction: np.ndarray
    radius: float
    rms: float
    n_points: int
    n_inliers: int
    inliers: np.ndarray
    covariance: np.ndarray
    basis: np.ndarray
    iterations: int
    converged: bool = True
    stop_reason: str = "step"
    relative_gradient: float = 0.0
    n_inner: int = 0
    inner: np.ndarray | None = field(default=None, repr=False)
    residual: str = "radial"

    @property
    def direction_se(self) -> float:
        """Standard error of the axis direction: RMS angle (rad), ``sqrt(var t1 + var t2)``."""
        return float(np.sqrt(self.covariance[0, 0] + self.covariance[1, 1]))

    @property
    def point_se(self) -> float:
        """Standard error of the axis position at the centroid: RMS distance (m)."""
        return float(np.sqrt(self.covariance[2, 2] + self.covariance[3, 3]))

    @property
    def radius_se(self) -> float:
        """Standard error of the radius (m)."""
        return float(np.sqrt(self.covariance[4, 4]))

    def distance_to_axis(self, points: np.ndarray) -> np.ndarray:
        """Distance of ``(N, 3)`` points to the fitted axis line: ``(N,)`` (m)."""
        y = np.asarray(points, dtype=float) - self.point
        return np.linalg.norm(y - np.outer(y @ self.direction, self.direction), axis=1)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dict (SI units)."""
        return {
            "point_m": self.point.tolist(),
            "direction": self.direction.tolist(),
            "radius_m": self.radius,
            "rms_m": self.rms,
            "n_points": self.n_points,
            "n_inliers": self.n_inliers,
            "n_inner_wall_dropped": self.n_inner,
            "direction_se_rad": self.direction_se,
            "point_se_m": self.point_se,
            "radius_se_m": self.radius_se,
            "covariance": self.covariance.tolist(),
            "covariance_basis": self.basis.tolist(),
            "iterations": self.iterations,
            "converged": self.converged,
            "stop_reason": self.stop_reason,
            "residual": self.residual,
            "relative_gradient": self.relative_gradient,
        }


@dataclass
class _Lm:
    """Levenberg-Marquardt state on one point set (weights fixed)."""

    P: np.ndarray
    D: np.ndarray | None
    w: np.ndarray | None
    ref: np.ndarray
    scale: float

    def evaluate(self, p, d, R):
        res, J, cos, basis = residual_and_jacobian(self.P, self.D, p, d, R)
        if self.w is not None:
            sw = np.sqrt(self.w)
            res, J = res * sw, J * sw[:, None]
        return res, J, cos, basis

    def run(self, p, d, R, max_iterations: int, gtol=GTOL, xtol=XTOL, ftol=FTOL):
        """Iterate; returns ``(p, d, R, iterations, reason or None, relative gradient, (res, J))``."""
        res, J, _, basis = self.evaluate(p, d, R)
        cost = float(res @ res)
        lam = 1e-4
        for it in range(max_iterations + 1):
            A = J.T @ J
            g = J.T @ res
            diag = np.maximum(np.diag(A), 1e-300)
            rel_g = float(np.max(np.abs(g) / np.sqrt(diag * max(cost, 1e-300)))) if cost > 0 else 0.0
            if rel_g <= gtol:
                return p, d, R, it, "gradient", rel_g, (res, J)
            if cost <= len(res) * (1e-13 * self.scale) ** 2:  # residuals at rounding level: exact data
                return p, d, R, it, "exact", rel_g, (res, J)
            if it == max_iterations:
                return p, d, R, it, None, rel_g, (res, J)
            while True:
                try:
                    step = -np.linalg.solve(A + lam * np.diag(diag), g)
                except np.linalg.LinAlgError as exc:
                    raise DegenerateInput(
                        f"singular normal equations in the cylinder fit ({exc}); the points do not "
                        "determine a cylinder (nearly a plane, a line or a single ring?)"
                    ) from exc
                if not np.all(np.isfinite(step)):
                    raise DegenerateInput("non-finite step in the cylinder fit; the points do not determine a cylinder")
                p2, d2 = apply_step(p, d, basis[0], basis[1], step, self.ref)
                R2 = R + step[4]
                res2, J2, _, basis2 = self.evaluate(p2, d2, R2)
                cost2 = float(res2 @ res2)
                if cost2 <= cost:
                    break
                lam *= 4.0
                if lam > 1e16:  # no step lowers the cost: a minimum to rounding, if the gradient agrees
                    return p, d, R, it, ("cost" if rel_g <= 1e3 * gtol else None), rel_g, (res, J)
            # a small step only counts when it is (nearly) a Gauss-Newton step, not one damped to nothing
            small = lam <= 1e-2 and np.abs(step[:2]).max() <= xtol and np.abs(step[2:]).max() <= xtol * self.scale
            flat = cost - cost2 <= ftol * cost
            p, d, R, res, J, basis, cost = p2, d2, R2, res2, J2, basis2, cost2
            lam = max(lam / 3.0, 1e-12)
            if small and flat:
                return p, d, R, it + 1, "step", rel_g, (res, J)
        raise AssertionError("unreachable")  # pragma: no cover


#: Rounds of the ray-aware polish at most: incidence weights from the last estimate, then a full
#: solve, until the cylinder moves less than 1e-9 of its scale (a fixed-point iteration; on the real
#: mug it contracts by about 0.3 per round: 15 rounds). Not settling within the budget is a failure.
_WEIGHT_ROUNDS = 30


def _range_weights(P: np.ndarray, D: np.ndarray, p: np.ndarray, d: np.ndarray, R: float, k: float) -> np.ndarray:
    """``1 / (cos_i sigma_i)^2`` (relative): a radial residual ``r`` is a range error ``r / |cos i|``.

    ``cos_i`` is taken where the ray enters the current cylinder, not at the measured point: it must
    not depend on the point's own range error (a weight correlated with the residual biases the fit).
    """
    _, _, cos, _ = residual_and_jacobian(P, D, p, d, R)
    return (cos * range_sigma_factor(cos, k)) ** -2


def _normalised_range(P, D, p, d, R, k) -> np.ndarray:
    """Radial residual as a range error in units of the incidence-dependent noise (first order)."""
    y = P - p
    rho = np.linalg.norm(y - np.outer(y @ d, d), axis=1)
    return (rho - R) * np.sqrt(_range_weights(P, D, p, d, R, k))


def _polish(P, D, start, centroid, scale, extent, max_iterations, k, first_order=False):
    """LM on the inliers; with rays, rounds of frozen noise-model weights. Returns ``_Lm.run``'s tuple."""
    p, d, R = start
    polish = _Lm(P, None if first_order else D, None, centroid, scale)
    rounds = 1 if D is None or (k == 0 and not first_order) else _WEIGHT_ROUNDS
    out = None
    total = 0
    for r in range(rounds):
        if D is not None and first_order:  # radial / |n . u| with the noise model
            polish.w = _range_weights(P, D, p, d, R, k)
        elif D is not None and k > 0:  # exact range residual, noise-model weights
            _, _, cos, _ = residual_and_jacobian(P, D, p, d, R)
            polish.w = range_sigma_factor(cos, k) ** -2
        p_old, d_old, R_old = p, d, R
        out = polish.run(p, d, R, max_iterations)
        p, d, R, it, reason = out[:5]
        total += it
        if reason is None:
            return (*out[:3], total, *out[4:])
        moved = max(abs(R - R_old), np.linalg.norm(p - p_old), extent * np.linalg.norm(d - d_old))
        if rounds == 1 or (r > 0 and moved <= 1e-9 * scale):
            return (*out[:3], total, *out[4:])
    assert out is not None  # rounds >= 1
    return (*out[:3], total, None, *out[5:])  # the weights never settled


def _robust_scale(z: np.ndarray, floor: float) -> tuple[float, float]:
    med = float(np.median(z))
    return med, max(_MAD_TO_SIGMA * float(np.median(np.abs(z - med))), floor)


def _check_inputs(points, directions, trim, max_iterations, incidence_exponent):
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InvalidParameter(f"points must have shape (N, 3), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        bad = int(np.argwhere(~np.isfinite(pts).all(axis=1))[0, 0])
        raise InvalidParameter(f"points must be finite; point {bad} is {pts[bad].tolist()}")
    if len(pts) < MIN_POINTS:
        raise DegenerateInput(f"a cylinder fit needs at least {MIN_POINTS} points, got {len(pts)}")
    dirs = None
    if directions is not None:
        dirs = np.asarray(directions, dtype=float)
        if dirs.shape != pts.shape or not np.all(np.isfinite(dirs)):
            raise InvalidParameter(f"directions must be finite with the shape of points {pts.shape}, got {dirs.shape}")
        norms = np.linalg.norm(dirs, axis=1)
        if np.any(norms < 1e-12):
            raise InvalidParameter(f"direction {int(np.argmin(norms))} is zero; ray directions must be non-zero")
        dirs = dirs / norms[:, None]
    if not np.isfinite(trim) or trim < 2.0:
        raise InvalidParameter(f"trim = {trim!r} must be >= 2 (robust standard deviations)")
    if max_iterations < 1:
        raise InvalidParameter(f"max_iterations = {max_iterations!r} must be >= 1")
    check_incidence_exponent(incidence_exponent)
    return pts, dirs


def fit_cylinder(
    points: np.ndarray,
    *,
    directions: np.ndarray | None = None,
    trim: float = 3.5,
    max_iterations: int = 100,
    reference_direction: np.ndarray | None = None,
    robust: bool = True,
    incidence_exponent: float = 0.0,
    residual: str | None = None,
) -> CylinderFit:
    """Fit a circular cylinder to ``points`` by robust orthogonal-distance least squares.

    Args:
        points: ``(N, 3)`` points on (part of) a cylinder surface (m), any frame.
        directions: ``(N, 3)`` optional viewing (ray) directions of the points, from the sensor
            towards the point. When given, the noise is taken to lie along the rays (a range
            sensor) and the range residual is minimised (maximum likelihood for range noise);
            points seen through an opening (ray arriving from inside) are dropped. Without them the
            orthogonal residual ``rho - R`` is used.
        trim: outlier threshold in robust standard deviations (1.4826 MAD); must be >= 2.
        max_iterations: Levenberg-Marquardt iteration budget of the polish.
        reference_direction: ``(3,)`` optional; the result's direction is oriented to have a
            positive dot product with it.
        robust: if False, skip the Cauchy phase and trimming (plain least squares on all points;
            the ray-aware fit still drops inner-wall points, which no closed cylinder can explain).
        incidence_exponent: range noise ``sigma_i = sigma |cos i|^-k`` with this ``k``
            (:mod:`bushing_pin.scan.noise`; ray-aware fit only; 0 = constant range noise): the range
            residuals are weighted by ``|cos i|^2k``, ``cos i`` where each ray enters the current
            cylinder. Use the sensor's exponent: the fit is then maximum likelihood.
        residual: with rays, the residual to minimise: ``"range"`` (exact), ``"range, first order"``, or
            ``None`` (the exact one, the first-order form when the exact cost is too rough to converge).
            Give a previous fit's ``residual`` to refit the same objective (e.g. to compare two fits).

    Returns:
        The :class:`CylinderFit` (frame of the input, metres).

    Raises:
        InvalidParameter: wrong shape, non-finite values, bad ``trim`` or ``incidence_exponent``.
        DegenerateInput: fewer than :data:`MIN_POINTS` points, points on a line or a plane, or a
            singular normal matrix.
        ConvergenceError: the polish did not meet its stopping rule within ``max_iterations``.
    """
    pts, dirs = _check_inputs(points, directions, trim, max_iterations, incidence_exponent)
    if residual not in (None, "radial", "range", "range, first order"):
        raise InvalidParameter(f"residual must be 'range', 'range, first order' or None, got {residual!r}")
    n = len(pts)
    centroid = pts.mean(axis=0)
    extent = float(np.ptp(pts, axis=0).max())
    p, d, R = initial_guess(pts, centroid, extent)
    p = p + ((centroid - p) @ d) * d
    scale = max(R, extent)
    floor = 1e-12 * scale
    iterations = 0

    inliers = np.ones(n, dtype=bool)
    stride = max(1, n // _ROBUST_POINTS)
    if robust:
        sub = _Lm(pts[::stride], None, None, centroid, scale)
        for _ in range(_ROBUST_ROUNDS):  # IRLS: one damped step per reweighting
            res, *_ = residual_and_jacobian(sub.P, None, p, d, R)
            med, s = _robust_scale(res, floor)
            sub.w = 1.0 / (1.0 + ((res - med) / (2.385 * s)) ** 2)
            p_old, d_old, R_old = p, d, R
            p, d, R, it, *_ = sub.run(p, d, R, 1, gtol=1e-9)
            iterations += it
            if max(abs(R - R_old), np.linalg.norm(p - p_old), extent * np.linalg.norm(d - d_old)) < 0.01 * s:
                break
        res, *_ = residual_and_jacobian(pts, None, p, d, R)
        med, s = _robust_scale(res, floor)
        inliers = np.abs(res - med) <= trim * s
    elif dirs is not None:  # a radial start for the ray-aware fit
        p, d, R, it, *_ = _Lm(pts[::stride], None, None, centroid, scale).run(p, d, R, 30, 1e-8, 1e-8, 1e-10)
        iterations += it

    inner = None
    if dirs is not None:
        inner = facing(pts, dirs, p, d) > 0.0
        inliers &= ~inner
        if robust:  # re-trim on the normalised range residual of every first-hit point
            z = _normalised_range(pts, dirs, p, d, R, incidence_exponent)
            med, s = _robust_scale(z[inliers], floor)
            inliers = ~inner & (np.abs(z - med) <= trim * s)
    if inliers.sum() < MIN_POINTS:
        raise DegenerateInput(f"only {int(inliers.sum())} inliers left after trimming; need {MIN_POINTS}")
    centroid = pts[inliers].mean(axis=0)
    p = p + ((centroid - p) @ d) * d
    if reference_direction is not None:
        ref = np.asarray(reference_direction, dtype=float)
        if ref.shape != (3,) or not np.all(np.isfinite(ref)):
            raise InvalidParameter(f"reference_direction must be 3 finite numbers, got {reference_direction!r}")
        flip = float(ref @ d) < 0
    else:
        flip = d[np.argmax(np.abs(d))] < 0
    if flip:
        d = -d

    P = pts[inliers]
    D = None if dirs is None else dirs[inliers]
    start = (p, d, R)
    budget = max_iterations if D is None or residual == "range" else min(max_iterations, EXACT_BUDGET)
    if residual == "range, first order" and D is not None:
        reason = None
    else:
        p, d, R, it, reason, rel_g, (res, J) = _polish(P, D, start, centroid, scale, extent, budget, incidence_exponent)
        iterations += it
    form = "radial" if D is None else "range"
    if reason is None and D is not None and residual != "range":  # non-smooth range cost (grazing rays)
        p, d, R, it, reason, rel_g, (res, J) = _polish(
            P, D, start, centroid, scale, extent, max_iterations, incidence_exponent, first_order=True
        )
        iterations += it
        form = "range, first order"
    if reason is None:
        raise ConvergenceError(
            f"cylinder fit did not converge in {max_iterations} Levenberg-Marquardt iterations "
            f"(relative gradient {rel_g:.2g}, needs <= {GTOL:g}); radius so far {R:.6g} m"
        )
    if R <= 0 or R > 1e3 * extent:
        raise DegenerateInput(
            f"fitted radius {R:.6g} m is not plausible for points spanning {extent:.6g} m "
            "(the points look like a plane)"
        )
    m = len(P)
    s2 = float(res @ res) / max(m - 5, 1)
    JtJ = J.T @ J
    try:
        cov = s2 * np.linalg.inv(JtJ)
    except np.linalg.LinAlgError as exc:
        raise DegenerateInput(f"singular normal matrix at the solution ({exc})") from exc
    y = P - p
    radial = np.linalg.norm(y - np.outer(y @ d, d), axis=1) - R
    e1, e2 = perp_basis(d)  # the basis of the last linearisation
    return CylinderFit(
        point=p,
        direction=d,
        radius=float(R),
        rms=float(np.sqrt(np.mean(radial * radial))),
        n_points=n,
        n_inliers=m,
        inliers=inliers,
        covariance=cov,
        basis=np.vstack([e1, e2]),
        iterations=iterations,
        converged=True,
        stop_reason=reason,
        residual=form,
        relative_gradient=rel_g,
        n_inner=0 if inner is None else int(inner.sum()),
        inner=inner,
    )
