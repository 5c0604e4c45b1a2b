"""Self-checks of a cylinder fit (:mod:`bushing_pin.verdict`): is the answer one to act on?

Also the fit's input checks (:func:`check_inputs`). The self-checks:

* **convergence**: the polish met its stopping rule at a relative gradient of at most
  :data:`MAX_GRADIENT` (``"exact"``: residuals at rounding level);
* **standard errors against the size of what they estimate**: radius and axis position against the
  radius (:data:`MAX_RELATIVE_SE`), the axis direction in radians (:data:`MAX_AXIS_SE`); a radius
  known to +- 550 m is no answer;
* **residual structure**: the inliers' radial residuals grouped by arc sector (:data:`SECTORS`
  over the arc seen) and by profile (or :data:`SLICES` slices along the axis): the cell means
  against their scatter (:func:`bushing_pin.verdict.group_structure`), with a systematic part of
  :data:`TOLERATED_BIAS` times the scatter within the cells tolerated (a real part is not a perfect
  cylinder). A wrong cylinder on an arc leaves residuals that bend with the angle;
* **variance factor** (when the noise is stated): ``s^2 / sigma^2`` within the chi-square band,
  widened by :data:`NOISE_SLACK` (a datasheet's noise figure is good to a factor 2).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from bushing_pin import fastpath
from bushing_pin.errors import DegenerateInput, InvalidParameter
from bushing_pin.scan.cylinder_cells_jit import cells
from bushing_pin.scan.noise import check_incidence_exponent
from bushing_pin.verdict import Check, convergence, document, group_structure, relative_se, variance_factor

if TYPE_CHECKING:
    from bushing_pin.scan.cylinder import CylinderFit

#: Fewest points accepted by :func:`~bushing_pin.scan.cylinder.fit_cylinder` (5 parameters + redundancy).
MIN_POINTS = 10
#: Largest relative gradient at the answer (the LM solve's own minimum rule is 1e-8 .. 1e-7).
MAX_GRADIENT = 1e-6
#: Largest standard error of the radius and of the axis position, relative to the radius.
MAX_RELATIVE_SE = 0.05
#: Largest standard error of the axis direction (rad, about 2.9 deg).
MAX_AXIS_SE = 0.05
#: Arc sectors and axial slices of the residual-structure check.
SECTORS, SLICES = 8, 8
#: Systematic residual per cell tolerated by the structure check, in standard deviations within the cells.
TOLERATED_BIAS = 1.0
#: Multipliers of the variance factor's chi-square band (the stated noise may be off by 2x).
NOISE_SLACK = (0.25, 4.0)

document(
    [
        (
            "cylinder fit",
            "convergence",
            f"relative gradient <= {MAX_GRADIENT:g}",
            "a solve stopped away from a minimum",
        ),
        (
            "cylinder fit",
            "radius / axis position standard error",
            f"<= {MAX_RELATIVE_SE:g} x radius",
            "a radius or axis the data do not determine (a flat arc: radius +- 550 m)",
        ),
        ("cylinder fit", "axis standard error", f"<= {MAX_AXIS_SE:g} rad", "an axis the data do not determine"),
        (
            "cylinder fit",
            "residual structure",
            f"mean residual per (arc sector x profile) cell within the chi-square(p = 1e-6) band, "
            f"{TOLERATED_BIAS:g} sigma systematic tolerated",
            "a wrong cylinder (a local minimum) leaves residuals that bend with the angle",
        ),
        (
            "cylinder fit",
            "variance factor (`--noise` stated)",
            f"chi-square(p = 1e-6) band x [{NOISE_SLACK[0]:g}, {NOISE_SLACK[1]:g}]",
            "residuals that do not match the sensor's noise (wrong unit, wrong model)",
        ),
    ]
)


def _cells(fit, P: np.ndarray, profiles: np.ndarray | None) -> np.ndarray:
    """Cell index of each inlier: arc sector x (profile or axial slice)."""
    e1, e2 = fit.basis
    if fastpath.fast():  # the unit vectors' mean direction and the angles from it, compiled
        B = np.array([e1, e2, fit.direction], dtype=float)
        P = np.ascontiguousarray(P, dtype=float)
        sector, slices = cells(P, np.ascontiguousarray(fit.point, dtype=float), B, SECTORS, SLICES)
        axial = _ranks(profiles) if profiles is not None else slices
        return sector * (int(axial.max()) + 1) + axial
    y = P - fit.point
    phi = np.arctan2(y @ e2, y @ e1)
    mean = np.angle(np.mean(np.exp(1j * phi)))  # the middle of the arc seen
    phi = np.angle(np.exp(1j * (phi - mean)))
    sector = _bins(phi, SECTORS)
    if profiles is not None:
        axial = _ranks(profiles)
    else:
        axial = _bins(y @ fit.direction, SLICES)
    return sector * (int(axial.max()) + 1) + axial


def _ranks(labels: np.ndarray) -> np.ndarray:
    """``np.unique(labels, return_inverse=True)[1]`` ``(m,)``; without sorting when the labels are already ascending."""
    labels = np.asarray(labels)
    if fastpath.fast() and labels.ndim == 1 and len(labels) > 0:
        step = np.diff(labels)
        if (step >= 0).all():  # a sweep's profiles, profile after profile
            out = np.zeros(len(labels), dtype=np.intp)
            np.cumsum(step > 0, out=out[1:])
            return out
    return np.unique(labels, return_inverse=True)[1].reshape(-1)


def _bins(x: np.ndarray, k: int) -> np.ndarray:
    lo, hi = float(x.min()), float(x.max())
    if hi <= lo:
        return np.zeros(len(x), dtype=int)
    return np.minimum(((x - lo) / (hi - lo) * k).astype(int), k - 1)


def check_fit(
    fit: CylinderFit, P: np.ndarray, radial: np.ndarray, profiles: np.ndarray | None, noise: float | None, s2: float
) -> list[Check]:
    """The checks of ``fit`` (a :class:`~bushing_pin.scan.cylinder.CylinderFit`) on its inliers ``P``.

    Args:
        fit: the fit.
        P: ``(m, 3)`` its inliers (m).
        radial: ``(m,)`` their radial residuals (m).
        profiles: ``(m,)`` their profile indices, or ``None``.
        noise: stated noise (m), or ``None`` (no variance-factor check).
        s2: the fit's a-posteriori variance (m^2, normal-incidence range units with rays).
    """
    exact = fit.stop_reason == "exact"
    checks = [convergence(fit.converged, 0.0 if exact else fit.relative_gradient, MAX_GRADIENT)]
    checks.append(relative_se("radius standard error", fit.radius_se, fit.radius, MAX_RELATIVE_SE, "the radius"))
    checks.append(
        relative_se("axis position standard error", fit.point_se, fit.radius, MAX_RELATIVE_SE, "the axis position")
    )
    se = fit.direction_se
    checks.append(
        Check("axis standard error", se, MAX_AXIS_SE, bool(se <= MAX_AXIS_SE), "the axis is not determined", "rad")
    )
    if not exact and float(np.sqrt(np.mean(radial * radial))) > 1e-12 * fit.radius:
        checks.append(
            group_structure(
                radial,
                _cells(fit, P, profiles),
                what="arc sector and profile" if profiles is not None else "arc sector and axial slice",
                min_size=5,
                max_bias=TOLERATED_BIAS,
            )
        )
    if noise is not None:
        checks.append(variance_factor(s2 / noise**2, max(fit.n_inliers - 5, 1), slack=NOISE_SLACK))
    return checks


def check_inputs(points, directions, trim, max_iterations, incidence_exponent):
    """:func:`~bushing_pin.scan.cylinder.fit_cylinder`'s inputs checked: ``(points (N, 3), unit rays (N, 3) or None)``.

    Raises:
        InvalidParameter: wrong shapes, non-finite values, zero rays, bad ``trim``, ``max_iterations`` or
            ``incidence_exponent``.
        DegenerateInput: fewer than :data:`MIN_POINTS` points.
    """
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
