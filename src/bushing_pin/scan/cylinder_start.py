"""The start of the cylinder fit's polish (:mod:`~bushing_pin.scan.cylinder`): candidates refined robustly.

Each candidate of :mod:`~bushing_pin.scan.cylinder_init` is refined by Levenberg-Marquardt on the Cauchy
loss (iteratively reweighted, scale from the MAD) on an even subsample of at most
:data:`ROBUST_POINTS` points; the refined candidate of least
:data:`~bushing_pin.scan.cylinder_init.SCORE_QUANTILE` quantile of the absolute residuals wins.

:func:`hint_cost` is the gate of the hinted path: the same quantile of the residuals in units of the
stated noise (the normalised range residual with rays), which a right cylinder keeps near
:data:`NOISE_QUANTILE` and a wrong one (a local minimum) does not.
"""

from __future__ import annotations

import numpy as np

from bushing_pin import fastpath
from bushing_pin.order_statistics import partition_quantile
from bushing_pin.scan.cylinder_init import SCORE_QUANTILE
from bushing_pin.scan.cylinder_lm import Lm, normalised_range, robust_scale
from bushing_pin.scan.cylinder_model import cylinder_residuals, ray_figures
from bushing_pin.scan.noise import range_sigma_factor

#: Reweighting rounds of the robust phase at most, and its subsample size (it only prepares the trimming).
ROBUST_ROUNDS = 20
ROBUST_POINTS = 3000
#: The :data:`~bushing_pin.scan.cylinder_init.SCORE_QUANTILE` quantile of ``|z|``, ``z ~ N(0, 1)``.
NOISE_QUANTILE = 1.1503
#: The hinted path's robust cost may exceed the noise's prediction by this factor (the variance-factor
#: check's latitude on the stated noise, ``sqrt(4)``: a datasheet's figure is good to a factor 2).
HINT_SLACK = 2.0

Start = tuple[np.ndarray, np.ndarray, float]


def robust_phase(
    sub: np.ndarray, start: Start, centroid, extent, floor
) -> tuple[np.ndarray, np.ndarray, float, int, np.ndarray]:
    """IRLS on the Cauchy loss (one damped step per reweighting) from ``start``.

    Returns:
        ``(p, d, R, iterations, residuals)``: the residuals ``(n,)`` of ``sub`` at ``(p, d, R)``
        (``cylinder_residuals``'; the last step's when it kept them).
    """
    p, d, R = start
    p = p + ((centroid - p) @ d) * d
    lm = Lm(sub, None, None, centroid, max(R, extent), keep_rows=True)
    iterations = 0
    for _ in range(ROBUST_ROUNDS):
        res = lm.residuals(p, d, R)
        med, s = robust_scale(res, floor)
        lm.w = 1.0 / (1.0 + ((res - med) / (2.385 * s)) ** 2)
        p_old, d_old, R_old = p, d, R
        p, d, R, it, *_ = lm.run(p, d, R, 1, gtol=1e-9)
        iterations += it
        if max(abs(R - R_old), np.linalg.norm(p - p_old), extent * np.linalg.norm(d - d_old)) < 0.01 * s:
            break
    return p, d, R, iterations, lm.residuals(p, d, R)


def refine_starts(
    pts: np.ndarray, starts: list, centroid: np.ndarray, extent: float, robust: bool
) -> tuple[np.ndarray, np.ndarray, float, int, np.ndarray]:
    """The start of the polish: each candidate refined robustly, the least quantile of squares wins.

    Args:
        pts: ``(N, 3)`` the cloud (m).
        starts: ``(score, point, direction, radius)`` candidates, best first (non-empty).
        centroid: ``(3,)`` the cloud's centroid (m).
        extent: its largest extent (m).
        robust: refine (else the first candidate as it is).

    Returns:
        ``(p, d, R, iterations, subsample)``.
    """
    stride = max(1, len(pts) // ROBUST_POINTS)
    sub = pts[::stride]
    if not robust:
        _, p, d, R = starts[0]
        return p + ((centroid - p) @ d) * d, d, R, 0, sub
    best = None
    iterations = 0
    for _, p0, d0, R0 in starts:
        floor = 1e-12 * max(R0, extent)
        p, d, R, it, res = robust_phase(sub, (p0, d0, R0), centroid, extent, floor)
        iterations += it
        if not (np.isfinite(R) and 0 < R <= 1e3 * extent):
            continue
        score = float(partition_quantile(np.abs(res), SCORE_QUANTILE))
        if best is None or score < best[0]:
            best = (score, p, d, R)
    if best is None:
        _, p, d, R = starts[0]
        return p + ((centroid - p) @ d) * d, d, R, iterations, sub
    return best[1], best[2], best[3], iterations, sub


def answer_figures(pts, dirs, p, d, R) -> tuple[np.ndarray, np.ndarray | None] | None:
    """On the fast path, every point's radial residual ``(N,)`` and entry cosine ``(N,)`` (``None`` without rays).

    One pass (:func:`~bushing_pin.scan.cylinder_model.ray_figures`) for the fit's radial residuals (the inliers')
    and :func:`hint_cost`'s normalised range residuals, the same numbers as their own passes; ``None`` off it.
    """
    if not fastpath.fast():
        return None
    return (cylinder_residuals(pts, None, p, d, R)[0], None) if dirs is None else ray_figures(pts, dirs, p, d, R)[:2]


def hint_cost(pts, dirs, inner, p, d, R, k: float, noise: float, figures=None) -> float:
    """The robust cost of a cylinder in units of the predicted: ``q(|z|) / (NOISE_QUANTILE noise)``.

    ``z`` is the radial residual (no rays) or the normalised range residual (rays: first-hit points only,
    in units of the incidence-dependent noise ``|cos i|^-k``), ``q`` its
    :data:`~bushing_pin.scan.cylinder_init.SCORE_QUANTILE` quantile over every point (outliers included:
    fewer than a quarter cannot drive it). About 1 for a right cylinder and the right noise.
    ``figures``: every point's ``(radial, cos)`` at ``(p, d, R)`` when already computed (the same numbers).
    """
    if figures is not None and dirs is None:
        z = figures[0]
    elif figures is not None:
        keep = ~inner
        radial, cos = figures[0][keep], figures[1][keep]
        z = radial * np.sqrt((cos * range_sigma_factor(cos, k)) ** -2)  # normalised_range's arithmetic
    elif dirs is None:
        z, _ = cylinder_residuals(pts, None, p, d, R)
    else:
        keep = ~inner
        z = normalised_range(pts[keep], dirs[keep], p, d, R, k)
    if len(z) == 0:
        return float("inf")
    return float(partition_quantile(np.abs(z), SCORE_QUANTILE)) / (NOISE_QUANTILE * noise)
