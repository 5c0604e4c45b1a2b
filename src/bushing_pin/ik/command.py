"""One IK request as the ``ik`` command states it: the fixed joints, the closed form or the numeric IK.

:func:`fixed_joints` reads ``JOINT=VALUE`` assignments (each in its joint's unit); :func:`solve_request`
solves the target with the closed form (policy, ``near``, weights) or the numeric IK (refusing a
result that did not converge) and gives the JSON and the text of the answer.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from bushing_pin.dimensions import parse_assignment
from bushing_pin.errors import ConvergenceError, InvalidParameter
from bushing_pin.ik.analytic import solve
from bushing_pin.ik.numeric import solve_numeric
from bushing_pin.ik.report_text import closed_form_ik_text, numeric_ik_text
from bushing_pin.model import TOOL_FRAME
from bushing_pin.units import joint_quantity

if TYPE_CHECKING:
    from bushing_pin.model import Manipulator


@dataclass(frozen=True)
class IkAnswer:
    """The answer to one IK request.

    Attributes:
        out: the JSON form (SI: m, rad) of the solution, without the target.
        target: the target's JSON form: ``frame``, ``position_m`` (3,) and the unit ``direction`` (3,).
        lines: the answer for people (mm, deg).
    """

    out: dict[str, Any]
    target: dict[str, Any]
    lines: list[str]


def fixed_joints(arm: Manipulator, texts: Iterable[str]) -> dict[str, float]:
    """``{joint: value}`` (m for prismatic, rad for revolute joints) of ``JOINT=VALUE`` texts (units accepted).

    Raises:
        InvalidParameter: a malformed assignment, or a joint given twice.
    """
    kinds = {j.name: j.kind for j in arm.joints}
    fix: dict[str, float] = {}
    for text in texts:
        name, value = parse_assignment(text, lambda n: joint_quantity(kinds.get(n, "prismatic")))
        if name in fix:
            raise InvalidParameter(f"--fix {name} is given twice ({fix[name]:g} and {value:g}); give each joint once")
        fix[name] = value
    return fix


def solve_request(
    arm: Manipulator,
    position: Sequence[float],
    direction: Sequence[float],
    *,
    fix: dict[str, float],
    near: np.ndarray | None = None,
    weights: Sequence[float] | None = None,
    policy: str | None = None,
    numeric: bool = False,
) -> IkAnswer:
    """Joints that put ``hook_tcp`` at ``position`` (m, the model's world frame) with its y axis along ``direction``.

    Args:
        arm: the model.
        position: the target position (3,) (m).
        direction: the boom direction (3,) (any length).
        fix: joints held at values (m, rad).
        near: a configuration (nq,) (m, rad) to stay near; for the numeric IK its start and posture.
        weights: the closed form's weights of the distance to ``near`` (1/m^2, 1/rad^2).
        policy: the closed form's redundancy policy (default: nearest with ``near``, else middle).
        numeric: use the numeric IK (damped least squares) instead.

    Raises:
        Unreachable: the closed form finds no solution.
        ConvergenceError: the numeric IK did not converge (naming its errors and the joints at limits).
    """
    if numeric:
        res = solve_numeric(arm, position, direction, fix=fix, posture=near, q0=near)
        if not res.converged:
            raise ConvergenceError(
                f"numeric IK did not converge in {res.iterations} iterations ({res.restarts} restarts): position "
                f"error {res.position_error * 1e3:.3f} mm, direction error {math.degrees(res.direction_error):.4f} "
                f"deg; joints at limits: {', '.join(res.at_limits) or 'none'} (the target may be out of reach)"
            )
        out, lines = res.to_dict(), numeric_ik_text(arm, res)
    else:
        sol = solve(arm, position, direction, fix=fix, near=near, weights=weights, policy=policy)
        out, lines = sol.to_dict(), closed_form_ik_text(arm, sol)
    target = {
        "frame": TOOL_FRAME,
        "position_m": list(position),
        "direction": (np.asarray(direction) / np.linalg.norm(direction)).tolist(),
    }
    return IkAnswer(out, target, lines)
