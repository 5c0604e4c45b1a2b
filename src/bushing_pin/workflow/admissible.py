"""Which configurations the robot may take in the hall: the planners' filter for what a real campaign executes.

``calibrate poses --scene``, ``calibrate scanner stations --scene`` keep only the configurations at which
no checked pair of bodies (robot links against the hall, the installed bushing and each other, as
:class:`~bushing_pin.workflow.collision.CollisionChecker` checks a plan) is closer than the margin. Joint
values do not depend on the frame the model is rooted at; the hall does, so the model is rooted at the
scene's reference frame here (:func:`bushing_pin.world.in_scene_frame`) whatever frame the planner uses.
The motion between configurations is not checked (the order of a campaign is the operator's).
"""

from __future__ import annotations

import numpy as np

from bushing_pin.errors import InvalidParameter
from bushing_pin.model import Manipulator
from bushing_pin.scene import Scene
from bushing_pin.world import in_scene_frame

#: Default clearance of a measurement configuration from the hall and from the robot itself (m), as a plan's.
DEFAULT_MARGIN = 0.005


def collision_free(arm: Manipulator, scene: Scene, Q: np.ndarray, margin: float = DEFAULT_MARGIN) -> np.ndarray:
    """``(N,)`` bool: which configurations ``Q`` ``(N, nq)`` (m, rad) keep every checked pair ``margin`` (m) apart.

    Raises:
        InvalidParameter: ``Q`` is not ``(N, nq)`` or finite, or ``margin`` is negative.
        CollisionError: the chassis itself stands inside the hall (nothing can be admissible).
    """
    from bushing_pin.workflow.collision import CollisionChecker

    Q = np.asarray(Q, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != arm.nq or not np.all(np.isfinite(Q)):
        raise InvalidParameter(f"configurations must be a finite (N, {arm.nq}) array, got shape {Q.shape}")
    if not margin >= 0:
        raise InvalidParameter(f"margin = {margin!r} m must be >= 0")
    checker = CollisionChecker(in_scene_frame(arm, scene), scene, margin=margin)
    return np.array([bool(checker.distances(q).min() >= margin) for q in Q], dtype=bool)
