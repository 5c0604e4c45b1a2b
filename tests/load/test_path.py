"""The extraction path: starts on the hoisting holes, moves straight along -axis."""

from __future__ import annotations

import numpy as np
import pytest

from bushing_pin.errors import InvalidParameter, Unreachable
from bushing_pin.load.path import extraction_path, start_configuration
from bushing_pin.model import Manipulator
from bushing_pin.scene import Bushing


def test_start_holds_both_holes_with_the_boom_along_the_axis(arm):
    b = Bushing()
    q = start_configuration(arm, b)
    arm.check_configuration(q, within_limits=True)
    np.testing.assert_allclose(arm.frame_placement(q, "hook_tcp").translation, b.hook_target("lower"), atol=1e-9)
    np.testing.assert_allclose(arm.frame_placement(q, "upper_hook").translation, b.hook_target("upper"), atol=1e-9)
    np.testing.assert_allclose(arm.frame_placement(q, "hook_tcp").rotation[:, 1], b.direction, atol=1e-9)


def test_path_is_straight_along_minus_axis(arm, path):
    b = path.bushing
    for k, frame in enumerate(("hook_tcp", "upper_hook")):
        for i in (0, len(path.s) // 2, len(path.s) - 1):
            p = arm.frame_placement(path.Q[i], frame).translation  # Pinocchio, independent of the batched FK
            np.testing.assert_allclose(p, path.positions[i, k], atol=1e-12)
        steps = path.positions[:, k] - path.positions[0, k]
        np.testing.assert_allclose(steps, -path.s[:, None] * b.direction, atol=1e-12)
    np.testing.assert_allclose(path.positions, path.targets, atol=1e-9)
    assert path.s[-1] == pytest.approx(b.insertion_depth)
    for q in path.Q:
        arm.check_configuration(q, within_limits=True)


def test_arm_length_choices(arm):
    i6 = arm.joint_index("boom_translation")
    qmax = start_configuration(arm, Bushing(), "max")
    qmid = start_configuration(arm, Bushing(), "middle")
    assert qmid[i6] < qmax[i6]
    q = start_configuration(arm, Bushing(), 1.5)
    assert q[i6] == pytest.approx(1.5)
    with pytest.raises(Unreachable, match="boom_translation"):
        start_configuration(arm, Bushing(), 0.5)  # no room for the 1.2 m extraction
    with pytest.raises(InvalidParameter, match="arm_length"):
        start_configuration(arm, Bushing(), "longest")
    with pytest.raises(InvalidParameter, match="n = 1"):
        extraction_path(arm, n=1)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_on_a_calibrated_model_the_commanded_track_is_on_the_axis(arm, seed):
    """Issue 19 item 7: the commanded track was planned by retracting ``boom_translation`` from a
    hook-and-direction IK, so on a calibrated model the upper hook started ~8 mm off its hole and
    both hooks drifted off the axis as the boom retracted."""
    from bushing_pin.ik.refine import TOLERANCE
    from bushing_pin.scene import load_scene
    from bushing_pin.world import in_scene_frame
    from tests.load.conftest import calibrated_xml

    scene = load_scene(None)
    model = in_scene_frame(Manipulator.from_xml(calibrated_xml(arm, seed), f"calibrated {seed}"), scene)
    b = scene.bushing
    path = extraction_path(model, b, n=9)
    # the model is far enough from the nominal geometry that the naive plan misses by > 0.1 mm
    i6 = model.joint_index("boom_translation")
    naive = path.Q[0].copy()
    naive[i6] -= b.insertion_depth
    assert np.linalg.norm(model.frame_placement(naive, "hook_tcp").translation - path.targets[-1, 0]) > 1e-4
    # every sample: both rope mouths on their holes moved along the axis, to the IK's tolerance
    for i, q in enumerate(path.Q):
        model.check_configuration(q, within_limits=True)
        for k, frame in enumerate(("hook_tcp", "upper_hook")):
            p = model.frame_placement(q, frame).translation  # Pinocchio, independent of the batched FK
            np.testing.assert_allclose(p, path.positions[i, k], atol=1e-12)
            assert np.linalg.norm(p - path.targets[i, k]) <= TOLERANCE
    np.testing.assert_allclose(path.Q[0][i6] - path.Q[:, i6], path.s, atol=1e-12)  # the boom retracts by s
    assert path.to_dict()["max_fk_error_m"] <= TOLERANCE
