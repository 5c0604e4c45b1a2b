"""The hand-eye's Levenberg-Marquardt (:func:`solve_ranges`) on the range residuals and the prior rows.

Two arithmetics of the same iteration: the reference one stacks the ``(n, 9)`` Jacobian and forms
``J^T J``; the fast one (default, :mod:`bushing_pin.fastpath`) forms the normal equations of the range rows
per profile without the rows (:meth:`~bushing_pin.calibration.hand_eye.kernel.SphereKernel.normal`), adds
the prior rows' and evaluates the scanner origin's prior rows once per ``x``. The normal matrices agree to
rounding (~1e-14 relative). What the fit reports (covariance, identifiability, leave-one-out) is computed
from the :class:`NormalEquations` at the solution.

The fast path also stops as MINPACK does (:func:`solve_ranges`): on any trial step, accepted or not, whose
predicted and actual cost changes are below the tolerance; and over consecutive rejections the damping
grows faster (x4, x8, x16, ...). The reference schedule (x4 per rejection, the tests on accepted steps
only) crawls where the cost is flat to rounding or where the bounded-incidence Jacobian no longer points
downhill: 20-45 evaluations that move the parameters by less than the tolerance. Both reach the same
minimum to the stopping tolerance (measured: the placements agree to ~3e-10 m, a trial's hooks to ~1e-10 m).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from bushing_pin import fastpath
from bushing_pin.calibration.hand_eye.artefact import ArtefactPrior

if TYPE_CHECKING:
    from bushing_pin.calibration.hand_eye.measurement import RangeModel

Extra = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Solution:
    """What :func:`solve_ranges` stopped at: residuals, function evaluations, whether a stopping rule held, why."""

    fun: np.ndarray
    nfev: int
    converged: bool
    message: str


@dataclass(frozen=True)
class NormalEquations:
    """The normal equations of the whitened rows at a solution (ranges, the artefact's prior, the extra rows).

    Attributes:
        information: ``(9, 9)`` ``J^T J`` of every row.
        gradient: ``(9,)`` ``J^T f`` of every row (``f`` the whitened residuals).
        ranges: ``(9, 9)`` ``J^T J`` of the range rows alone.
        extra: ``(9, 9)`` ``J^T J`` of the extra rows (zero without them).
        profiles: ``(m,)`` the profiles with returns.
        profile_information: ``(m, 9, 9)`` ``J_k^T J_k`` of each one's range rows.
        profile_gradient: ``(m, 9)`` ``J_k^T f_k`` of each one's range rows.
    """

    information: np.ndarray
    gradient: np.ndarray
    ranges: np.ndarray
    extra: np.ndarray
    profiles: np.ndarray
    profile_information: np.ndarray
    profile_gradient: np.ndarray


def solve_ranges(
    ranges: RangeModel,
    measured: np.ndarray,
    prior: ArtefactPrior,
    x0: np.ndarray,
    free: np.ndarray,
    options,
    extra: Extra | None = None,
) -> tuple[Solution, np.ndarray, NormalEquations]:
    """Levenberg-Marquardt over ``x[free]`` on the whitened range residuals and the prior rows.

    Marquardt's scaling (the normal matrix's diagonal), the damping divided by 3 after a step that lowers
    the cost and multiplied by 4 until one does (fast path: by 4, 8, 16, ... over consecutive rejections);
    stopping rule (MINPACK's, at ``options.tol``): the step below ``tol`` of the parameters' scale, or the
    relative cost change below ``tol`` (with the damping back to ``1e-3``; fast path: or with the predicted
    change below ``tol`` too, on a rejected step as well), or the relative gradient below ``tol``. A
    9-parameter problem with a start within millimetres converges in 3-5 Gauss-Newton-like steps; each
    needs one Jacobian.

    ``options`` has ``sigma`` (m), ``max_nfev`` and ``tol``
    (:class:`~bushing_pin.calibration.hand_eye.joints.HandEyeOptions`);
    ``extra(x)`` gives more whitened prior rows and their Jacobian (the scanner origin's prior).

    Returns ``(solution, x, normal)``: the full ``(9,)`` solution and the normal equations there.
    """
    Linv = np.linalg.inv(np.linalg.cholesky(prior.covariance))
    sigma = options.sigma
    Jp = np.zeros((3, 9))
    Jp[:, 6:] = Linv
    scale = np.concatenate([[1e-3] * 3, [1e-3] * 3, np.sqrt(np.diag(prior.covariance))])
    rows = _fast_rows if fastpath.fast() else _reference_rows
    residual, normal, at_solution = rows(ranges, measured, Linv, Jp, sigma, extra)
    every = bool(np.all(free))

    eager = fastpath.fast()  # the damping schedule and the stopping tests of MINPACK's kind (docstring)
    tol = options.tol
    x = x0.copy()
    r = residual(x)
    cost = float(r @ r)
    nfev, lam = 1, 1e-3
    message, converged = f"no convergence within {options.max_nfev} evaluations", False
    A9, g9 = normal(x, r)
    while nfev < options.max_nfev:
        A, g = (A9, g9) if every else (A9[np.ix_(free, free)], g9[free])
        d = np.maximum(A.diagonal(), 1e-300)
        if np.max(np.abs(g) / np.sqrt(d * max(cost, 1e-300))) <= tol:
            message, converged = "relative gradient below tol", True
            break
        grow, negligible = 4.0, False
        while nfev < options.max_nfev:
            step = -np.linalg.solve(A + lam * np.diag(d), g)
            trial = x.copy()
            trial[free] += step
            r2 = residual(trial)
            nfev += 1
            cost2 = float(r2 @ r2)
            if cost2 <= cost:
                break
            if eager and _negligible(step, A, lam * d, cost, cost2, tol, tol * scale[free] + 1e-15):
                negligible = True
                break
            lam *= grow
            grow *= 2.0 if eager else 1.0
        else:
            break
        if negligible:  # no step of the model lowers the cost by more than tol: x is the minimum to tol
            message, converged = "predicted and actual cost change below tol", True
            break
        small = np.all(np.abs(step) <= tol * scale[free] + 1e-15)
        flat = cost - cost2 <= tol * cost
        predicted = _predicted(step, A, lam * d) if eager else np.inf
        x, r, cost_before, cost = trial, r2, cost, cost2
        lam = max(lam / 3.0, 1e-12)
        A9, g9 = normal(x, r)
        if small or (flat and (lam <= 1e-3 or predicted <= tol * cost_before)):
            message, converged = "step and cost change below tol", True
            break
    return Solution(r, nfev, converged, message), x, at_solution(x, r, A9, g9)


def _predicted(step: np.ndarray, A: np.ndarray, damping: np.ndarray) -> float:
    """The cost decrease the damped Gauss-Newton model predicts for ``step``: ``s^T A s + 2 s^T diag(damping) s``.

    With ``s = -(A + D)^-1 g`` the model's ``-(2 g^T s + s^T A s)`` is this (``A = J^T J``, ``g = J^T f``).
    """
    return float(step @ (A @ step) + 2.0 * (step * damping) @ step)


def _negligible(
    step: np.ndarray, A: np.ndarray, damping: np.ndarray, cost: float, cost2: float, tol: float, floor: np.ndarray
) -> bool:
    """Whether a rejected step shows the start to be the minimum to ``tol`` (MINPACK's tests on any trial step).

    Either the step is below ``floor`` (the parameters' tolerance) or the model predicts, and the cost shows,
    a change below ``tol`` of the cost: a smaller step cannot lower the cost by more.
    """
    if np.all(np.abs(step) <= floor):
        return True
    return cost2 - cost <= tol * cost and _predicted(step, A, damping) <= tol * cost


def _reference_rows(ranges: RangeModel, measured, Linv, Jp, sigma, extra):
    """``(residual(x), normal(x, r), at_solution)`` as first written: the ``(n, 9)`` Jacobian stacked.

    ``J^T J`` and ``J^T r`` from the stacked rows; the prior rows evaluated per call.
    """
    n = len(measured)

    def residual(x: np.ndarray) -> np.ndarray:
        more = [] if extra is None else [extra(x)[0]]
        return np.concatenate([(measured - ranges.ranges(x)) / sigma, Linv @ x[6:], *more])

    def jacobian(x: np.ndarray) -> np.ndarray:
        more = [] if extra is None else [extra(x)[1]]
        return np.vstack([-ranges.jacobian(x) / sigma, Jp, *more]).T

    def normal(x: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        JT = jacobian(x)
        return JT @ JT.T, JT @ r

    def at_solution(x: np.ndarray, r: np.ndarray, A: np.ndarray, g: np.ndarray) -> NormalEquations:
        J = jacobian(x).T
        Jr, Je = J[:n], J[n + 3 :]
        profile = ranges.profile
        profiles = np.unique(profile)
        Hk = np.array([Jk.T @ Jk for Jk in (Jr[profile == k] for k in profiles)]).reshape(len(profiles), 9, 9)
        gk = np.array([Jr[profile == k].T @ r[:n][profile == k] for k in profiles]).reshape(len(profiles), 9)
        return NormalEquations(
            information=J.T @ J,
            gradient=J.T @ r,
            ranges=Jr.T @ Jr,
            extra=Je.T @ Je,
            profiles=profiles,
            profile_information=Hk,
            profile_gradient=gk,
        )

    return residual, normal, at_solution


def _fast_rows(ranges: RangeModel, measured, Linv, Jp, sigma, extra):
    """``(residual(x), normal(x, r), at_solution)`` from the ranges' normal equations, never the ``(n, 9)`` rows.

    The range rows' ``J^T J`` and ``J^T r`` come from :meth:`RangeModel.normal` (per profile, summed; a
    sphere's kernel gives the residuals and the sums in its passes), the prior rows' are added; the scanner
    origin's prior rows are evaluated once per ``x``, the pieces of the normal equations once per ``(x, r)``.
    """
    n = len(measured)
    memo: list = [None, None]
    last: list = [None, None, None]
    P = Jp.T @ Jp
    kernel = ranges.kernel
    measured = np.ascontiguousarray(measured, dtype=np.float64)
    ne = 0 if extra is None else len(extra(np.zeros(9))[0])
    none = (np.zeros(0), np.zeros((0, 9)))

    def more(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if extra is None:
            return none
        key = x.tobytes()
        if memo[0] != key:
            memo[0], memo[1] = key, extra(x)
        return memo[1]

    def residual(x: np.ndarray) -> np.ndarray:
        r = np.empty(n + 3 + ne)
        if kernel is not None:
            r[:n] = kernel.residuals(x, measured, sigma)
        else:
            np.subtract(measured, ranges.ranges(x), out=r[:n])
            r[:n] /= sigma
        r[n : n + 3] = Linv @ x[6:]
        if ne:
            r[n + 3 :] = more(x)[0]
        return r

    def pieces(x: np.ndarray, r: np.ndarray) -> tuple:
        key = x.tobytes()
        if last[0] == key and last[1] is r:
            return last[2]
        if kernel is not None:
            profiles, H, h, Hs, hs = kernel.normal_sums(x, r[:n])
        else:
            profiles, H, h = ranges.normal(x, r[:n])
            Hs, hs = H.sum(axis=0), h.sum(axis=0)
        Hr = Hs / sigma**2
        Je = more(x)[1]
        He = Je.T @ Je
        A = Hr + P + He
        g = hs / -sigma + Jp.T @ r[n : n + 3] + Je.T @ r[n + 3 :]
        last[0], last[1], last[2] = key, r, (A, g, Hr, He, profiles, H, h)
        return last[2]

    def normal(x: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return pieces(x, r)[:2]

    def at_solution(x: np.ndarray, r: np.ndarray, A: np.ndarray, g: np.ndarray) -> NormalEquations:
        A, g, Hr, He, profiles, H, h = pieces(x, r)
        return NormalEquations(
            information=A,
            gradient=g,
            ranges=Hr,
            extra=He,
            profiles=profiles,
            profile_information=H / sigma**2,
            profile_gradient=h / -sigma,
        )

    return residual, normal, at_solution
