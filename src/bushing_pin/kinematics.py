"""Pinocchio's forward kinematics and Jacobians on a private workspace: the one module that calls them.

Also the joints' description read from a Pinocchio model (:class:`JointInfo`, :func:`joint_kind`), re-exported
by :mod:`bushing_pin.model`.

:class:`Kinematics` holds its own ``pinocchio.Data``; :class:`~bushing_pin.model.Manipulator` keeps one
for its methods and one shared by hot loops that finish with it (:class:`Workspace`), and hands out new ones
(:meth:`~bushing_pin.model.Manipulator.kinematics`) to consumers that keep theirs.
Configurations ``q`` are ``(nq,)`` in the model's joint order (m, rad); placements ``oMf`` / ``oMi`` are
in the base (world) frame; Jacobians are ``(6, nv)``, rows ``[v; w]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin

from bushing_pin.errors import InvalidParameter

#: How a frame Jacobian is expressed (:meth:`~bushing_pin.model.Manipulator.frame_jacobian`).
ReferenceFrame = Literal["local", "world", "local_world_aligned"]
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Pinocchio's reference frame of each :data:`ReferenceFrame` name.
REFERENCE_FRAMES = {
    "local": pin.ReferenceFrame.LOCAL,
    "world": pin.ReferenceFrame.WORLD,
    "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
}


class Kinematics:
    """A private Pinocchio workspace (its own ``pin.Data``) for loops that call the kinematics often.

    This module is the one place that runs Pinocchio's forward kinematics and Jacobians;
    :class:`~bushing_pin.model.Manipulator`'s methods use one workspace, and a consumer with a hot loop (the IK's
    Newton steps, the collision checker, the resolved-rate lines) takes its own from
    :meth:`~bushing_pin.model.Manipulator.kinematics`, so nothing writes another's data. The calls are thin:
    ``q`` is not validated here (the callers hold validated arrays).

    Args:
        model: the Pinocchio model.
    """

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        self.data = model.createData()

    def forward(self, q: np.ndarray) -> None:
        """Place every joint at ``q`` (``data.oMi``)."""
        pin.forwardKinematics(self.model, self.data, q)

    def forward_frames(self, q: np.ndarray) -> None:
        """Place every joint and frame at ``q`` (``data.oMi``, ``data.oMf``)."""
        pin.framesForwardKinematics(self.model, self.data, q)

    def frame(self, fid: int) -> pin.SE3:
        """``oMf`` of frame ``fid`` after :meth:`forward` (updates ``data.oMf[fid]``; a reference, not a copy)."""
        return pin.updateFramePlacement(self.model, self.data, fid)

    def placement(self, q: np.ndarray, fid: int) -> pin.SE3:
        """``oMf`` of frame ``fid`` at ``q`` (a reference into the workspace, valid until its next call)."""
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, fid)

    def joint(self, j: int) -> pin.SE3:
        """``oMi`` of joint ``j`` after :meth:`forward` (a reference)."""
        return self.data.oMi[j]

    def frame_jacobian(self, q: np.ndarray, fid: int, reference: pin.ReferenceFrame = _LWA) -> np.ndarray:
        """Jacobian ``(6, nv)`` of frame ``fid`` at ``q``; the same pass places the frame (``data.oMf[fid]``)."""
        return pin.computeFrameJacobian(self.model, self.data, q, fid, reference)

    def joint_jacobians(self, q: np.ndarray) -> np.ndarray:
        """Every joint's Jacobian at ``q`` (world frame, ``(6, nv)``, also places the joints)."""
        return pin.computeJointJacobians(self.model, self.data, q)

    def frame_jacobian_after(self, fid: int, reference: pin.ReferenceFrame = _LWA) -> np.ndarray:
        """Jacobian ``(6, nv)`` of frame ``fid`` from the last :meth:`joint_jacobians` pass."""
        return pin.getFrameJacobian(self.model, self.data, fid, reference)


class Workspace:
    """Descriptor: a :class:`Kinematics` of the owner's ``model``, built at first access and kept per owner.

    :class:`~bushing_pin.model.Manipulator` keeps two: the one its methods use and the shared hot-loop one
    (:meth:`~bushing_pin.model.Manipulator.workspace`), for consumers that place frames or compute Jacobians in a
    loop and read what they need before they return (the sweep's scanner placements, the compliance geometry,
    the IK's Newton steps). They take turns on one ``pin.Data`` instead of building their own at every call
    (``createData`` costs tens of microseconds); one thread at a time, like the arm's methods (the Monte Carlo
    runs processes). A consumer that keeps references into the data across others' calls takes a private one
    (:meth:`~bushing_pin.model.Manipulator.kinematics`).
    """

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = "_workspace" + name

    def __get__(self, obj: object, objtype: type | None = None) -> Kinematics:
        kin = obj.__dict__.get(self.name)
        if kin is None:
            kin = obj.__dict__[self.name] = Kinematics(obj.model)  # type: ignore[attr-defined]
        return kin


@dataclass(frozen=True)
class JointInfo:
    """One actuated joint.

    Attributes:
        name: joint name as in the URDF.
        kind: ``"prismatic"`` or ``"revolute"``.
        lower: lower limit (m or rad).
        upper: upper limit (m or rad).
        velocity: velocity limit (m/s or rad/s).
        effort: effort limit (N or N m).
    """

    name: str
    kind: str
    lower: float
    upper: float
    velocity: float
    effort: float


def joint_kind(joint: pin.JointModel) -> str:
    """``"revolute"`` or ``"prismatic"`` for a 1-DoF Pinocchio joint model."""
    short = joint.shortname()
    if short.startswith("JointModelR"):
        return "revolute"
    if short.startswith("JointModelP"):
        return "prismatic"
    raise InvalidParameter(f"unsupported joint type {short}")
