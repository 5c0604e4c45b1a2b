"""Inverse kinematics of the manipulator: closed form, batched, numeric, and the paper's Eq. 19-25.

The task space is 5-D: the hook position ``p`` (origin of ``hook_tcp`` in
``base_link``, m) and the boom direction ``b`` (``hook_tcp``'s y axis); the 7
joints leave a 2-D self-motion (boom length ``L = d6 - d7 + theta6 - theta7`` and
the split theta6/theta7).

* :func:`solve` / :func:`solve_pose`: closed form with exact feasible intervals
  and redundancy policies (:mod:`~bushing_pin.ik.analytic`);
* :func:`solve_batch`: the same over N targets in NumPy (:mod:`~bushing_pin.ik.batch`);
* :func:`solve_hooks`: both rope mouths on their holes (:mod:`~bushing_pin.ik.hooks`);
* on a calibrated model every closed-form call is refined by Newton (:mod:`~bushing_pin.ik.refine`);
* :func:`solve_numeric`: damped least squares on the Pinocchio model
  (:mod:`~bushing_pin.ik.numeric`);
* :func:`joint_points`, :func:`paper_ik`: the paper's formulation (:mod:`~bushing_pin.ik.paper`).
"""

from bushing_pin.ik.analytic import POLICIES, solve
from bushing_pin.ik.batch import BOOM, BatchIkSolution, solve_batch
from bushing_pin.ik.hooks import hook_positions, solve_hooks, telescope_for_spacing
from bushing_pin.ik.numeric import NumericIk, NumericIkOptions, NumericIkResult, solve_numeric
from bushing_pin.ik.paper import joint_points, paper_ik
from bushing_pin.ik.pose import solve_pose, split_rotation
from bushing_pin.ik.solution import IkSolution, Interval

__all__ = [
    "BOOM",
    "POLICIES",
    "BatchIkSolution",
    "IkSolution",
    "Interval",
    "NumericIk",
    "NumericIkOptions",
    "NumericIkResult",
    "hook_positions",
    "joint_points",
    "paper_ik",
    "solve",
    "solve_batch",
    "solve_hooks",
    "solve_numeric",
    "solve_pose",
    "split_rotation",
    "telescope_for_spacing",
]
