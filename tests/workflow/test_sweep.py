"""The coarse-to-fine collision check reproduces the dense one with fewer distance queries; the sag is not recomputed.

The reference is :meth:`CollisionChecker._check_dense` (every sample evaluated). Distances agree to the distance
solver's own warm-start noise (GJK starts from the previous query's answer: the same configuration queried after
different ones differs by up to about 1e-6 m, measured 7e-7 m on the plan), everything else exactly.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from bushing_pin.errors import CollisionError
from bushing_pin.workflow.collision import CollisionChecker
from bushing_pin.workflow.trajectory import line_path

#: The distance solver's run-to-run noise at one configuration (m), see the module docstring.
GJK_NOISE = 2e-6


def _same(fast, dense) -> None:
    assert fast.clearance.distance == pytest.approx(dense.clearance.distance, abs=GJK_NOISE)
    assert fast.bisections == dense.bisections
    assert fast.max_step == pytest.approx(dense.max_step, rel=1e-12, abs=1e-15)
    assert fast.samples <= dense.samples
    assert (fast.clearance.state, fast.clearance.label) == (dense.clearance.state, dense.clearance.label)


@pytest.mark.slow
def test_coarse_to_fine_matches_the_dense_check_on_the_plan(clear_arm, scene, replacement):
    plan = replacement.plan
    kf = plan.keyframes
    checker = CollisionChecker(clear_arm, scene.with_bushing(plan.fitted), q_hook=kf.hook, q_release=kf.release)
    fast_total = dense_total = 0
    for seg in plan.segments:
        dense = checker._check_dense(seg.state, seg.label, seg.t, seg.q, seg.bushing)
        fast = checker.check_segment(seg.state, seg.label, seg.t, seg.q, seg.bushing)
        _same(fast, dense)
        fast_total += fast.samples
        dense_total += dense.samples
    assert dense_total == sum(len(s.t) for s in plan.segments) + sum(c.bisections for c in plan.checks)
    assert fast_total < 0.3 * dense_total, (fast_total, dense_total)  # measured 595 of 5356 on the default plan


@pytest.mark.slow
def test_coarse_to_fine_matches_the_dense_check_near_obstacles(clear_arm, scene, replacement, rng):
    """Stretches of the plan resampled coarser or finer and pushed off it: clear, bisected and refused ones agree."""
    plan = replacement.plan
    kf = plan.keyframes
    checker = CollisionChecker(clear_arm, scene.with_bushing(plan.fitted), q_hook=kf.hook, q_release=kf.release)
    outcomes = {"clear": 0, "bisected": 0, "skipped": 0, "refused": 0}
    lo, hi = np.asarray(clear_arm.lower), np.asarray(clear_arm.upper)
    moving = [s for s in plan.segments if len(s.t) >= 10]
    for _ in range(40):
        seg = moving[int(rng.integers(len(moving)))]
        i, j = sorted(rng.choice(len(seg.t), 2, replace=False))
        n = int(rng.integers(3, 80))
        push = rng.normal(0.0, 0.04, clear_arm.nq) * (hi - lo) * float(rng.random() < 0.5)
        q = np.clip(np.linspace(seg.q[i], seg.q[j], n) + np.linspace(0.0, 1.0, n)[:, None] * push, lo, hi)
        t = np.linspace(0.0, 10.0, n)
        try:
            dense = checker._check_dense("test", "line", t, q, seg.bushing)
        except CollisionError as exc:
            with pytest.raises(CollisionError) as got:
                checker.check_segment("test", "line", t, q, seg.bushing)
            assert str(got.value).split(" (distance")[0] == str(exc).split(" (distance")[0]  # same pair and where
            outcomes["refused"] += 1
            continue
        fast = checker.check_segment("test", "line", t, q, seg.bushing)
        _same(fast, dense)
        outcomes["clear"] += 1
        outcomes["bisected"] += dense.bisections > 0
        outcomes["skipped"] += fast.samples < dense.samples
    assert all(v > 0 for v in outcomes.values()), outcomes  # every branch was exercised


def test_line_path_evaluates_the_deflection_once_per_configuration(arm):
    """A sample's converged configuration is the next sample's start: its sag is not computed twice in a row."""
    calls: list[bytes] = []

    def deflection(q: np.ndarray) -> np.ndarray:
        calls.append(np.asarray(q, dtype=float).tobytes())
        return np.array([0.0, 0.0, -0.004]) * (1.0 + 0.1 * float(q[arm.joint_index("boom_translation")]))

    q0 = arm.neutral()
    q0[arm.joint_index("luffing")] = 0.3
    q0[arm.joint_index("boom_translation")] = 0.5
    Q, _ = line_path(arm, q0, np.array([1.0, 0.0, 0.0]), 0.05, deflection=deflection)
    assert len(Q) == 11 and calls
    assert all(a != b for a, b in itertools.pairwise(calls))  # never the same configuration twice in a row
    assert len(calls) < 4 * len(Q)
