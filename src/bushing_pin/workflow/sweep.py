"""Coarse-to-fine collision check of a sampled segment: fewer distance queries, the same certificate and report.

:meth:`~bushing_pin.workflow.collision.CollisionChecker.check_segment` evaluates the distances of every pair at
every sample (and at bisection midpoints). Most samples are far from anything: their distances are implied by
their neighbours'. :func:`check_coarse_to_fine` evaluates only the samples the bound cannot settle:

* per pair ``p`` and interval ``j`` (samples ``j, j+1``) the checker's bound ``delta[j, p]`` (m) limits how far
  any point of one body moves relative to the other (:meth:`CollisionChecker._delta`, with the levers of both
  samples); over a stretch of samples ``a..k`` the bounds add (triangle inequality),
  ``D_p(a, k) = sum_{j=a}^{k-1} delta[j, p]``, so ``d_p(q_k) >= LB_p(k) = max(d_p(q_a) - D_p(a, k),
  d_p(q_b) - D_p(k, b))`` from the two evaluated ends ``a < k < b``;
* the interior of a stretch is skipped when, for every pair and every interior sample, ``LB_p(k)`` is above the
  smallest distance found so far (plus 3 x the tie tolerance; or the pair has not moved relative to itself
  since ``a``: ``D_p(a, k) = 0``, its distance is ``d_p(q_a)``), and every interval of the stretch satisfies
  ``max(LB_p(j), LB_p(j + 1)) - delta[j, p] >= margin``, the dense check's certificate with lower bounds in
  place of distances. Otherwise the middle sample is evaluated and both halves are refined;
* intervals whose two ends were evaluated are then certified exactly as the dense check does (bisection),
  in time order, and the closest approach is chosen by the dense check's rule over the evaluated samples.

What this proves: a skipped sample is at least ``LB`` from everything (>= the margin), a skipped interval is one
the dense check certifies without bisection, and no skipped sample can be the closest approach (its distance
exceeds the one chosen). So the certificate, the closest approach (distance, pair, time, configuration), the
bisections and the largest certified step are the dense check's; only ``samples`` (distance queries) is smaller.
(Distances to the solver's run-to-run noise: GJK starts from its previous answer, so the same configuration
queried after different ones differs by up to about 1e-6 m, in the dense check repeated as well; on a plateau of
equal distances that noise alone decides which sample is reported.)
A sample below the margin or an interval that cannot be certified falls back to the dense check, whose refusal
names the first offending sample in time order.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from bushing_pin.decisions import TIE_RTOL, argbest
from bushing_pin.errors import CollisionError

if TYPE_CHECKING:
    from bushing_pin.workflow.collision import CollisionChecker


@dataclass(frozen=True)
class Clearance:
    """Smallest distance seen in a set of samples.

    Attributes:
        distance: minimum distance (m) over the samples and pairs.
        pair: the two bodies (geometry names).
        state, label: where (workflow state and segment).
        time: time of the sample from the segment start (s).
        q: ``(nq,)`` configuration at that sample (m, rad).
    """

    distance: float
    pair: tuple[str, str]
    state: str
    label: str
    time: float
    q: tuple[float, ...]

    def to_dict(self) -> dict:
        """JSON form (SI)."""
        return {
            "distance_m": self.distance,
            "pair": list(self.pair),
            "state": self.state,
            "label": self.label,
            "time_s": self.time,
            "q": list(self.q),
        }


@dataclass
class _Work:
    """What checking one segment has done so far: samples, bisections, largest certified point step (m)."""

    samples: int = 0
    bisections: int = 0
    max_step: float = 0.0


@dataclass
class _Closest:
    """The closest approach found so far: distance (m), pair (geometry indices), time (s), configuration."""

    distance: float
    pair: tuple[int, int]
    time: float
    q: np.ndarray


@dataclass(frozen=True)
class SegmentCheck:
    """Outcome of checking one segment: minimum clearance and the work done."""

    clearance: Clearance
    samples: int
    bisections: int
    max_step: float = field(default=0.0)

    def to_dict(self) -> dict:
        """JSON form."""
        return {
            "clearance": self.clearance.to_dict(),
            "samples_checked": self.samples,
            "bisections": self.bisections,
            "max_point_step_m": self.max_step,
        }


#: A skipped sample's lower bound must exceed the smallest distance found by this much (m): 3 x the tie band of
#: the dense check's "first sample of a plateau" rule, so that no skipped sample could have been chosen.
SKIP_SLACK = 3.0 * TIE_RTOL


class _BelowMargin(Exception):
    """A sample closer than the margin: the dense check words the refusal."""


def levers_along(checker: CollisionChecker, Q: np.ndarray) -> np.ndarray:
    """:meth:`CollisionChecker._levers` of every configuration of ``Q`` ``(N, nq)``: ``(N, nq)`` (m; 1 for prismatic).

    Per configuration one joint-Jacobian pass (it also places the joints); the bounding-sphere centres and their
    distances from every revolute axis are then computed for all configurations at once.
    """
    out = np.ones((len(Q), checker.arm.nq))
    rev = checker._rev
    if not len(rev) or not len(Q):
        return out
    n_joints = checker.arm.model.njoints
    R, P = np.empty((len(Q), n_joints, 3, 3)), np.empty((len(Q), n_joints, 3))
    V, W = np.empty((len(Q), len(rev), 3)), np.empty((len(Q), len(rev), 3))
    oMi = checker.kin.data.oMi
    for k, q in enumerate(Q):
        J = checker.kin.joint_jacobians(q)  # also places the joints (oMi)
        for i in range(n_joints):
            R[k, i], P[k, i] = oMi[i].rotation, oMi[i].translation
        V[k], W[k] = J[:3, rev].T, J[3:, rev].T
    g = checker._moving
    j = checker.joint_of[g]
    centres = np.sum(R[:, j] * checker._local[g][None, :, None, :], axis=-1) + P[:, j]  # (N, G, 3) sphere centres
    rel = centres[:, None, :, :] - _cross(W, V)[:, :, None, :]  # (N, R, G, 3) from a point of each axis
    dist = np.sqrt(np.sum(_cross(rel, W[:, :, None, :]) ** 2, axis=-1)) + checker.radius_of[g]
    dist = np.where(checker._distal[None], dist, -np.inf)
    out[:, rev] = np.where(np.asarray(checker._distal.any(axis=1))[None], dist.max(axis=-1), 0.0)
    return out


def interval_deltas(checker: CollisionChecker, q: np.ndarray, levers: np.ndarray) -> np.ndarray:
    """``(N - 1, n_pairs)`` the checker's displacement bound of every pair on every interval (m).

    Row ``j`` equals ``checker._delta(q[j], q[j + 1], np.maximum(levers[j], levers[j + 1]))``.
    """
    dq = np.abs(np.diff(q, axis=0))
    rot = dq[:, checker.revolute].sum(axis=1)
    c = dq * np.maximum(levers[:-1], levers[1:]) / np.maximum(1e-9, 1.0 - rot)[:, None]
    cum = np.concatenate([np.zeros((len(dq), 1)), np.cumsum(c, axis=1)], axis=1)
    return cum[:, checker.pair_hi] - cum[:, checker.pair_lo]


def _skippable(dist_a, dist_b, cum, a: int, b: int, delta: np.ndarray, best: float, margin: float) -> bool:
    """Whether the samples strictly between ``a`` and ``b`` need no evaluation (module docstring)."""
    Da = cum[a + 1 : b] - cum[a]  # (n, P): bound from a to each interior sample
    Db = cum[b] - cum[a + 1 : b]
    with np.errstate(invalid="ignore"):  # inf - inf cannot occur (bounds are finite); inactive pairs stay inf
        lb = np.maximum(dist_a - Da, dist_b - Db)
    if not np.all((lb > best + SKIP_SLACK) | (Da == 0.0)):
        return False
    ends = np.vstack([dist_a, lb, dist_b])  # (n + 2, P): lower bounds at a..b
    return bool(np.all(np.maximum(ends[:-1], ends[1:]) - delta[a:b] >= margin))


def check_coarse_to_fine(
    checker: CollisionChecker, state: str, label: str, t: np.ndarray, q: np.ndarray, mode: str
) -> SegmentCheck:
    """The dense check's result with fewer distance queries (module docstring); same arguments and raises."""
    n = len(q)
    levers = levers_along(checker, q)
    delta = interval_deltas(checker, q, levers)
    cum = np.vstack([np.zeros(delta.shape[1]), np.cumsum(delta, axis=0)])
    dist: dict[int, np.ndarray] = {}
    found = [np.inf]

    def ev(k: int) -> None:
        d = checker.distances(q[k], mode)
        if d.min() < checker.margin:
            raise _BelowMargin
        dist[k] = d
        found[0] = min(found[0], float(d.min()))

    try:
        ev(0)
        ev(n - 1)
        stack = [(0, n - 1)]
        while stack:
            a, b = stack.pop()
            if b - a < 2 or _skippable(dist[a], dist[b], cum, a, b, delta, found[0], checker.margin):
                continue
            m = (a + b) // 2
            ev(m)
            stack += [(m, b), (a, m)]
        return certify_in_order(checker, state, label, t, q, mode, dist, levers, delta, extra_samples=len(dist))
    except (_BelowMargin, CollisionError):
        return checker._check_dense(state, label, t, q, mode)


