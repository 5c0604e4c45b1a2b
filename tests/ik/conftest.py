"""Fixtures of the IK tests: random reachable targets and an independent chassis helper."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from bushing_pin import TOOL_FRAME, Manipulator, ScrewModel

N_TARGETS = 10_000


@pytest.fixture(scope="session")
def targets(arm: Manipulator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Q, P, B)``: 10,000 random configurations within limits and their hook positions and boom
    directions, from the POE model (independent of the closed form under test)."""
    Q = arm.random_configuration(np.random.default_rng(3), N_TARGETS)
    R, P = ScrewModel.from_pinocchio(arm.model, TOOL_FRAME).fk_batch(Q)
    return Q, P, R[:, :, 1].copy()


def pinocchio_fk(arm: Manipulator, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hook positions ``(N, 3)`` and boom directions ``(N, 3)`` from Pinocchio, one call per row."""
    model, data = arm.model, arm.model.createData()
    fid = arm.frame_id(TOOL_FRAME)
    P = np.empty((len(Q), 3))
    B = np.empty((len(Q), 3))
    for i, q in enumerate(Q):
        pin.forwardKinematics(model, data, q)
        oMf = pin.updateFramePlacement(model, data, fid)
        P[i] = oMf.translation
        B[i] = oMf.rotation[:, 1]
    return P, B


def angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise angle between unit vectors (rad)."""
    return np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1), np.sum(u * v, axis=-1))


def chassis_for(arm: Manipulator, p: np.ndarray, q_upper: np.ndarray) -> np.ndarray:
    """The chassis joints (theta1, theta2, theta3) that put the hook at ``p`` given joints 4..7.

    Independent of the closed form: the chassis joints are pure base-frame translations (+y, +x, +z),
    so they are ``p`` minus Pinocchio's FK with the chassis at zero.
    """
    q = np.concatenate(([0.0, 0.0, 0.0], q_upper))
    off = arm.frame_placement(q).translation
    d = p - off
    return np.array([d[1], d[0], d[2]])
