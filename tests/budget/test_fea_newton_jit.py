"""The compiled Newton iteration of the world's stiffness and the one-pass tracker model, against their references.

``fea_newton_kernel`` against the numpy formulation it replaced (kept here as the reference arithmetic): both
reach the root of the same four equations, so their log-scales agree to the rounding of the last Newton step
(the Jacobian's condition number ~150 times 1e-16: 1e-12 relative leaves a factor 50), and both give up on the
same inputs. ``tracker_model`` against the composition it folds (``perturbed_model``, the tracker frame,
``Manipulator.rooted_at``): the same operations, so the same model bit for bit.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bushing_pin.budget import prepare
from bushing_pin.budget.commissioning import fea_targets, tracker_model
from bushing_pin.budget.fea_newton_jit import fea_newton_kernel
from bushing_pin.calibration.identification import Spreads, perturbed_model, true_robot
from bushing_pin.model import Manipulator
from bushing_pin.world import TRACKER_FRAME


@pytest.fixture(scope="module")
def prepared(arm):
    return prepare(arm)


def newton_reference(P, rest, goal, start, max_iter=12):
    """The numpy Newton iteration (the fast path before the kernel)."""
    s = np.array(start, dtype=float)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        for _ in range(max_iter + 1):
            dd = P * np.exp(s)[None, :, None]
            d = rest + dd.sum(axis=1)
            total = np.sqrt(np.einsum("nj,nj->n", d, d))
            r = (np.column_stack([total, np.abs(d[:, 0])]) / goal - 1.0).reshape(4)
            cost = 0.5 * float(r @ r)
            if not np.isfinite(cost):
                return None
            if cost <= 1e-28:
                return s
            J = np.stack([np.einsum("nkj,nj->nk", dd, d) / total[:, None], np.sign(d[:, :1]) * dd[..., 0]], axis=1)
            try:
                s = s - np.linalg.solve((J / goal[:, :, None]).reshape(4, 4), r)
            except np.linalg.LinAlgError:
                return None
    return None


def _equations(prepared, error):
    targets = fea_targets(error)
    problem = dataclasses.replace(prepared.fea_equations, goal=np.array([v for r in targets for v in targets[r]]))
    P = np.ascontiguousarray(np.stack([problem.parts[r] for r in problem.ratios]), dtype=float)
    rest = np.ascontiguousarray(np.stack([problem.rest[r] for r in problem.ratios]), dtype=float)
    return P, rest, np.ascontiguousarray(problem.goal, dtype=float).reshape(2, 2)


@settings(max_examples=60, deadline=None)
@given(
    error=st.lists(st.floats(-0.03, 0.03), min_size=4, max_size=4),
    shift=st.lists(st.floats(-0.2, 0.2), min_size=4, max_size=4),
)
def test_the_kernel_reaches_the_references_root(prepared, error, shift):
    P, rest, goal = _equations(prepared, np.array(error))
    start = np.asarray(prepared.fea_start, dtype=float) + np.array(shift)
    want = newton_reference(P, rest, goal, start)
    got, ok = fea_newton_kernel(P, rest, goal, start, 12)
    assert ok == (want is not None)
    if ok:
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14)


def test_the_kernel_gives_up_on_non_finite_figures(prepared):
    P, rest, goal = _equations(prepared, np.zeros(4))
    _, ok = fea_newton_kernel(P, rest, goal, np.full(4, 800.0), 12)  # exp overflows
    assert not ok


def _composition(chain, layout, x, source):
    model, base = perturbed_model(chain, layout, x)
    while model.existFrame(TRACKER_FRAME):
        k = model.getFrameId(TRACKER_FRAME)
        frame = model.frames[k]
        frame.name = f"{TRACKER_FRAME}_nominal"
        model.frames[k] = frame
    model.addFrame(pin.Frame(TRACKER_FRAME, 0, 0, base.inverse(), pin.FrameType.OP_FRAME))
    return Manipulator(model, source).rooted_at(TRACKER_FRAME)


@pytest.mark.parametrize("seed", [0, 7])
@pytest.mark.parametrize("measurement", ["pose", "position"])
def test_tracker_model_is_the_composition_bit_for_bit(prepared, seed, measurement):
    chain = prepared.chain
    robot = true_robot(chain, Spreads(), seed)
    layout, x = robot.layout.with_measurement(measurement), robot.parameters(measurement, chain)
    a, b = _composition(chain, layout, x, "m"), tracker_model(chain, layout, x, "m")
    assert a.source == b.source
    assert a.model == b.model  # every joint placement, frame, inertia and the gravity
    assert [f.name for f in a.model.frames] == [f.name for f in b.model.frames]
    for f, g in zip(a.model.frames, b.model.frames):
        assert np.array_equal(f.placement.homogeneous, g.placement.homogeneous)
    for f, g in zip(a.model.jointPlacements, b.model.jointPlacements):
        assert np.array_equal(f.homogeneous, g.homogeneous)
    assert np.array_equal(a.model.gravity.vector, b.model.gravity.vector)


def test_tracker_model_at_the_nominal_base_is_not_rerooted(prepared):
    chain = prepared.chain
    layout = chain.layout("pose")
    x = np.zeros(layout.size)
    a, b = _composition(chain, layout, x, "m"), tracker_model(chain, layout, x, "m")
    assert a.source == b.source and a.model == b.model


def test_spreads_vector_is_a_fresh_copy(prepared):
    layout = prepared.chain.layout("pose")
    v = Spreads().vector(layout)
    v[:] = -1.0
    assert np.all(Spreads().vector(layout) >= 0)
