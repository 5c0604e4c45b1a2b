"""The boom-direction part of the numeric IK's task error (a direction on the unit sphere).

The error of a direction ``b`` against a target ``b*`` is the rotation vector
``phi`` of the shortest rotation from ``b`` to ``b*`` (``|phi|`` = the angle),
expressed in an orthonormal basis ``T`` of the plane normal to ``b``: two rows,
full rank, exact in magnitude far from the target.
"""

from __future__ import annotations

import math

import numpy as np


def direction_task(b: list[float], bt: list[float]) -> tuple[np.ndarray, list[float], float]:
    """Tangent basis and direction error of the boom.

    Args:
        b: current unit boom direction (3 floats).
        bt: target unit boom direction (3 floats).

    Returns:
        ``(T, e, angle)``: ``T`` (2, 3) orthonormal rows normal to ``b``; ``e`` = ``T phi`` (2 floats) with
        ``phi`` the rotation vector of the shortest rotation from ``b`` to ``bt``; ``angle = |phi|`` (rad).
    """
    bx, by, bz = b
    # rows of T: t1 = b x a / |.|, t2 = b x t1
    if abs(bx) < 0.9:  # a = e_x
        t1 = (0.0, bz, -by)
    else:  # a = e_y
        t1 = (-bz, 0.0, bx)
    n = math.sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2])
    t1 = (t1[0] / n, t1[1] / n, t1[2] / n)
    t2 = (by * t1[2] - bz * t1[1], bz * t1[0] - bx * t1[2], bx * t1[1] - by * t1[0])
    cx, cy, cz = by * bt[2] - bz * bt[1], bz * bt[0] - bx * bt[2], bx * bt[1] - by * bt[0]
    s = math.sqrt(cx * cx + cy * cy + cz * cz)
    c = bx * bt[0] + by * bt[1] + bz * bt[2]
    angle = math.atan2(s, c)
    if s < 1e-300:  # aligned (no error) or antipodal (rotate about t1)
        phi = (0.0, 0.0, 0.0) if c > 0.0 else (math.pi * t1[0], math.pi * t1[1], math.pi * t1[2])
    else:
        f = angle / s
        phi = (cx * f, cy * f, cz * f)
    e = [t1[0] * phi[0] + t1[1] * phi[1] + t1[2] * phi[2], t2[0] * phi[0] + t2[1] * phi[1] + t2[2] * phi[2]]
    return np.array((t1, t2)), e, angle