def certify_in_order(
    checker: CollisionChecker,
    state: str,
    label: str,
    t: np.ndarray,
    q: np.ndarray,
    mode: str,
    known: dict[int, np.ndarray] | None = None,
    levers: np.ndarray | None = None,
    delta: np.ndarray | None = None,
    extra_samples: int = 0,
) -> SegmentCheck:
    """Visit the samples in time order, certify every interval between two visited samples (bisecting).

    ``known``: the distances of the samples already evaluated (the others are skipped: proven clear, see
    :mod:`~bushing_pin.workflow.sweep`), with ``levers`` at every sample and ``delta`` the bound of every
    interval; ``None``: every sample is evaluated here (the dense check).
    """
    best = _Closest(np.inf, (0, 0), 0.0, q[0])
    work = _Work(samples=extra_samples)

    def visit(dist: np.ndarray, qk: np.ndarray, tk: float) -> None:
        k = argbest(dist, maximise=False)  # equal distances (symmetric pairs): the first pair
        if dist[k] < best.distance - TIE_RTOL:  # a plateau: its first sample, on every CPU
            best.distance, best.pair, best.time, best.q = float(dist[k]), tuple(checker.pairs[k]), tk, qk.copy()
        if dist[k] < checker.margin:
            raise checker._refusal(state, label, t, q, tk, qk, dist, k, mode)

    def evaluate(qk: np.ndarray, tk: float) -> tuple[np.ndarray, np.ndarray]:
        dist = checker.distances(qk, mode)
        work.samples += 1
        visit(dist, qk, tk)
        return dist, checker._levers(qk)

    def certify(qa, ta, da, la, qb, tb, db, lb, depth):
        delta = checker._delta(qa, qb, np.maximum(la, lb))
        work.max_step = max(work.max_step, float(delta.max(initial=0.0)))
        ok = np.maximum(da, db) - delta >= checker.margin
        if ok.all():
            return
        if depth >= checker.max_depth:
            k = int(np.flatnonzero(~ok)[0])
            a, b = (checker.names[g] for g in checker.pairs[k])
            raise CollisionError(
                f"cannot certify clearance >= {checker.margin * 1e3:.1f} mm between {a} and {b} "
                f"in state {state}, segment {label!r}, t = {ta:.2f}-{tb:.2f} s"
            )
        work.bisections += 1
        qm, tm = 0.5 * (qa + qb), 0.5 * (ta + tb)
        dm, lm = evaluate(qm, tm)
        certify(qa, ta, da, la, qm, tm, dm, lm, depth + 1)
        certify(qm, tm, dm, lm, qb, tb, db, lb, depth + 1)

    if known is None:
        d_prev, l_prev = evaluate(q[0], float(t[0]))
        for k in range(1, len(q)):
            d_next, l_next = evaluate(q[k], float(t[k]))
            certify(q[k - 1], float(t[k - 1]), d_prev, l_prev, q[k], float(t[k]), d_next, l_next, 0)
            d_prev, l_prev = d_next, l_next
    else:
        assert levers is not None and delta is not None
        work.max_step = float(delta.max(initial=0.0))  # every interval's bound, skipped or not
        visit(known[0], q[0], float(t[0]))
        for k in range(1, len(q)):
            if k in known:
                visit(known[k], q[k], float(t[k]))
                if k - 1 in known:
                    certify(
                        q[k - 1], float(t[k - 1]), known[k - 1], levers[k - 1], q[k], float(t[k]), known[k],
                        levers[k], 0,
                    )  # fmt: skip
    a, b = (checker.names[g] for g in best.pair)
    clear = Clearance(best.distance, (a, b), state, label, best.time, tuple(float(x) for x in best.q))
    return SegmentCheck(clear, work.samples, work.bisections, work.max_step)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` over the last axis (3), broadcast (NumPy's ``cross`` without its per-call overhead)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


__all__ = [
    "SKIP_SLACK",
    "Clearance",
    "SegmentCheck",
    "certify_in_order",
    "check_coarse_to_fine",
    "interval_deltas",
    "levers_along",
]
