"""Levenberg-Marquardt solves of the cylinder fit (:mod:`~bushing_pin.scan.cylinder`).

:class:`Lm` iterates on one point set with fixed weights; its cost, normal matrix and gradient come
from :func:`~bushing_pin.scan.cylinder_model.normal_equations` in blocks, so the memory of a solve is
a few blocks of points whatever the cloud's size. On the fast path (outside
:func:`bushing_pin.fastpath.reference`) each trial step is one compiled damped solve and move
(:func:`~bushing_pin.scan.cylinder_lm_jit.damped_step`) and one compiled pass over the points
(:func:`~bushing_pin.scan.cylinder_jit.evaluate`): the same iteration, to rounding. :func:`polish` runs it on
the inliers, with rounds of noise-model weights refreshed from the estimate for a ray-aware fit.

Stopping rule of a solve: the relative gradient ``max_k |J_k . r| / (|J_k| |r|)`` below ``GTOL``
(MINPACK's and SciPy's default), or an undamped (Gauss-Newton-like) step below ``XTOL`` of the scale
with a relative cost change below ``FTOL``, or, when no step lowers the cost any more, a relative
gradient below ``COST_GTOL``: the cost is then flat to rounding along every step LM can take. The same
minimum is also taken after :data:`SETTLED` steps in a row that change the cost by at most ``FTOL`` of it at a
relative gradient below ``COST_GTOL``: at a minimum flat to rounding, whether a trial step's cost comes out a
hair below the current one is a coin flip of the summation order, and a solve that keeps taking such steps
with damping above the Gauss-Newton range would otherwise spend its whole budget there.

A solve may also be told to give up when it has *stalled*: :data:`STALL` steps in a row lower the cost by at
most ``FTOL`` of it while the relative gradient exceeds ``COST_GTOL``. A linearisation that is the cost's
predicts a decrease of at least ``rel_g^2`` of the cost for its Gauss-Newton step (``g^T A^-1 g >=
max_k g_k^2 / A_kk``), more than ``FTOL`` there; a cost that stays flat instead is not the linearisation's
(the exact range cost with grazing rays, whose Jacobian is clamped at
:data:`~bushing_pin.scan.cylinder_model.MIN_COS`: it reaches its minimum to rounding in a few steps and then
cannot meet the gradient rule in any number). The polish's exact range phase, which has the first-order form
to fall back on, gives up so instead of spending its whole budget.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from bushing_pin import fastpath
from bushing_pin.errors import DegenerateInput
from bushing_pin.order_statistics import partition_median
from bushing_pin.scan.cylinder_jit import evaluate, row_sums
from bushing_pin.scan.cylinder_lm_jit import basis_rows, damped_step
from bushing_pin.scan.cylinder_model import (
    apply_step,
    cylinder_residuals,
    normal_equations,
    radial_and_entry_cos,
    ray_figures,
    staged_normal_equations,
)
from bushing_pin.scan.noise import range_sigma_factor

#: Stopping rule: relative gradient, relative step, relative cost change.
GTOL, XTOL, FTOL = 1e-8, 1e-10, 1e-14
#: Relative gradient below which "no step lowers the cost" counts as a minimum (rounding-limited).
COST_GTOL = 1e-7
#: Rounds of the ray-aware polish at most: incidence weights from the last estimate, then a full
#: solve, until the cylinder moves less than 1e-9 of its scale (a fixed-point iteration; on the real
#: mug it contracts by about 0.3 per round: 15 rounds). Not settling within the budget is a failure.
WEIGHT_ROUNDS = 30
#: Flat steps in a row at a relative gradient above ``COST_GTOL`` after which a solve told to has stalled.
STALL = 3
#: Flat steps in a row at a relative gradient below ``COST_GTOL`` after which a solve stops at a minimum ("cost").
SETTLED = 3

_NONE3, _NONE1, _NONE5 = np.empty((0, 3)), np.empty(0), np.empty((5, 0))
_SINGULAR = (
    "singular normal equations in the cylinder fit ({}); the points do not "
    "determine a cylinder (nearly a plane, a line or a single ring?)"
)
_NON_FINITE = "non-finite step in the cylinder fit; the points do not determine a cylinder"


@dataclass
class Lm:
    """Levenberg-Marquardt state on one point set (weights fixed).

    ``keep_rows``: on the fast path, keep the unweighted residuals and Jacobian of the last step taken, so that a
    new run from there with new weights (the robust phase's reweighting, the polish's rounds) starts without
    evaluating them again (the same figures, bit for bit: :func:`~bushing_pin.scan.cylinder_jit.row_sums`).
    """

    P: np.ndarray
    D: np.ndarray | None
    w: np.ndarray | None
    ref: np.ndarray
    scale: float
    keep_rows: bool = False
    _rows: tuple | None = field(default=None, repr=False)

    def _kept(self, p, d, R):
        """The kept ``(r, J^T, basis)`` when they are at ``(p, d, R)`` (the same arrays), else ``None``."""
        k = self._rows
        if k is not None and k[0] is p and k[1] is d and k[2] == R:
            return k[3:]
        return None

    def evaluate(self, p, d, R):
        """``(cost, J^T W J, J^T W r, basis)`` at ``(p, d, R)``."""
        return normal_equations(self.P, self.D, self.w, p, d, R)

    def residuals(self, p, d, R) -> np.ndarray:
        """The unweighted residuals ``(n,)`` at ``(p, d, R)``, as from ``cylinder_residuals``.

        On the fast path with ``keep_rows`` the pass keeps the Jacobian's rows too (for the next :meth:`run`).
        """
        kept = self._kept(p, d, R)
        if kept is not None:
            return kept[0].copy()
        if self.keep_rows and fastpath.fast():
            P, D, _ = self._inputs()
            B = basis_rows(np.ascontiguousarray(d, dtype=float))
            n = len(P)
            r, JT = np.empty(n), np.empty((5, n))
            evaluate(P, D, _NONE1, p, B, float(R), True, True, False, r, np.empty(n), JT, _NONE1, _NONE1)
            self._rows = (p, d, R, r, JT, B)
            return r.copy()
        return cylinder_residuals(self.P, self.D, p, d, R)[0]

    def _inputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The compiled pass's ``(P, D, w)``: contiguous float64, empty for ``None``."""
        P = np.ascontiguousarray(self.P, dtype=float)
        D = _NONE3 if self.D is None else np.ascontiguousarray(self.D, dtype=float)
        w = _NONE1 if self.w is None else np.ascontiguousarray(self.w, dtype=float)
        return P, D, w

    def run(self, p, d, R, max_iterations: int, gtol=GTOL, xtol=XTOL, ftol=FTOL, stall: int | None = None):
        """Iterate; returns ``(p, d, R, iterations, reason or None, relative gradient, (cost, JtJ))``.

        ``stall``: give up (reason ``None``) after this many steps in a row that lower the cost by at most
        ``ftol`` of it while the relative gradient exceeds :data:`COST_GTOL` (module docstring); ``None``: never.
        """
        if fastpath.fast():
            return self._run_compiled(p, d, R, max_iterations, gtol, xtol, ftol, stall)
        cost, A, g, basis = self.evaluate(p, d, R)
        m = len(self.P)
        lam = 1e-4
        stalled = settled = 0
        for it in range(max_iterations + 1):
            diag = np.maximum(np.diag(A), 1e-300)
            rel_g = float(np.max(np.abs(g) / np.sqrt(diag * max(cost, 1e-300)))) if cost > 0 else 0.0
            if rel_g <= gtol:
                return p, d, R, it, "gradient", rel_g, (cost, A)
            if cost <= m * (1e-13 * self.scale) ** 2:  # residuals at rounding level: exact data
                return p, d, R, it, "exact", rel_g, (cost, A)
            if it == max_iterations:
                return p, d, R, it, None, rel_g, (cost, A)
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
                cost2, finish = staged_normal_equations(self.P, self.D, self.w, p2, d2, R2, keep_rows=self.keep_rows)
                if cost2 <= cost:  # the Jacobian only for a step taken
                    _, A2, g2, basis2, *rows = finish()
                    if rows and rows[0] is not None:
                        self._rows = (p2, d2, R2, *rows[0], basis2)
                    break
                lam *= 4.0
                if lam > 1e16:  # no step lowers the cost: a minimum to rounding, if the gradient agrees
                    return p, d, R, it, ("cost" if rel_g <= COST_GTOL else None), rel_g, (cost, A)
            # a small step only counts when it is (nearly) a Gauss-Newton step, not one damped to nothing
            small = lam <= 1e-2 and np.abs(step[:2]).max() <= xtol and np.abs(step[2:]).max() <= xtol * self.scale
            flat = cost - cost2 <= ftol * cost
            p, d, R, A, g, basis, cost = p2, d2, R2, A2, g2, basis2, cost2
            lam = max(lam / 3.0, 1e-12)
            if small and flat:
                return p, d, R, it + 1, "step", rel_g, (cost, A)
            stalled = stalled + 1 if flat and rel_g > COST_GTOL else 0
            if stall is not None and stalled >= stall:  # the linearisation does not describe the cost
                return p, d, R, it + 1, None, rel_g, (cost, A)
            settled = settled + 1 if flat and rel_g <= COST_GTOL else 0
            if settled >= SETTLED:  # a minimum flat to rounding (module docstring)
                return p, d, R, it + 1, "cost", rel_g, (cost, A)
        raise AssertionError("unreachable")  # pragma: no cover

    def _run_compiled(self, p, d, R, max_iterations, gtol, xtol, ftol, stall):
        """:meth:`run` on the fast path: the same iteration, compiled steps.

        Each trial step is one :func:`~bushing_pin.scan.cylinder_lm_jit.damped_step` and one compiled pass
        (:func:`~bushing_pin.scan.cylinder_jit.evaluate`).
        """
        P, D, w = self._inputs()
        ref = np.ascontiguousarray(self.ref, dtype=float)
        n = len(P)
        r_buf, cos_buf = np.empty(n), np.empty(n)
        keep = self.keep_rows
        k = self._rows
        if k is not None and k[0] is p and k[1] is d and k[2] == R:
            B = k[5]
            cost, A, g = row_sums(k[3], k[4], w)
        else:
            p = np.ascontiguousarray(p, dtype=float)
            B = basis_rows(np.ascontiguousarray(d, dtype=float))
            cost, A, g = evaluate(P, D, w, p, B, float(R), True, False, False, r_buf, cos_buf, _NONE5, _NONE1, _NONE1)
        cost = float(cost)
        exact = n * (1e-13 * self.scale) ** 2
        lam = 1e-4
        stalled = settled = 0
        for it in range(max_iterations + 1):
            c = max(cost, 1e-300)
            rel_g = max(abs(gk) / math.sqrt(max(ak, 1e-300) * c) for gk, ak in zip(g.tolist(), A.diagonal().tolist()))
            rel_g = rel_g if cost > 0 else 0.0
            if rel_g <= gtol:
                return p, d, R, it, "gradient", rel_g, (cost, A)
            if cost <= exact:  # residuals at rounding level: exact data
                return p, d, R, it, "exact", rel_g, (cost, A)
            if it == max_iterations:
                return p, d, R, it, None, rel_g, (cost, A)
            while True:
                p2, B2, R2, step, status = damped_step(A, g, lam, p, B, float(R), ref)
                if status == 1:
                    raise DegenerateInput(_SINGULAR.format("Singular matrix"))
                if status == 2:
                    raise DegenerateInput(_NON_FINITE)
                r2 = np.empty(n) if keep else r_buf
                JT = np.empty((5, n)) if keep else _NONE5
                cost2, A2, g2 = evaluate(P, D, w, p2, B2, R2, True, keep, False, r2, cos_buf, JT, _NONE1, _NONE1)
                if cost2 <= cost:  # the step is taken
                    d2 = B2[2].copy()
                    if keep:
                        self._rows = (p2, d2, R2, r2, JT, B2)
                    break
                lam *= 4.0
                if lam > 1e16:  # no step lowers the cost: a minimum to rounding, if the gradient agrees
                    return p, d, R, it, ("cost" if rel_g <= COST_GTOL else None), rel_g, (cost, A)
            s0, s1, s2, s3, s4 = step.tolist()
            small = (
                lam <= 1e-2 and max(abs(s0), abs(s1)) <= xtol and max(abs(s2), abs(s3), abs(s4)) <= xtol * self.scale
            )
            flat = cost - cost2 <= ftol * cost
            p, d, R, A, g, B, cost = p2, d2, R2, A2, g2, B2, float(cost2)
            lam = max(lam / 3.0, 1e-12)
            if small and flat:
                return p, d, R, it + 1, "step", rel_g, (cost, A)
            stalled = stalled + 1 if flat and rel_g > COST_GTOL else 0
            if stall is not None and stalled >= stall:  # the linearisation does not describe the cost
                return p, d, R, it + 1, None, rel_g, (cost, A)
            settled = settled + 1 if flat and rel_g <= COST_GTOL else 0
            if settled >= SETTLED:  # a minimum flat to rounding (module docstring)
                return p, d, R, it + 1, "cost", rel_g, (cost, A)
        raise AssertionError("unreachable")  # pragma: no cover


