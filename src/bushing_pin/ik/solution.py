"""Result types of the analytic IK: :class:`Interval` and :class:`IkSolution`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Interval:
    """A closed interval ``[lower, upper]`` (m or rad).

    Attributes:
        lower: smallest feasible value.
        upper: largest feasible value.
    """

    lower: float
    upper: float

    @property
    def width(self) -> float:
        """``upper - lower`` (0 for a single point)."""
        return self.upper - self.lower

    @property
    def middle(self) -> float:
        """Middle of the interval."""
        return 0.5 * (self.lower + self.upper)

    def contains(self, value: float, tol: float = 1e-12) -> bool:
        """True if ``lower - tol <= value <= upper + tol``."""
        return self.lower - tol <= value <= self.upper + tol

    def to_dict(self) -> dict[str, float]:
        """``{"lower": ..., "upper": ...}`` (SI)."""
        return {"lower": self.lower, "upper": self.upper}


@dataclass(frozen=True)
class IkSolution:
    """One closed-form IK solution.

    Attributes:
        q: ``(7,)`` configuration (m, rad) in chain order, within the joint limits.
        position_error: ``|p_FK(q) - p_target|`` (m), FK from Pinocchio.
        direction_error: angle between the boom direction of ``FK(q)`` and the target direction (rad).
        branch: 0 for ``theta5 = atan2(bz, +sqrt(bx^2 + by^2))`` (the boom ahead of the luffing
            axis, ``cos theta5 >= 0``), 1 for ``theta5' = pi - theta5`` with ``theta4' = theta4 + pi``.
        boom_length: ``L = d6 - d7 + theta6 - theta7`` of the solution (m).
        boom_interval: every ``L`` for which a solution exists on this branch with the fixed joints (m);
            the chassis joints theta1..theta3 are linear in ``L``.
        split_interval: every ``theta6`` (m) available at ``boom_length``; ``theta7 = theta6 - (L - d6 + d7)``.
        policy: the redundancy policy used (``"middle"`` or ``"nearest"``).
        fixed: names of the joints that were fixed by the caller.
        feasible_branches: every branch that has a solution within the limits.
        rotation_error: for :func:`~bushing_pin.ik.solve_pose`, the angle between ``FK(q)`` and the
            target rotation (rad); ``None`` when only the boom direction was asked for.
        joint_names: joint names in configuration order.
    """

    q: np.ndarray
    position_error: float
    direction_error: float
    branch: int
    boom_length: float
    boom_interval: Interval
    split_interval: Interval
    policy: str
    fixed: tuple[str, ...]
    feasible_branches: tuple[int, ...]
    rotation_error: float | None
    joint_names: tuple[str, ...]

    @property
    def by_name(self) -> dict[str, float]:
        """``{joint name: value}`` (m, rad)."""
        return dict(zip(self.joint_names, (float(x) for x in self.q)))

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dictionary in SI units."""
        return {
            "q": self.by_name,
            "position_error_m": self.position_error,
            "direction_error_rad": self.direction_error,
            "rotation_error_rad": self.rotation_error,
            "branch": self.branch,
            "feasible_branches": list(self.feasible_branches),
            "boom_length_m": self.boom_length,
            "boom_interval_m": self.boom_interval.to_dict(),
            "theta6_interval_m": self.split_interval.to_dict(),
            "policy": self.policy,
            "fixed": list(self.fixed),
        }


def angle_between(u, v) -> float:
    """Angle between two 3-vectors (rad), accurate near 0 (atan2 of cross and dot)."""
    ux, uy, uz = float(u[0]), float(u[1]), float(u[2])
    vx, vy, vz = float(v[0]), float(v[1]), float(v[2])
    cross = math.hypot(uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx)
    return math.atan2(cross, ux * vx + uy * vy + uz * vz)


def rotation_angle(R: np.ndarray) -> float:
    """Angle of a rotation matrix (rad), accurate near 0."""
    s = 0.5 * math.hypot(R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1])
    return math.atan2(s, 0.5 * (float(R[0, 0] + R[1, 1] + R[2, 2]) - 1.0))
