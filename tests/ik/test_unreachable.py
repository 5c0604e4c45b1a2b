"""Unreachable targets name the right joint and amount; bad input is rejected with a clear message."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bushing_pin.errors import InvalidParameter, JointLimitError, UnknownName
from bushing_pin.ik import BOOM, solve, solve_batch
from bushing_pin.ik.geometry import CHASSIS_OF_AXIS

DELTA = 1e-6  # m: "just outside"


def _boundary_cases(arm, rng, n_per_case=4):
    """Targets on the workspace boundary: chassis joint j at a limit with the boom at the end of its range.

    Returns (q, axis, sign): pushing the target by ``sign * DELTA`` along base axis ``axis`` leaves the
    workspace through joint ``CHASSIS_OF_AXIS[axis]``'s limit.
    """
    lo, up = arm.lower, arm.upper
    cases = []
    for axis, j in enumerate(CHASSIS_OF_AXIS):
        for side in ("lower", "upper"):
            made = 0
            while made < n_per_case:
                q = 0.5 * (lo + up) + rng.uniform(-0.2, 0.2, 7) * (up - lo)
                q[3] = rng.uniform(-2.5, 2.5)
                q[4] = rng.uniform(0.0, 0.9)
                b = np.array([-math.sin(q[3]) * math.cos(q[4]), math.cos(q[3]) * math.cos(q[4]), math.sin(q[4])])
                if abs(b[axis]) < 0.2:
                    continue
                q[j] = lo[j] if side == "lower" else up[j]
                # theta_j = r - L b: pushing the target out past the limit needs L beyond its range
                longer = (b[axis] > 0) == (side == "upper")
                q[5], q[6] = (up[5], lo[6]) if longer else (lo[5], up[6])
                cases.append((q, axis, 1.0 if side == "upper" else -1.0, j))
                made += 1
    return cases


def test_just_outside_a_chassis_limit_names_that_joint(arm, rng):
    for q, axis, sign, j in _boundary_cases(arm, rng):
        oMf = arm.frame_placement(q)
        p, b = oMf.translation.copy(), oMf.rotation[:, 1].copy()
        solve(arm, p, b)  # on the boundary: reachable
        inside = p.copy()
        inside[axis] -= sign * DELTA
        solve(arm, inside, b)
        outside = p.copy()
        outside[axis] += sign * DELTA
        with pytest.raises(JointLimitError) as info:
            solve(arm, outside, b)
        err = info.value
        name = arm.joint_names[j]
        assert name in err.joints and name in str(err)
        assert err.excess[err.joints.index(name)] == pytest.approx(DELTA, rel=1e-3)
        assert "boom_translation" in err.joints and "hook_telescope" in err.joints  # the boom is at its end
        res = solve_batch(arm, np.array([outside, inside]), np.array([b, b]))
        assert res.reachable.tolist() == [False, True]
        assert set(res.failing[0]) == {j, BOOM}
        assert name in res.failing_names(0)


def test_just_outside_the_luffing_limit(arm):
    t5 = arm.upper[4] + 1e-6
    b = [0.0, math.cos(t5), math.sin(t5)]
    with pytest.raises(JointLimitError, match="luffing") as info:
        solve(arm, [0.0, 2.0, 3.0], b)
    assert info.value.joints == ("luffing",)
    assert info.value.excess[0] == pytest.approx(1e-6, rel=1e-3)
    res = solve_batch(arm, [[0.0, 2.0, 3.0]], [b])
    assert not res.reachable[0] and res.failing_joint[0] == 4


def test_just_outside_the_turntable_limit(arm):
    t4 = arm.upper[3] + 1e-6
    b = [-math.sin(t4) * math.cos(0.3), math.cos(t4) * math.cos(0.3), math.sin(0.3)]
    with pytest.raises(JointLimitError, match="turntable") as info:
        solve(arm, [0.0, 0.0, 2.0], b)
    assert "turntable" in info.value.joints
    res = solve_batch(arm, [[0.0, 0.0, 2.0]], [b])
    assert not res.reachable[0] and res.failing_joint[0] == 3


def test_fixed_joint_conflict_is_reported(arm):
    q = np.array([0.2, 0.5, 0.4, 0.3, 0.4, 1.0, 0.3])
    oMf = arm.frame_placement(q)
    with pytest.raises(JointLimitError, match="fixed at"):
        solve(arm, oMf.translation, oMf.rotation[:, 1], fix={"vertical_lift": 0.4, "longitudinal_slide": 1.0})


@pytest.mark.parametrize(
    ("kwargs", "error", "words"),
    [
        ({"position": [0.0, np.nan, 1.0]}, InvalidParameter, "NaN or inf"),
        ({"position": [0.0, np.inf, 1.0]}, InvalidParameter, "NaN or inf"),
        ({"position": [0.0, 1.0]}, InvalidParameter, r"shape \(3,\)"),
        ({"position": "abc"}, InvalidParameter, "3 numbers"),
        ({"direction": [0.0, 0.0, 0.0]}, InvalidParameter, "non-zero"),
        ({"direction": [np.nan, 1.0, 0.0]}, InvalidParameter, "NaN or inf"),
        ({"direction": np.ones((3, 1))}, InvalidParameter, "shape"),
        ({"fix": {"wheel": 1.0}}, UnknownName, "unknown joint 'wheel'"),
        ({"fix": {"hook_telescope": 1.5}}, InvalidParameter, r"outside its limits \[0, 1.2\]"),
        ({"fix": {"hook_telescope": float("nan")}}, InvalidParameter, "not finite"),
        ({"near": np.zeros(6)}, InvalidParameter, r"near must have shape \(7,\)"),
        ({"near": np.zeros(7), "weights": -np.ones(7)}, InvalidParameter, "weights must be >= 0"),
        ({"policy": "closest"}, InvalidParameter, "policy must be one of"),
        ({"policy": "nearest"}, InvalidParameter, "needs near"),
    ],
)
def test_bad_input_is_rejected(arm, kwargs, error, words):
    args = {"position": [0.0, 1.0, 2.0], "direction": [0.0, 1.0, 0.2], **kwargs}
    with pytest.raises(error, match=words):
        solve(arm, args.pop("position"), args.pop("direction"), **args)


def test_batch_rejects_bad_input(arm):
    with pytest.raises(InvalidParameter, match=r"\(N, 3\)"):
        solve_batch(arm, np.zeros((4, 2)), np.zeros((4, 2)))
    with pytest.raises(InvalidParameter, match="same shape"):
        solve_batch(arm, np.zeros((4, 3)), np.ones((3, 3)))
    with pytest.raises(InvalidParameter, match="row 1"):
        solve_batch(arm, np.zeros((2, 3)), np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]))
    with pytest.raises(InvalidParameter, match="row 0"):
        solve_batch(arm, np.array([[np.nan, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