def range_weights(P: np.ndarray, D: np.ndarray, p: np.ndarray, d: np.ndarray, R: float, k: float) -> np.ndarray:
    """``1 / (cos_i sigma_i)^2`` (relative): a radial residual ``r`` is a range error ``r / |cos i|``.

    ``cos_i`` is taken where the ray enters the current cylinder, not at the measured point: it must
    not depend on the point's own range error (a weight correlated with the residual biases the fit).
    """
    _, cos = cylinder_residuals(P, D, p, d, R)
    return (cos * range_sigma_factor(cos, k)) ** -2


def normalised_range(P, D, p, d, R, k) -> np.ndarray:
    """Radial residual as a range error in units of the incidence-dependent noise (first order)."""
    radial, cos = radial_and_entry_cos(P, D, p, d, R)
    return radial * np.sqrt((cos * range_sigma_factor(cos, k)) ** -2)  # range_weights' from the same pass


def normalised_range_and_facing(P, D, p, d, R, k) -> tuple[np.ndarray, np.ndarray]:
    """:func:`normalised_range` ``(n,)`` and :func:`~bushing_pin.scan.cylinder_model.facing` ``(n,)``, one pass."""
    radial, cos, face = ray_figures(P, D, p, d, R)
    return radial * np.sqrt((cos * range_sigma_factor(cos, k)) ** -2), face


