"""Closed-form IK for a full placement of ``hook_tcp``: the rotation ``Rz(theta4) Rx(theta5)`` fixes the branch.

:func:`solve_pose` splits the target rotation into the turntable and luffing angles (:func:`split_rotation`)
and hands the position and the boom direction to :func:`~bushing_pin.ik.analytic.solve_target` (exact model)
or the refinement (calibrated model).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from bushing_pin.errors import InvalidParameter, Unreachable
from bushing_pin.ik.analytic import _policy, refined, solve_target
from bushing_pin.ik.geometry import geometry_and_scratch
from bushing_pin.ik.messages import deg as _deg
from bushing_pin.ik.solution import IkSolution
from bushing_pin.ik.target import as_configuration, as_fix, as_position, as_weights
from bushing_pin.model import Manipulator
from bushing_pin.spatial import rotation_angle


def split_rotation(R: np.ndarray) -> tuple[float, float, float]:
    """``(theta4, theta5, residual)`` of the rotation ``Rz(theta4) Rx(theta5)`` closest to ``R``'s columns.

    theta4 comes from the x axis ``(c4, s4, 0)``, theta5 from the bottom row ``(0, s5, c5)``; the residual
    is the angle of ``(Rz Rx)^T R`` (rad).
    """
    t4 = math.atan2(R[1, 0], R[0, 0])
    t5 = math.atan2(R[2, 1], R[2, 2])
    Rh = pin.utils.rotate("z", t4) @ pin.utils.rotate("x", t5)
    return t4, t5, rotation_angle(Rh.T @ R)


def solve_pose(
    arm: Manipulator,
    oMtool: pin.SE3,
    *,
    orientation_tolerance: float = 1e-9,
    fix: Mapping[str, float] | None = None,
    near: object = None,
    weights: object = None,
    policy: str | None = None,
) -> IkSolution:
    """Closed-form IK for a full placement of ``hook_tcp``.

    The rotation must be ``Rz(theta4) Rx(theta5)``: that fixes the branch. Other arguments as :func:`solve`.

    Args:
        arm: the manipulator (nominal or calibrated URDF).
        oMtool: target placement of ``hook_tcp`` in ``base_link``.
        orientation_tolerance: largest accepted angle between the rotation and ``Rz Rx`` (rad).
        fix: joints to hold (m, rad), as in :func:`solve`.
        near: ``(7,)`` configuration to stay close to (m, rad), as in :func:`solve`.
        weights: ``(7,)`` weights of the distance to ``near``, as in :func:`solve`.
        policy: ``"middle"`` or ``"nearest"``, as in :func:`solve`.

    Raises:
        Unreachable: the rotation is not of the form ``Rz Rx`` (the message gives the residual).
        JointLimitError: as :func:`solve`.
    """
    if not isinstance(oMtool, pin.SE3):
        raise InvalidParameter(f"oMtool must be a pinocchio.SE3, got {type(oMtool).__name__}")
    R = np.array(oMtool.rotation)
    if not np.all(np.isfinite(R)) or abs(np.linalg.det(R) - 1.0) > 1e-6:
        raise InvalidParameter(f"oMtool.rotation is not a rotation matrix: {R.tolist()}")
    t4, t5, residual = split_rotation(R)
    if residual > orientation_tolerance and geometry_and_scratch(arm)[1].exact:
        raise Unreachable(
            f"rotation is not of the form Rz(theta4) Rx(theta5): the nearest such rotation (theta4 = {_deg(t4)}, "
            f"theta5 = {_deg(t5)}) is {_deg(residual)} away (tolerance {orientation_tolerance:.3g} rad); the hook "
            "frame's x axis must stay horizontal"
        )
    geo, scratch = geometry_and_scratch(arm)
    p = as_position(oMtool.translation, "oMtool.translation").tolist()
    fixd = as_fix(fix, geo.names, geo.lower, geo.upper)
    near_q = None if near is None else as_configuration(near, 7, "near")
    w = as_weights(weights, 7)
    if not scratch.exact:
        # the model's rotations are a 2-D family near Rz Rx in base_link: aim the boom (R's y axis), then judge R
        t4b, t5b, _ = split_rotation(scratch.oMbase.rotation.T @ R)
        sol = refined(arm, geo, scratch, p, R[:, 1].tolist(), fixd, near_q, w, _policy(policy, near_q), R, (t4b, t5b))
        if sol.rotation_error is not None and sol.rotation_error > max(orientation_tolerance, 1e-9):
            raise Unreachable(
                f"the model reaches the position and the boom direction, but its rotation is "
                f"{_deg(sol.rotation_error)} from oMtool's (tolerance {orientation_tolerance:.3g} rad): on this model "
                "the hook frame's rotation about the boom is not free"
            )
        return sol
    b = [-math.sin(t4) * math.cos(t5), math.cos(t4) * math.cos(t5), math.sin(t5)]
    return solve_target(arm, p, b, fixd, near_q, w, _policy(policy, near_q), angles=(t4, t5), rotation=R)
