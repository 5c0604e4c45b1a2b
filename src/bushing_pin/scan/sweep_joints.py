"""The bushing sweep as joint values for a real scan (what ``bushing-pin scan stations`` writes).

:func:`sweep_joints` plans the sweep on the model (:func:`~bushing_pin.scan.sweep.planned_sweep`): row 0 is
the coarse position (the first profile), row k profile k, ``boom_translation`` advancing by the spacing.
:class:`SweepJoints` holds the rows with the file's comment, the JSON summary and the text lines.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from bushing_pin.joint_names import format_q
from bushing_pin.scan.sweep import SWEEP_JOINT, SweepSettings, planned_sweep

if TYPE_CHECKING:
    from bushing_pin.model import Manipulator
    from bushing_pin.scene import Scene


@dataclass(frozen=True)
class SweepJoints:
    """The planned sweep's joint values.

    Attributes:
        Q: one row per profile, shape ``(n_profiles, nq)`` (m, rad); row 0 is the coarse position.
        settings: the sweep's settings (SI).
        model: the model it was planned on (its source).
        scene_frame: the scene's reference frame (the model's root).
        joint_names: the joints in column order.
        joint_kinds: ``"prismatic"`` or ``"revolute"`` per joint.
    """

    Q: np.ndarray
    settings: SweepSettings
    model: str
    scene_frame: str
    joint_names: tuple[str, ...]
    joint_kinds: tuple[str, ...]

    @property
    def _j(self) -> int:
        return self.joint_names.index(SWEEP_JOINT)

    @property
    def comment(self) -> str:
        """The joints file's header comment (the sweep's range in m; row k = profile k)."""
        Q, j = self.Q, self._j
        return (
            f"bushing sweep ({self.settings.scanner}) planned on {self.model} for the scene's bushing: {len(Q)} "
            f"profiles, {SWEEP_JOINT} {Q[0, j]:.6g} to {Q[-1, j]:.6g} m by {self.settings.spacing:.6g} m\n"
            "row 0 = the coarse position (profile 0), row k = profile k; m, rad"
        )

    def to_dict(self, output: str) -> dict[str, object]:
        """The JSON summary (SI): model, scene frame, sweep, profiles, coarse position, range, ``output`` file."""
        Q, j = self.Q, self._j
        return {
            "model": self.model,
            "scene_frame": self.scene_frame,
            "sweep": self.settings.to_dict(),
            "profiles": len(Q),
            "coarse_position": dict(zip(self.joint_names, Q[0].tolist())),
            "sweep_joint": SWEEP_JOINT,
            "sweep_range_m": [float(Q[0, j]), float(Q[-1, j])],
            "output": output,
        }

    def lines(self) -> list[str]:
        """The summary for people: the coarse position and the sweep's range and spacing (mm)."""
        Q, j = self.Q, self._j
        step = np.diff(Q[:, j]).mean() * 1e3 if len(Q) > 1 else 0.0
        return [
            f"coarse position (profile 0): {format_q(self.joint_names, self.joint_kinds, Q[0])}",
            f"sweep: {len(Q)} profiles, {SWEEP_JOINT} {Q[0, j] * 1e3:.1f} to {Q[-1, j] * 1e3:.1f} mm "
            f"({step:.1f} mm apart), {self.settings.scanner}",
        ]


def sweep_joints(arm: Manipulator, scene: Scene, settings: SweepSettings) -> SweepJoints:
    """The sweep over the scene's bushing planned on the model ``arm`` (rooted at the scene's frame).

    Raises:
        Unreachable: the model cannot take the coarse position or a profile.
    """
    Q = planned_sweep(arm, scene.bushing, settings)
    kinds = tuple(k.kind for k in arm.joints)
    return SweepJoints(Q, settings, arm.source, scene.frame, tuple(arm.joint_names), kinds)