def polish(P, D, start, centroid, scale, extent, max_iterations, k, first_order=False, stall=None):
    """LM on the inliers; with rays, rounds of frozen noise-model weights. Returns :meth:`Lm.run`'s tuple.

    ``stall``: :meth:`Lm.run`'s (the exact range phase that has the first-order form to fall back on).
    """
    p, d, R = start
    solver = Lm(P, None if first_order else D, None, centroid, scale, keep_rows=first_order)
    rounds = 1 if D is None or (k == 0 and not first_order) else WEIGHT_ROUNDS
    out = None
    total = 0
    for r in range(rounds):
        if D is not None and first_order:  # radial / |n . u| with the noise model
            solver.w = range_weights(P, D, p, d, R, k)
        elif D is not None and k > 0:  # exact range residual, noise-model weights
            _, cos = cylinder_residuals(P, D, p, d, R)
            solver.w = range_sigma_factor(cos, k) ** -2
        p_old, d_old, R_old = p, d, R
        out = solver.run(p, d, R, max_iterations, stall=stall)
        p, d, R, it, reason = out[:5]
        total += it
        if reason is None:
            return (*out[:3], total, *out[4:])
        moved = max(abs(R - R_old), np.linalg.norm(p - p_old), extent * np.linalg.norm(d - d_old))
        if rounds == 1 or (r > 0 and moved <= 1e-9 * scale):
            return (*out[:3], total, *out[4:])
    assert out is not None  # rounds >= 1
    return (*out[:3], total, None, *out[5:])  # the weights never settled


def robust_scale(z: np.ndarray, floor: float) -> tuple[float, float]:
    """Median and ``1.4826 MAD`` (at least ``floor``) of ``z``."""
    med = partition_median(z)
    return med, max(1.4826 * partition_median(np.abs(z - med)), floor)
