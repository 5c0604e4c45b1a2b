"""The straight extraction path along the bushing axis (the commanded track).

The hooks hold the hoisting holes (:meth:`Bushing.hook_target`) and move straight along
``-direction`` by ``s`` while ``boom_translation`` retracts by ``s`` (ERRATA, "structure"). Every
sample is solved for both rope mouths on the model the command is given to
(:func:`bushing_pin.ik.solve_hooks`, ``boom_translation`` held): on the nominal model that is
``boom_translation`` alone (the closed form, exact), on a calibrated model the chassis and the
boom follow the millimetres by which its upper hook is off the boom's line and its
``boom_translation`` axis off the hooks' line, so the commanded track of *both* hooks lies on the
axis within the IK's tolerance (:data:`~bushing_pin.ik.refine.TOLERANCE`). The start configuration
is the same IK; by default at the longest boom the IK allows (``arm_length="max"``), which is the
stiffness-critical end of the feasible range and the closest the real task gets to the paper's
"maximum arm length".

The model and the bushing must be in one frame: a model rooted at the scene's reference frame
(:func:`bushing_pin.world.load_model`, as every command loads ``--urdf``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bushing_pin.dimensions import JOINT_NAMES
from bushing_pin.errors import InvalidParameter, Unreachable
from bushing_pin.ik import IkSolution, solve_hooks
from bushing_pin.ik.feasible import nearest_feasible
from bushing_pin.io import q_json
from bushing_pin.load.loadcase import HOOK_FRAMES
from bushing_pin.model import Manipulator
from bushing_pin.poe import ScrewModel
from bushing_pin.scene import Bushing


@dataclass(frozen=True)
class ExtractionPath:
    """Samples of the commanded (unloaded) extraction.

    Attributes:
        s: ``(N,)`` travel along ``-bushing.direction`` from the installed position (m), 0..insertion_depth.
        Q: ``(N, 7)`` configurations (m, rad).
        positions: ``(N, 2, 3)`` FK positions of ``hook_tcp`` and ``upper_hook`` (m, base frame).
        targets: ``(N, 2, 3)`` where the hooks should be: ``bushing.hook_target(hook, -s)`` (m).
        bushing: the bushing.
        joint_names: names of the columns of ``Q`` (the model's joint order).
    """

    s: np.ndarray
    Q: np.ndarray
    positions: np.ndarray
    targets: np.ndarray
    bushing: Bushing
    joint_names: tuple[str, ...] = JOINT_NAMES

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary (SI units)."""
        return {
            "n": len(self.s),
            "insertion_depth_m": float(self.s[-1]),
            "q_start": q_json(self.joint_names, self.Q[0]),
            "q_end": q_json(self.joint_names, self.Q[-1]),
            "max_fk_error_m": float(np.max(np.linalg.norm(self.positions - self.targets, axis=2))),
        }


def _hooks_at(
    arm: Manipulator, bushing: Bushing, shift: float, theta6: float | None, near: np.ndarray | None = None
) -> IkSolution:
    """Both rope mouths on the holes moved by ``shift`` (m) along the axis, ``boom_translation`` held at ``theta6``."""
    fix = None if theta6 is None else {"boom_translation": float(theta6)}
    return solve_hooks(
        arm, bushing.hook_target("lower", shift), bushing.hook_target("upper", shift), fix=fix, near=near
    )


def start_configuration(arm: Manipulator, bushing: Bushing, arm_length: str | float = "max") -> np.ndarray:
    """Configuration ``(7,)`` that holds both hoisting holes with the boom along the axis.

    Args:
        arm: the manipulator, in the bushing's frame (:func:`bushing_pin.world.load_model`).
        bushing: the bushing (its holes, spacing and axis).
        arm_length: ``"max"`` (longest feasible boom that still allows the whole
            extraction), ``"middle"`` (the IK's default) or a ``boom_translation`` value (m).

    Raises:
        Unreachable: the IK finds no solution, or the extraction would run ``boom_translation``
            below its lower limit.
    """
    i6 = arm.joint_index("boom_translation")
    sol = _hooks_at(arm, bushing, 0.0, None)  # raises JointLimitError (an Unreachable) if out of reach
    q = np.array(sol.q, dtype=float)
    lo6 = arm.lower[i6] + bushing.insertion_depth
    hi6 = min(q[i6] + (float(sol.boom_interval.upper) - float(sol.boom_length)), arm.upper[i6])
    if arm_length == "max":
        theta6 = hi6
    elif arm_length == "middle":
        theta6 = 0.5 * (lo6 + hi6)
    elif isinstance(arm_length, (int, float)) and np.isfinite(arm_length):
        theta6 = float(arm_length)
    else:
        raise InvalidParameter(
            f"arm_length must be 'max', 'middle' or a boom_translation value in m, got {arm_length!r}"
        )
    if not lo6 - 1e-9 <= theta6 <= hi6 + 1e-9:
        raise Unreachable(
            f"boom_translation = {theta6:.4f} m at the start is outside [{lo6:.4f}, {hi6:.4f}] m, the range that "
            f"holds the holes and leaves room for the {bushing.insertion_depth} m extraction"
        )

    def at(theta: float) -> np.ndarray:
        return np.array(_hooks_at(arm, bushing, 0.0, theta).q)

    if arm_length != "max":
        return at(theta6)
    # on a calibrated model the closed form's interval is the nominal geometry's: the real end may be nearer
    return nearest_feasible(at, theta6, float(q[i6]))[1]


def extraction_path(
    arm: Manipulator,
    bushing: Bushing | None = None,
    n: int = 61,
    *,
    start: np.ndarray | None = None,
    arm_length: str | float = "max",
) -> ExtractionPath:
    """Sample the commanded extraction: ``n`` configurations from installed to extracted.

    Each sample holds both rope mouths on the holes moved ``s`` along ``-direction`` with
    ``boom_translation`` retracted by ``s`` from the start (module docstring).

    Args:
        arm: the manipulator, in the bushing's frame (:func:`bushing_pin.world.load_model`).
        bushing: default ``Bushing()``.
        n: number of samples (>= 2).
        start: ``(7,)`` start configuration (m, rad); default :func:`start_configuration`. Its
            ``boom_translation`` is the one retracted; the other joints seed the IK.
        arm_length: passed to :func:`start_configuration`.

    Raises:
        InvalidParameter: ``n`` below 2, or a malformed ``start``.
        Unreachable: a sample of the extraction has no configuration within the limits.
    """
    b = bushing or Bushing()
    if not isinstance(n, (int, np.integer)) or n < 2:
        raise InvalidParameter(f"path samples n = {n!r} must be an integer >= 2")
    q0 = start_configuration(arm, b, arm_length) if start is None else arm.check_configuration(start)
    i6 = arm.joint_index("boom_translation")
    s = np.linspace(0.0, b.insertion_depth, int(n))
    Q = np.empty((len(s), arm.nq))
    near = q0
    for k, sk in enumerate(s):
        try:
            near = Q[k] = _hooks_at(arm, b, -float(sk), float(q0[i6]) - float(sk), near).q
        except Unreachable as exc:
            raise Unreachable(f"the extraction {sk:.4f} m out of the seat: {exc}") from exc
    arm.check_configuration(Q[-1], within_limits=True)
    positions = np.stack([ScrewModel.from_pinocchio(arm.model, f).fk_batch(Q)[1] for f in HOOK_FRAMES], axis=1)
    targets = np.stack([b.hook_target(h, -s) for h in ("lower", "upper")], axis=1)
    return ExtractionPath(s=s, Q=Q, positions=positions, targets=targets, bushing=b, joint_names=arm.joint_names)
