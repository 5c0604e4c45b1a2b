"""The identification's least squares over a subset of the parameters, and the evaluations it shares.

:class:`Evaluations` computes a campaign's weighted residuals and Jacobian once per parameter vector (the
start, every point the solver accepts, the estimate). :func:`solve_subset` runs
:func:`scipy.optimize.least_squares` (MINPACK's Levenberg-Marquardt for the plain loss, trust-region reflective
for a robust loss) on the estimated parameters; for the plain loss the fast path
(:func:`bushing_pin.fastpath.fast`) first runs the same Levenberg-Marquardt in normal-equation form on the
small parameter vector (:func:`normal_lm`: the damped ``J^T J`` of a few dozen columns instead of MINPACK's QR
of the tall Jacobian at every step), and MINPACK only when it stops without converging. Both converge to the
same minimum (the fast one iterates until the step is below the tolerance, MINPACK until the cost stops
decreasing by ``ftol``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from bushing_pin import fastpath
from bushing_pin.calibration.identification.campaign import Campaign
from bushing_pin.calibration.identification.chain import Chain
from bushing_pin.calibration.identification.params import ParameterLayout
from bushing_pin.calibration.identification.residuals import Noise, residuals
from bushing_pin.calibration.identification.result import FitOptions


class Evaluations:
    """The weighted residuals and Jacobian of one campaign, remembered for the last few parameter vectors.

    A call returns ``(r, J)`` of :func:`~bushing_pin.calibration.identification.residuals.residuals` at the
    full vector ``x``: computed once per distinct ``x`` (the solver's residuals and Jacobian at the same
    point, the start, the estimate all share one evaluation; the residuals do not depend on whether the
    Jacobian is computed with them). Read-only arrays.
    """

    def __init__(self, chain: Chain, layout: ParameterLayout, campaign: Campaign, noise: Noise, keep: int = 4):
        self.args = (chain, layout, campaign, noise)
        self.keep = keep
        self.memo: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(r, J)`` at the full vector ``x``: ``(rows,)`` weighted residuals, ``(rows, size)`` Jacobian."""
        key = np.asarray(x, dtype=float).tobytes()
        hit = self.memo.get(key)
        if hit is None:
            chain, layout, campaign, noise = self.args
            r, J = residuals(chain, layout, x, campaign, noise)
            r.setflags(write=False)
            J.setflags(write=False)
            hit = self.memo[key] = (r, J)
            while len(self.memo) > self.keep:
                self.memo.pop(next(iter(self.memo)))
        return hit


def solve_subset(
    evaluate: Evaluations,
    options: FitOptions,
    x_start: np.ndarray,
    est: np.ndarray,
    prior_w: np.ndarray | None,
) -> tuple[np.ndarray, Any]:
    """Least squares over the parameters ``est`` from ``x_start`` (prior rows ``prior_w * x`` when given).

    Returns:
        ``(x, res)``: the full vector at the estimate and the solver's report (``x``, ``fun`` the data
        residuals, ``status`` > 0 on convergence, ``message``, ``nfev``, ``njev``, ``optimality``).
    """
    if options.loss == "linear" and fastpath.fast():
        fast = normal_lm(evaluate, x_start, est, prior_w, options.tol, options.max_nfev)
        if fast.status > 0:
            return fast.x_full, fast

    def full(xb: np.ndarray) -> np.ndarray:
        x = x_start.copy()
        x[est] = xb
        return x

    def fun(xb: np.ndarray) -> np.ndarray:
        r = evaluate(full(xb))[0]  # with its Jacobian: the solver asks for it at every point it accepts
        return r.copy() if prior_w is None else np.concatenate([r, prior_w * xb])

    def jac(xb: np.ndarray) -> np.ndarray:
        J = evaluate(full(xb))[1][:, est]
        return J if prior_w is None else np.concatenate([J, np.diag(prior_w)])

    res = least_squares(
        fun,
        x_start[est],
        jac=jac,
        method="lm" if options.loss == "linear" else "trf",
        loss=options.loss,
        f_scale=options.f_scale,
        x_scale="jac",
        ftol=options.tol,
        xtol=options.tol,
        gtol=options.tol,
        max_nfev=options.max_nfev,
    )
    if prior_w is not None:  # report the data part only
        res.fun = res.fun[: -est.size]
    return full(res.x), res


