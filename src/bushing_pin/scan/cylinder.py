"""Robust geometric least-squares fit of a cylinder to a point cloud.

The model is an infinite circular cylinder: an axis line (point ``p``, unit direction ``d``) and
a radius ``R`` (m); residuals and the 5-parameter linearisation are in
:mod:`~bushing_pin.scan.cylinder_model`, the starting cylinder in
:mod:`~bushing_pin.scan.cylinder_init`.

Algorithm:

1. **Global start** (:mod:`~bushing_pin.scan.cylinder_init`): candidate axes (the principal axes,
   the normals' principal direction, a RANSAC over the normals, a half-sphere of directions, the
   caller's ``axis_hint``), each with a robust circle fit of the projection, scored by the least
   quantile of squares; the best :data:`~bushing_pin.scan.cylinder_init.KEEP` distinct ones go on.
2. **Robust phase** (radial residual, an even subsample), from each candidate: Levenberg-Marquardt
   on the Cauchy loss (iteratively reweighted, scale from the MAD); the refined candidate of least
   :data:`~bushing_pin.scan.cylinder_init.SCORE_QUANTILE` quantile of the absolute residuals wins
   (:mod:`~bushing_pin.scan.cylinder_start`), then points with ``|r| > trim * 1.4826 * MAD`` are rejected.
3. **Rays** (when ray directions are known): points whose ray arrives at the surface from inside
   the cylinder (``n . u > 0``: an inner wall seen through an opening) contradict the first-hit
   model and are dropped; the rest are re-trimmed on the range residual along their rays, in units
   of the incidence-dependent noise (:func:`range_sigma_factor`).
4. **Polish**: Levenberg-Marquardt on the inliers: the radial residual, unweighted, or with rays
   the exact range residual, weighted by the noise model (weights refreshed from the estimate
   between full solves, at most 30 rounds, until the cylinder moves less than 1e-9 of its scale).
   When the exact range cost is too rough to converge in :data:`EXACT_BUDGET` iterations, or stalls
   (:data:`~bushing_pin.scan.cylinder_lm.STALL` flat steps at a relative gradient its clamped Jacobian cannot
   lower: grazing rays that start or stop missing, as on real scans) the fit says so and solves the first-order
   form ``(rho - R) / |n . u|`` (``n . u`` where the ray enters the current cylinder) instead; the
   two differ by ``O(r^2 / R)``. Stopping rule of each solve: :mod:`~bushing_pin.scan.cylinder_lm`
   (relative gradient below 1e-8; or an undamped step below 1e-10 of the scale with a relative cost
   change below 1e-14; or no step lowering the cost while the relative gradient is below 1e-7).
   The result says which rule stopped it; the iteration budget running out raises
   :class:`~bushing_pin.errors.ConvergenceError` with the figures reached.
5. **Self-checks** (:mod:`~bushing_pin.scan.cylinder_checks`): standard errors against the radius,
   residual structure per profile and arc sector, the variance factor when the noise is stated. A
   failed check raises :class:`~bushing_pin.errors.Untrustworthy` unless ``accept_suspect``.

**Hinted path** (``axis_hint`` and ``noise`` given, not ``full_search``): steps 2-5 from the hint's
candidate alone; its answer stands when every self-check passes and its robust cost is no worse than
the noise predicts (:func:`~bushing_pin.scan.cylinder_start.hint_cost`), else the full search runs.

Memory: the cloud, a few ``(N,)`` arrays and blocks of
:data:`~bushing_pin.scan.cylinder_model.CHUNK` points (no ``(N, 5)`` Jacobian).

The axis point is quoted at the inlier centroid (the foot of the perpendicular from it), where it
is best determined and uncorrelated with the direction; covariance ``s^2 (J^T W J)^-1``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from bushing_pin.errors import ConvergenceError, DegenerateInput, InvalidParameter
from bushing_pin.scan.cylinder_checks import MIN_POINTS, check_fit, check_inputs
from bushing_pin.scan.cylinder_init import candidate_starts, hint_start
from bushing_pin.scan.cylinder_lm import GTOL, STALL, Lm, normalised_range_and_facing, polish, robust_scale
from bushing_pin.scan.cylinder_model import cylinder_residuals, facing_blocks, perp_basis
from bushing_pin.scan.cylinder_start import HINT_SLACK, answer_figures, hint_cost, refine_starts
from bushing_pin.scan.noise import range_sigma_factor
from bushing_pin.verdict import Verdict, judge, warn

__all__ = ["EXACT_BUDGET", "MIN_POINTS", "CylinderFit", "fit_cylinder", "range_sigma_factor"]

#: Iterations the exact range cost gets before it counts as too rough (virtual scans need 3-5, the
#: real can 18; the stereo mug's grazing silhouette never converges) and the first-order form is used.
EXACT_BUDGET = 30


@dataclass(frozen=True, kw_only=True)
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
        verdict: the fit's self-checks (:mod:`~bushing_pin.scan.cylinder_checks`).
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
    verdict: Verdict | None = field(default=None, repr=False)

    @property
    def direction_se(self) -> float:
        """Standard error of the axis direction: RMS angle (rad), ``sqrt(var t1 + var t2)``."""
        with np.errstate(invalid="ignore"):  # nan for a variance rounding left negative (singular fit)
            return float(np.sqrt(self.covariance[0, 0] + self.covariance[1, 1]))

    @property
    def point_se(self) -> float:
        """Standard error of the axis position at the centroid: RMS distance (m)."""
        with np.errstate(invalid="ignore"):  # nan for a variance rounding left negative (singular fit)
            return float(np.sqrt(self.covariance[2, 2] + self.covariance[3, 3]))

    @property
    def radius_se(self) -> float:
        """Standard error of the radius (m)."""
        with np.errstate(invalid="ignore"):  # nan for a variance rounding left negative (singular fit)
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
            "verdict": None if self.verdict is None else self.verdict.to_dict(),
        }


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
    axis_hint: np.ndarray | None = None,
    profiles: np.ndarray | None = None,
    noise: float | None = None,
    accept_suspect: bool = False,
    on_suspect: Callable[[str], None] = warn,
    full_search: bool = False,
) -> CylinderFit:
    """Fit a circular cylinder to ``points`` by robust orthogonal-distance least squares, checked.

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
        axis_hint: ``(3,)`` optional expected axis direction (the scene's bushing axis, in the
            frame of the points): one more candidate of the global start, never a constraint. With
            ``noise`` stated, the hinted path (module docstring) tries it alone first.
        profiles: ``(N,)`` optional profile index of each point: the residual-structure check
            groups by profile and arc sector (else by axial slice and arc sector).
        noise: stated noise of the points (m, normal incidence, > 0): adds the variance-factor check
            (the residuals against the chi-square band of that noise).
        accept_suspect: a failed self-check is a warning (through ``on_suspect``) and the verdict is
            in the result, instead of :class:`~bushing_pin.errors.Untrustworthy`.
        on_suspect: where the warning of an accepted suspect fit goes (one line on stderr by default).
        full_search: always run the full global start (the hint only one more candidate), never the
            hinted path.

    Returns:
        The :class:`CylinderFit` (frame of the input, metres), with its ``verdict``.

    Raises:
        InvalidParameter: wrong shape, non-finite values, bad ``trim``, ``incidence_exponent`` or ``noise``.
        DegenerateInput: fewer than :data:`MIN_POINTS` points, points on a line or a plane, or a
            singular normal matrix.
        ConvergenceError: the polish did not meet its stopping rule within ``max_iterations``.
        Untrustworthy: a self-check failed (and not ``accept_suspect``).
    """
    pts, dirs = check_inputs(points, directions, trim, max_iterations, incidence_exponent)
    if residual not in (None, "radial", "range", "range, first order"):
        raise InvalidParameter(f"residual must be 'range', 'range, first order' or None, got {residual!r}")
    if noise is not None and not (np.isfinite(noise) and 0 < noise < 1.0):
        raise InvalidParameter(f"noise = {noise!r} m must be in (0, 1) m")
    prof = None
    if profiles is not None:
        prof = np.asarray(profiles)
        if prof.shape != (len(pts),):
            raise InvalidParameter(f"profiles must have shape ({len(pts)},), got {prof.shape}")
    if axis_hint is not None:
        axis_hint = np.asarray(axis_hint, dtype=float)
        if axis_hint.shape != (3,) or not np.all(np.isfinite(axis_hint)) or np.linalg.norm(axis_hint) == 0:
            raise InvalidParameter(f"axis_hint must be 3 finite numbers, not all 0, got {axis_hint.tolist()!r}")
    centroid = pts.mean(axis=0)
    extent = float(np.ptp(pts, axis=0).max())
    opts = _Options(robust, trim, max_iterations, reference_direction, incidence_exponent, residual, noise)
    if axis_hint is not None and noise is not None and robust and not full_search:
        hinted = _hinted(pts, dirs, prof, centroid, extent, axis_hint, opts)
        if hinted is not None:
            return replace(hinted[0], verdict=judge("cylinder fit", hinted[1]))
    starts = candidate_starts(pts, centroid, extent, axis_hint)
    fit, checks, _ = _fit_from(pts, dirs, prof, starts, centroid, extent, opts)
    verdict = judge("cylinder fit", checks, accept_suspect=accept_suspect, on_suspect=on_suspect)
    return replace(fit, verdict=verdict)


@dataclass(frozen=True)
class _Options:
    robust: bool
    trim: float
    max_iterations: int
    reference_direction: np.ndarray | None
    incidence_exponent: float
    residual: str | None
    noise: float | None


def _hinted(pts, dirs, prof, centroid, extent, axis_hint, opts: _Options):
    """``(fit, checks)`` from the hint's candidate alone, or ``None`` (then the full search runs).

    ``None`` unless every self-check passes at a robust cost the noise predicts
    (:func:`~bushing_pin.scan.cylinder_start.hint_cost` <= ``HINT_SLACK``).
    """
    try:
        starts = hint_start(pts, centroid, extent, axis_hint)
        if not starts:
            return None
        fit, checks, figures = _fit_from(pts, dirs, prof, starts, centroid, extent, opts)
    except (ConvergenceError, DegenerateInput):
        return None  # the full search decides (and raises what it raises)
    if not all(c.passed for c in checks):
        return None
    assert opts.noise is not None
    inner = fit.inner if fit.inner is not None else np.zeros(len(pts), dtype=bool)
    cost = hint_cost(
        pts, dirs, inner, fit.point, fit.direction, fit.radius, opts.incidence_exponent, opts.noise, figures
    )
    return (fit, checks) if cost <= HINT_SLACK else None


def _fit_from(pts, dirs, prof, starts, centroid, extent, opts: _Options):
    """Steps 2-5 of the module docstring from the candidate ``starts``: ``(fit without verdict, checks, figures)``.

    ``figures``: every point's radial residual and entry cosine at the answer (``None`` without rays) for
    :func:`~bushing_pin.scan.cylinder_start.hint_cost` (the fast path; else ``None``).
    """
    robust, trim, max_iterations = opts.robust, opts.trim, opts.max_iterations
    reference_direction, incidence_exponent, residual = opts.reference_direction, opts.incidence_exponent, opts.residual
    n = len(pts)
    p, d, R, iterations, sub = refine_starts(pts, starts, centroid, extent, robust)
    scale = max(R, extent)
    floor = 1e-12 * scale

    inliers = np.ones(n, dtype=bool)
    if robust:
        res, _ = cylinder_residuals(pts, None, p, d, R)
        med, s = robust_scale(res, floor)
        inliers = np.abs(res - med) <= trim * s
        del res
    elif dirs is not None:  # a radial start for the ray-aware fit
        p, d, R, it, *_ = Lm(sub, None, None, centroid, scale).run(p, d, R, 30, 1e-8, 1e-8, 1e-10)
        iterations += it

    inner = None
    if dirs is not None:
        if robust:  # the facing and the normalised range residual from one pass
            z, face = normalised_range_and_facing(pts, dirs, p, d, R, incidence_exponent)
        else:
            face = facing_blocks(pts, dirs, p, d)
        inner = face > 0.0
        inliers &= ~inner
        del face
        if robust:  # re-trim on the normalised range residual of every first-hit point
            med, s = robust_scale(z[inliers], floor)
            inliers = ~inner & (np.abs(z - med) <= trim * s)
            del z
    if inliers.sum() < MIN_POINTS:
        raise DegenerateInput(f"only {int(inliers.sum())} inliers left after trimming; need {MIN_POINTS}")
    P = pts[inliers]
    centroid = P.mean(axis=0)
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

    D = None if dirs is None else dirs[inliers]
    start = (p, d, R)
    budget = max_iterations if D is None or residual == "range" else min(max_iterations, EXACT_BUDGET)
    if residual == "range, first order" and D is not None:
        reason = None
    else:
        fallback = D is not None and residual != "range"  # the first-order form if the exact one stalls
        p, d, R, it, reason, rel_g, (cost, JtJ) = polish(
            P, D, start, centroid, scale, extent, budget, incidence_exponent, stall=STALL if fallback else None
        )
        iterations += it
    form = "radial" if D is None else "range"
    if reason is None and D is not None and residual != "range":  # non-smooth range cost (grazing rays)
        p, d, R, it, reason, rel_g, (cost, JtJ) = polish(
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
    s2 = cost / max(m - 5, 1)
    try:
        cov = s2 * np.linalg.inv(JtJ)
    except np.linalg.LinAlgError as exc:
        raise DegenerateInput(f"singular normal matrix at the solution ({exc})") from exc
    figures = answer_figures(pts, dirs, p, d, R)  # the fast path: every point's, the inliers' among them
    radial = figures[0][inliers] if figures is not None else cylinder_residuals(P, None, p, d, R)[0]
    e1, e2 = perp_basis(d)  # the basis of the last linearisation
    fit = CylinderFit(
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
    return fit, check_fit(fit, P, radial, None if prof is None else prof[inliers], opts.noise, s2), figures
