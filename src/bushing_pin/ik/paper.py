"""The paper's inverse kinematics (Eq. 19-25): joints from the positions of the joint points.

The paper measures seven *joint points* ``P1 .. P7`` (its Eq. 11 points ``q_i``
carried by the arm) and reads the joints off them. Here ``P_i`` is the origin of
joint ``i``'s frame in ``base_link`` as Pinocchio places it (``data.oMi[i]``):
the point moves with the joints before it *and* with its own prismatic joint, so
that ``P1 = (0, theta1, 0)``, ``P2 = (theta2, theta1, h1)``,
``P3 = P4 = (theta2, theta1, h1 + theta3)``, ``P5`` on the luffing axis,
``P6 = P5 + (d6 + theta6) b`` (boom head), ``P7 = P6 + Rz Rx (-a7, -(d7 + theta7), 0)``
(the hook's rope mouth, ``hook_tcp``). This is the convention that Eq. 22, 23
and 25 need.

:func:`paper_ik` with ``literal=True`` evaluates the equations as printed;
the default evaluates the geometry. Where they differ (checked in
``tests/ik/test_paper.py``):

* Eq. 19, ``theta5 = atan2(z6 - z5, y6 - y5)``: the horizontal leg is
  ``y6 - y5`` only when theta4 = 0; in general it is ``hypot(x6 - x5, y6 - y5)``.
* Eq. 20, ``theta4 = atan2(y6 - y4, x6 - x4)``, measures the boom heading from
  +x, but the boom points along +y at theta4 = 0: Eq. 20 returns
  ``theta4 + pi/2`` (when the boom head is ahead of the turntable axis,
  ``(d6 + theta6) cos theta5 > d5``). Eq. 21 uses ``P5 - P4``, which points
  backwards (the luffing axis sits ``d5`` behind the turntable axis): it returns
  ``theta4 - pi/2``, so Eq. 20 and 21 disagree by pi. Geometry:
  ``theta4 = atan2(-(x6 - x5), y6 - y5)``.
* Eq. 22, ``theta7 = |P7 - P6| - d7``, forgets the lateral offset a7:
  ``|P7 - P6| = sqrt(a7^2 + (d7 + theta7)^2)``. Geometry:
  ``theta7 = sqrt(|P7 - P6|^2 - a7^2) - d7``.
* Eq. 24, ``theta3 = (z5 - z3) - h5``, holds only if ``z3`` is the lift's base
  (not moved by theta3); with ``P3`` moved by its own joint, as Eq. 22, 23, 25
  require, it returns 0. Geometry: ``theta3 = z5 - (h1 + h5)``.
* Eq. 23 and 25 agree with the geometry (Eq. 25 because ``P1`` and ``P2`` are at
  the origin and at x = 0 when theta = 0).
"""

from __future__ import annotations

import math

import numpy as np

from bushing_pin.dimensions import Dimensions
from bushing_pin.errors import InvalidParameter
from bushing_pin.model import Manipulator


def joint_points(arm: Manipulator, q: np.ndarray) -> np.ndarray:
    """Positions of the seven joint points ``P1 .. P7`` at ``q``, shape ``(7, 3)`` (m, ``base_link``).

    ``P_i`` is the origin of joint ``i``'s frame (``data.oMi[i]``); ``P7`` coincides with ``hook_tcp``.
    """
    return np.array([oMi.translation for oMi in arm.joint_placements(q)])


def paper_ik(points: np.ndarray, dims: Dimensions, *, literal: bool = False) -> np.ndarray:
    """Joints from the joint points, the paper's Eq. 19-25.

    Args:
        points: ``(7, 3)`` joint points ``P1 .. P7`` as returned by :func:`joint_points` (m).
        dims: the arm's dimensions (``arm.dimensions()``).
        literal: evaluate the equations as printed (Eq. 20 for theta4); default: the geometry (see the
            module docstring for the differences). The geometric form returns branch 0
            (``cos theta5 >= 0``).

    Returns:
        ``(7,)`` configuration (m, rad).

    Raises:
        InvalidParameter: wrong shape, NaN/inf, or coincident boom points.
    """
    P = np.asarray(points, dtype=float)
    if P.shape != (7, 3) or not np.all(np.isfinite(P)):
        raise InvalidParameter(f"points must be a finite (7, 3) array (P1..P7 in m), got shape {P.shape}")
    x = P[:, 0]
    y = P[:, 1]
    z = P[:, 2]
    p = [np.full(3, np.nan), *P]  # 1-based like the paper (p[0] unused)
    boom = p[6] - p[5]
    boom_len = float(np.linalg.norm(boom))
    if boom_len < 1e-12:
        raise InvalidParameter("P5 and P6 coincide: the boom direction is undefined")
    hook = p[7] - p[6]
    if literal:
        t5 = math.atan2(z[5] - z[4], y[5] - y[4])  # Eq. 19 (0-based indices: 5 -> P6, 4 -> P5)
        t4 = math.atan2(y[5] - y[3], x[5] - x[3])  # Eq. 20
        t7 = float(np.linalg.norm(hook)) - dims.d7  # Eq. 22
        t6 = boom_len - dims.d6  # Eq. 23
        t3 = (z[4] - z[2]) - dims.h5  # Eq. 24
        t1, t2 = y[0], x[1]  # Eq. 25
        return np.array([t1, t2, t3, t4, t5, t6, t7])
    b = boom / boom_len
    t5 = math.atan2(b[2], math.hypot(b[0], b[1]))
    t4 = math.atan2(-b[0], b[1])
    t6 = boom_len - dims.d6
    t7 = -float(hook @ b) - dims.d7  # = sqrt(|P7 - P6|^2 - a7^2) - d7 when d7 + theta7 > 0
    t3 = z[4] - (dims.h1 + dims.h5)
    t1, t2 = y[0], x[1]
    return np.array([t1, t2, t3, t4, t5, t6, t7])


def paper_eq21_theta4(points: np.ndarray) -> float:
    """Eq. 21 as printed, ``atan2(y5 - y4, x5 - x4)`` (rad): the alternative the paper gives for theta4."""
    P = np.asarray(points, dtype=float)
    return math.atan2(P[4, 1] - P[3, 1], P[4, 0] - P[3, 0])