@dataclass(frozen=True, kw_only=True)
class NormalLMReport:
    """What :func:`normal_lm` reports, with the attributes of :class:`scipy.optimize.OptimizeResult` used here.

    Attributes:
        x: ``(k,)`` the estimated parameters (SI).
        x_full: the full parameter vector with them.
        fun: the weighted data residuals at ``x`` (no prior rows).
        status: 1 gradient, 2 cost reduction, 3 step below the tolerance; 0 evaluations exhausted, -1 a
            singular system.
        message: what stopped it.
        nfev: residual evaluations; njev: Jacobian evaluations (the same: computed together).
        optimality: ``max |g|`` of the gradient ``J^T r`` (with the prior rows) at ``x``.
    """

    x: np.ndarray
    x_full: np.ndarray
    fun: np.ndarray
    status: int
    message: str
    nfev: int
    njev: int
    optimality: float


def normal_lm(
    evaluate: Evaluations,
    x_start: np.ndarray,
    est: np.ndarray,
    prior_w: np.ndarray | None,
    tol: float,
    max_nfev: int,
) -> NormalLMReport:
    """Levenberg-Marquardt on the parameters ``est`` in normal-equation form, scaled by the Jacobian's columns.

    The step solves ``(A + lam diag(A)) h = -g`` with ``A = J^T J`` and ``g = J^T r`` (plus ``diag(w^2)`` and
    ``w^2 x`` for prior rows ``w x``), in unit-diagonal scaling; ``lam`` starts at 0 (Gauss-Newton: the
    registration's start is close) and grows tenfold on a step that does not decrease the cost. Stops like
    MINPACK with ``ftol = xtol = gtol = tol``: the scaled gradient's cosine with the residuals below ``tol``,
    the actual and predicted relative reductions below ``tol``, or the scaled step below ``tol`` of the
    scaled parameters.
    """
    xb = np.array(x_start[est], dtype=float)

    def at(xv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x = x_start.copy()
        x[est] = xv
        r, J = evaluate(x)
        return x, r, J[:, est]

    def cost_of(r: np.ndarray, xv: np.ndarray) -> float:
        c = 0.5 * float(r @ r)
        return c if prior_w is None else c + 0.5 * float(np.sum((prior_w * xv) ** 2))

    x, r, J = at(xb)
    nfev, lam, scale = 1, 0.0, np.zeros(est.size)
    status, message = 0, "the maximum number of function evaluations is exceeded"
    cost = cost_of(r, xb)
    fresh = True
    while True:
        if fresh:
            A = J.T @ J
            g = J.T @ r
            if prior_w is not None:
                A[np.diag_indices_from(A)] += prior_w**2
                g = g + prior_w**2 * xb
            d = np.sqrt(np.diag(A))
            scale = np.maximum(scale, d)  # MINPACK's diag of x_scale="jac": the largest column norms so far
            s = np.where(scale > 0, scale, 1.0)
            gnorm = float(np.max(np.abs(g) / (s * np.sqrt(2.0 * cost)))) if cost > 0 else 0.0
            if gnorm <= tol:
                status, message = 1, "the gradient is below gtol"
                break
            As = A / np.outer(s, s)
            gs = g / s
            fresh = False
        if nfev >= max_nfev:
            break
        try:
            hs = np.linalg.solve(As if lam == 0.0 else As + lam * np.eye(est.size), -gs)
        except np.linalg.LinAlgError:
            lam = max(10.0 * lam, 1e-6)
            if lam > 1e12:
                status, message = -1, "singular normal equations"
                break
            continue
        h = hs / s
        predicted = -float(gs @ hs) - 0.5 * float(hs @ (As @ hs))
        x_new, r_new, J_new = at(xb + h)
        nfev += 1
        cost_new = cost_of(r_new, xb + h)
        actual = cost - cost_new
        small = abs(actual) <= tol * cost and 0.0 <= predicted <= tol * cost
        sx = s * xb
        tiny = math.sqrt(float(hs @ hs)) <= tol * math.sqrt(float(sx @ sx))  # np.linalg.norm's arithmetic
        if actual >= 0.0:
            xb, x, r, J, cost, fresh = xb + h, x_new, r_new, J_new, cost_new, True
            lam = 0.0 if lam <= 1e-6 or actual > 0.75 * predicted else lam
        else:
            lam = max(10.0 * lam, 1e-6)
        if small or tiny:
            status, message = (3, "the step is below xtol") if tiny else (2, "the cost reduction is below ftol")
            break
    g = J.T @ r if prior_w is None else J.T @ r + prior_w**2 * xb
    return NormalLMReport(
        x=xb,
        x_full=x,
        fun=np.array(r),
        status=status,
        message=message,
        nfev=nfev,
        njev=nfev,
        optimality=float(np.max(np.abs(g))) if g.size else 0.0,
    )
