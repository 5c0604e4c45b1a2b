"""Both hooks on their hoisting holes: the IK of the two rope mouths at once.

The bushing hangs from two hooks: ``hook_tcp`` (the lower hook, on the hook boom's end) and
``upper_hook`` (on the boom-translation link, ``d7 + theta7`` ahead). To hoist it both rope
mouths must be on their holes. :func:`solve_hooks` targets both positions (6 equations; the
boom then points from one hook to the other and the telescope sets their spacing), leaving
one redundancy (the boom length, chosen by the policy as in :func:`~bushing_pin.ik.solve`).

On the nominal model the closed form does it exactly (the upper hook lies on ``hook_tcp``'s
y axis): boom direction = the hooks' line, ``hook_telescope`` = spacing - d7. On a calibrated
model the same closed form seeds a Newton refinement on both hooks (:mod:`bushing_pin.ik.refine`),
so each hook lands where the model says it does: the upper hook too, which a
position-and-direction target would leave millimetres off when the model's upper hook is not
exactly on the boom's line.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Mapping

import numpy as np

from bushing_pin.errors import InvalidParameter
from bushing_pin.ik.analytic import _policy, refined, solve_target
from bushing_pin.ik.geometry import I_HOOK, UPPER_HOOK_FRAME, geometry_and_scratch
from bushing_pin.ik.solution import IkSolution
from bushing_pin.ik.target import as_configuration, as_fix, as_weights, vec3
from bushing_pin.model import TOOL_FRAME, Manipulator

HOOK_JOINT = "hook_telescope"


def hook_spacing_at_zero(arm: Manipulator) -> float:
    """Distance between the two rope mouths at ``hook_telescope = 0`` (m): ``d7`` on the nominal model."""
    oMf = arm.frame_placements(arm.neutral(), (TOOL_FRAME, UPPER_HOOK_FRAME))
    return float(np.linalg.norm(oMf[UPPER_HOOK_FRAME].translation - oMf[TOOL_FRAME].translation))


def telescope_for_spacing(arm: Manipulator, spacing: float) -> float:
    """``hook_telescope`` (m) that puts the model's rope mouths ``spacing`` (m) apart (``spacing - d7`` nominally).

    The spacing depends on ``hook_telescope`` alone (the upper hook rides on the boom-translation link,
    ``hook_tcp`` on the telescope); it is affine in it up to a calibrated model's small tilts, so the
    secant from two points (cached per arm) plus one Newton check reaches 1e-12 m.

    Raises:
        InvalidParameter: the spacing needs the telescope outside its limits.
    """
    j = arm.joint_index(HOOK_JOINT)
    s0, slope = _spacing_line(arm, j)
    t7 = (float(spacing) - s0) / slope
    for _ in range(4):
        err = float(spacing) - _spacing(arm, j, t7)
        if abs(err) < 1e-12:
            break
        t7 += err / slope
    lo, hi = float(arm.lower[j]), float(arm.upper[j])
    if not lo - 1e-12 <= t7 <= hi + 1e-12:
        raise InvalidParameter(
            f"hole spacing {spacing:.4f} m needs {HOOK_JOINT} = {t7:.4f} m, outside its limits [{lo}, {hi}] m"
        )
    return min(max(t7, lo), hi)


_LINES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _spacing(arm: Manipulator, j: int, t7: float) -> float:
    """Distance between the rope mouths with ``hook_telescope = t7`` and every other joint at 0 (m)."""
    _, scratch = geometry_and_scratch(arm)
    q = np.zeros(arm.nq)
    q[j] = t7
    scratch.kin.forward(q)
    a0, a1, a2 = scratch.kin.frame(scratch.fid).translation.tolist()
    b0, b1, b2 = scratch.kin.frame(scratch.upper_fid).translation.tolist()
    return math.sqrt((b0 - a0) ** 2 + (b1 - a1) ** 2 + (b2 - a2) ** 2)


def _spacing_line(arm: Manipulator, j: int) -> tuple[float, float]:
    """``(spacing at 0 (m), d spacing / d theta7)``, cached per arm."""
    line = _LINES.get(arm)
    if line is None:
        s0 = _spacing(arm, j, 0.0)
        line = _LINES[arm] = (s0, _spacing(arm, j, 1.0) - s0)
    return line


def solve_hooks(
    arm: Manipulator,
    lower: object,
    upper: object,
    *,
    fix: Mapping[str, float] | None = None,
    near: object = None,
    weights: object = None,
    policy: str | None = None,
) -> IkSolution:
    """IK of both rope mouths: ``hook_tcp`` at ``lower`` and ``upper_hook`` at ``upper``.

    Args:
        arm: the manipulator (nominal or calibrated URDF).
        lower: ``(3,)`` target of ``hook_tcp`` in the model's world (m).
        upper: ``(3,)`` target of ``upper_hook`` in the model's world (m).
        fix: joints to hold (m, rad); not ``hook_telescope``, which the spacing sets.
        near: ``(7,)`` configuration to stay close to (m, rad), as in :func:`~bushing_pin.ik.solve`.
        weights: ``(7,)`` weights of the distance to ``near``, as in :func:`~bushing_pin.ik.solve`.
        policy: ``"middle"`` or ``"nearest"``, as in :func:`~bushing_pin.ik.solve`.

    Returns:
        The solution; ``position_error`` is that of ``hook_tcp``, ``direction_error`` the angle between the
        boom and the line from ``lower`` to ``upper``.

    Raises:
        InvalidParameter: bad inputs, a fixed ``hook_telescope``, or a spacing beyond the telescope's range.
        JointLimitError: out of reach (names the binding joints).
    """
    p = vec3(lower, "lower hook target")
    pu = vec3(upper, "upper hook target")
    d = [pu[0] - p[0], pu[1] - p[1], pu[2] - p[2]]
    spacing = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    if spacing < 1e-6:
        raise InvalidParameter(f"the two hook targets {p} and {pu} m coincide; they must be the hole spacing apart")
    b = [d[0] / spacing, d[1] / spacing, d[2] / spacing]
    geo, scratch = geometry_and_scratch(arm)
    if fix and HOOK_JOINT in fix:
        raise InvalidParameter(f"{HOOK_JOINT} is set by the hook spacing ({spacing:.4f} m); do not fix it too")
    fixd = as_fix(fix, geo.names, geo.lower, geo.upper) if fix else {}
    near_q = None if near is None else as_configuration(near, 7, "near")
    w = as_weights(weights, 7)
    pol = _policy(policy, near_q)
    telescope = {I_HOOK: telescope_for_spacing(arm, spacing)}
    if scratch.exact:
        return solve_target(arm, p, b, {**fixd, **telescope}, near_q, w, pol, use_fast_path=False)

    return refined(arm, geo, scratch, p, b, fixd, near_q, w, pol, upper=pu, seed_fix=telescope)


def hook_positions(arm: Manipulator, q: np.ndarray) -> dict[str, np.ndarray]:
    """Rope-mouth positions of both hooks at ``q``, ``{"hook_tcp": (3,), "upper_hook": (3,)}`` (m, model world)."""
    oMf = arm.frame_placements(q, (TOOL_FRAME, UPPER_HOOK_FRAME))
    return {name: np.array(M.translation) for name, M in oMf.items()}


__all__ = ["hook_positions", "hook_spacing_at_zero", "solve_hooks", "telescope_for_spacing"]
