"""What both hand-eye paths share: the selection at the solution, the leave-one-out spread, the self-checks.

Both the flange-pose path (:mod:`~bushing_pin.calibration.hand_eye.flange`) and the URDF/joints path
(:mod:`~bushing_pin.calibration.hand_eye.joints`) use:

* :func:`select_at_solution`: grazing rays and outliers are judged at the solution, the fit repeated on
  the new selection until it no longer changes (a selection frozen at a start 10 mm off ended 137 mrad off);
* :func:`jackknife_se`: the leave-one-profile-out standard errors from the leave-one-out estimates;
* :func:`placement_checks`: convergence, the variance factor against its chi-square band, the rotation and
  translation standard errors against what they estimate, the residual structure per profile, the share
  of returns kept (:mod:`bushing_pin.verdict`; the rows of the table are documented here, the joints
  path's ray-origin check of :mod:`~bushing_pin.calibration.hand_eye.apex` too).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numpy as np

from bushing_pin import verdict
from bushing_pin.order_statistics import partition_median

ESTIMATOR = "hand-eye"
#: Noise figure slack of the variance-factor check: the stated noise may be off by 5x either way.
NOISE_SLACK = (1 / 25, 25.0)
#: Largest rotation standard error (rad) and translation standard error relative to max(|t|, 0.1 m).
MAX_ROTATION_SE, MAX_TRANSLATION_SE = 0.05, 0.05
#: Smallest chi-square gap to the best placement on the other side of the laser plane (25: five sigmas).
AMBIGUITY = 25.0
#: Variance factor beyond which the residuals are 100x the noise: a unit, not a noise figure, is wrong.
UNIT_SUSPECT = 1e4
#: A return faces away from the ray origin when the ray leaves its profile's circle at ``cos`` above this.
FACING_AWAY = 0.2
#: Largest share of a scan's on-circle returns that may face away from the ray origin (joints path).
MAX_FACING_AWAY = 0.02
verdict.document(
    [
        (ESTIMATOR, "convergence", "relative gradient <= 1e-6", "the solver stopped away from a minimum"),
        (
            ESTIMATOR,
            "variance factor",
            "chi-square band x [1/25, 25]",
            "the noise figure is off by 5x or the units are wrong",
        ),
        (
            ESTIMATOR,
            "rotation standard error",
            f"<= {MAX_ROTATION_SE} rad (larger of formal, leave-one-out)",
            "the poses do not determine the sensor's orientation",
        ),
        (
            ESTIMATOR,
            "translation standard error",
            f"<= {MAX_TRANSLATION_SE} of max(|t|, 0.1 m)",
            "the poses do not determine the sensor's position",
        ),
        (ESTIMATOR, "radius standard error", "<= 0.05 of the radius", "the profiles do not determine the sphere"),
        (
            ESTIMATOR,
            "residual structure",
            "per-profile means within chi-square band (pose bias tolerated)",
            "a profile the model does not explain (wrong frame, wrong pose)",
        ),
        (ESTIMATOR, "returns kept", ">= 0.5 of the returns", "most returns are not on the sphere"),
        (
            ESTIMATOR,
            "ambiguity",
            "chi-square gap >= 25 to the mirrored placement",
            "the poses do not tell the two apart",
        ),
        (
            ESTIMATOR,
            "ray origin",
            f"<= {MAX_FACING_AWAY} of the returns face away (cos > {FACING_AWAY}; joints path, before the fit)",
            "the frame's origin is not the laser's apex: give --ray-origin",
        ),
    ]
)

State = TypeVar("State")


def select_at_solution(
    solve: Callable[[np.ndarray], State],
    evaluate: Callable[[State], tuple[np.ndarray, np.ndarray | None]],
    kept: np.ndarray,
    *,
    min_cos: float,
    threshold: float,
    max_rounds: int = 8,
) -> tuple[State, np.ndarray, int, int, int]:
    """Fit, judge every return at the solution, refit on the new selection until it no longer changes.

    Args:
        solve: fits the returns selected by a ``(K,)`` mask; returns the solver's state.
        evaluate: ``(residuals (K,), |cos i| (K,) or None)`` of every return at a state (any unit: the
            outliers are judged against the robust scale, 1.4826 x the median absolute residual of the kept
            ones; ``None``: no grazing selection).
        kept: ``(K,)`` the first selection.
        min_cos: returns meeting the artefact at ``|cos i|`` below this are grazing.
        threshold: returns beyond this many robust sigmas are outliers.
        max_rounds: selection rounds at most.

    Returns:
        ``(state, kept, n_grazing, n_outliers, rounds)``: the state was solved on ``kept``.
    """
    n_grazing = n_out = rounds = 0
    state = solve(kept)
    for rounds in range(1, max_rounds + 1):
        r, cos = evaluate(state)
        scale = max(1.4826 * partition_median(np.abs(r[kept])), 1e-300)
        grazing = cos < min_cos if cos is not None else np.zeros(len(r), dtype=bool)
        outlier = ~np.isfinite(r) | (np.abs(r) > threshold * scale)
        new = ~grazing & ~outlier
        n_grazing, n_out = int(grazing.sum()), int((outlier & ~grazing).sum())
        if np.array_equal(new, kept) or new.sum() < 20 or rounds == max_rounds:
            break
        kept = new
        state = solve(kept)
    return state, kept, n_grazing, n_out, rounds


def jackknife_se(estimates: np.ndarray) -> np.ndarray:
    """``(n,)`` jackknife standard errors of ``(P, n)`` leave-one-out estimates: ``sqrt((P-1)/P sum (d - mean)^2)``."""
    D = np.asarray(estimates, dtype=float)
    P = len(D)
    if P < 2:
        return np.full(D.shape[1] if D.ndim == 2 else 0, np.nan)
    return np.sqrt((P - 1) / P * np.sum((D - D.mean(axis=0)) ** 2, axis=0))


def placement_checks(
    *,
    converged: bool,
    rel_grad: float,
    variance_factor: float,
    dof: int,
    rotation_se: float,
    translation_se: float,
    translation: float,
    residuals: np.ndarray,
    groups: np.ndarray,
    sigma: float,
    pose_bias: float,
    kept_fraction: float,
) -> list[verdict.Check]:
    """The self-checks every hand-eye makes (module docstring); the caller adds its own (ambiguity, radius).

    Args:
        converged: the solver met its stopping rule.
        rel_grad: its relative gradient there.
        variance_factor: reduced chi-square of the kept residuals.
        dof: its degrees of freedom.
        rotation_se: RMS rotation standard error (rad; the larger of formal and leave-one-out).
        translation_se: RMS translation standard error (m; likewise).
        translation: ``|t|`` of the placement (m).
        residuals: ``(n,)`` kept residuals (m).
        groups: ``(n,)`` their profiles.
        sigma: the stated noise (m).
        pose_bias: the positioning error per pose the residual-structure check tolerates (m).
        kept_fraction: share of the returns kept.
    """
    vf = verdict.variance_factor(variance_factor, dof, slack=NOISE_SLACK)
    if not vf.passed and variance_factor > UNIT_SUSPECT:
        ratio = float(np.sqrt(variance_factor))
        vf = verdict.Check(
            vf.name,
            vf.figure,
            vf.threshold,
            False,
            f"the residuals are {ratio:.3g}x the stated noise: a wrong unit (profiles in millimetres? --units mm) "
            "or a wrong frame, not a noise figure",
        )
    return [
        verdict.convergence(converged, rel_grad, 1e-6),
        vf,
        verdict.relative_se("rotation standard error", rotation_se, 1.0, MAX_ROTATION_SE, "the sensor's orientation"),
        verdict.relative_se(
            "translation standard error",
            translation_se,
            max(float(translation), 0.1),
            MAX_TRANSLATION_SE,
            "the sensor's position",
        ),
        verdict.group_structure(residuals, groups, sigma, max_bias=pose_bias / sigma),  # max_bias in sigmas
        verdict.Check(
            "returns kept",
            float(kept_fraction),
            (0.5, 1.0),
            bool(kept_fraction >= 0.5),
            "most returns are not on the sphere",
        ),
    ]


def ambiguity_check(gap: float) -> verdict.Check:
    """The chi-square gap to the best placement on the other side of the laser plane (``inf``: none distinct)."""
    return verdict.Check(
        "ambiguity",
        gap,
        (AMBIGUITY, np.inf),
        bool(gap >= AMBIGUITY),
        "another placement (the mirror about the laser line) explains the profiles as well: vary the poses",
    )
