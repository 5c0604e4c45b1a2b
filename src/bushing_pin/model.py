"""The manipulator as a Pinocchio model: names, limits, FK, Jacobians.

:class:`Manipulator` wraps ``pinocchio.Model`` and ``pinocchio.Data`` of the URDF
(the committed one, a given file, or a fresh rendering of a
:class:`~bushing_pin.dimensions.ManipulatorSpec`). Configurations ``q`` are
always in the model's joint order, metres for prismatic and radians for
revolute joints, shape ``(nq,)``.

Naming follows Pinocchio: ``oMf`` is a frame's placement in the base (world)
frame; Jacobians map ``dq`` to a 6-D spatial velocity ``[v; w]``. The Pinocchio calls themselves run
in a :class:`~bushing_pin.kinematics.Kinematics` workspace.
"""

from __future__ import annotations

import math
import os
from functools import cached_property
from pathlib import Path
from typing import Literal

import numpy as np
import pinocchio as pin

from bushing_pin.description import default_urdf_path, render_urdf
from bushing_pin.dimensions import Dimensions, ManipulatorSpec
from bushing_pin.equipment import Equipment, read_equipment
from bushing_pin.errors import InvalidParameter, MalformedFile, UnknownName
from bushing_pin.kinematics import (  # JointInfo, joint_kind: re-exported
    REFERENCE_FRAMES,
    JointInfo,
    Kinematics,
    ReferenceFrame,
    Workspace,
    joint_kind,
)
from bushing_pin.urdf_checks import native_message, parse_urdf
from bushing_pin.urdf_read import build_checked, read_urdf

#: Name of the paper's tool frame (the lower hook's rope mouth).
TOOL_FRAME = "hook_tcp"


class Manipulator:
    """Pinocchio model of the replacement manipulator (or of any serial URDF).

    The arm owns everything Pinocchio knows of the robot: the kinematic model, a
    :class:`~bushing_pin.kinematics.Kinematics` workspace, and (built once, on first use, from the same URDF text)
    the collision and visual geometry models. Consumers call its methods, take their own
    workspace (:meth:`kinematics`) for hot loops, or use the batched POE kernel of
    :class:`~bushing_pin.poe.ScrewModel`; none of them writes :attr:`data`.

    Hot paths: the closed-form IK runs no FK at all; :meth:`frame_placement` is one
    ``framesForwardKinematics`` (about 1.5 us); batches go through ``ScrewModel.fk_batch``.

    Args:
        model: a Pinocchio model whose joints are all 1-DoF (nq == nv).
        source: where the model came from (for messages).
        urdf_xml: the URDF text the model was built from (needed for the geometry
            models; ``None`` for a model built in code, which then has no geometry).
        equipment: what the URDF's ``<bushing_pin:equipment>`` block says (supports, cylinders,
            ratings); default: read from ``urdf_xml``.
        folder: the URDF's folder (relative mesh paths resolve against it).
    """

    def __init__(
        self,
        model: pin.Model,
        source: str = "<model>",
        urdf_xml: str | None = None,
        *,
        equipment: Equipment | None = None,
        folder: Path | None = None,
    ) -> None:
        if model.nq != model.nv:
            raise InvalidParameter(f"{source}: only 1-DoF joints are supported (nq={model.nq}, nv={model.nv})")
        self.model = model
        self.source = source
        self.urdf_xml = urdf_xml
        self.folder = folder
        #: Supports, pads, tyres, cylinders and ratings of the URDF (``None``: the URDF has no such block).
        self.equipment = equipment or (
            None if urdf_xml is None else read_equipment(parse_urdf(urdf_xml, source), source)
        )
        self._geometry: dict[str, pin.GeometryModel] = {}
        self._frame_ids: dict[str, int] = {}
        self._indices: dict[str, int] = {}

    _kin = Workspace()  # the workspace of the arm's own methods (a model only re-rooted never builds it)
    _shared = Workspace()  # the hot loops' (:meth:`workspace`)

    @property
    def data(self) -> pin.Data:
        """Pinocchio's data of this arm's methods (read it; do not hand it to Pinocchio)."""
        return self._kin.data

    def workspace(self) -> Kinematics:
        """The arm's shared hot-loop workspace, built at first use (:class:`~bushing_pin.kinematics.Workspace`)."""
        return self._shared

    # ----------------------------------------------------------------- loading
    @classmethod
    def from_urdf(cls, path: str | os.PathLike[str] | None = None) -> Manipulator:
        """Load a URDF file (default: the committed ``urdf/bushing_manipulator.urdf``).

        Raises:
            MalformedFile: the file is missing, Pinocchio cannot parse it, or it fails a semantic check
                (:mod:`bushing_pin.urdf_checks`, its equipment block included).
        """
        target = Path(path) if path is not None else default_urdf_path()
        model, text, equipment = read_urdf(target)
        return cls(model, str(target), text, equipment=equipment, folder=target.resolve().parent)

    @classmethod
    def from_xml(cls, urdf_xml: str, source: str = "<urdf string>") -> Manipulator:
        """Build from URDF text.

        Raises:
            MalformedFile: Pinocchio cannot parse the text, or it fails a semantic check (relative mesh
                paths resolve against the working folder).
        """
        model, equipment = build_checked(urdf_xml, source, None)
        return cls(model, source, urdf_xml, equipment=equipment)

    @classmethod
    def from_spec(cls, spec: ManipulatorSpec | None = None) -> Manipulator:
        """Render the xacro with ``spec`` (default dimensions) and build the model."""
        return cls.from_xml(render_urdf(spec or ManipulatorSpec()), "<rendered xacro>")

    # --------------------------------------------------------------- geometry
    def geometry_model(self, kind: Literal["collision", "visual"] = "collision") -> pin.GeometryModel:
        """The URDF's collision or visual geometry on this model, built once (the caller gets a copy).

        Geometry fixed to the root follows the model's root frame (see :meth:`rooted_at`).

        Raises:
            InvalidParameter: unknown ``kind``, or the arm was built without URDF text.
            MalformedFile: a mesh that cannot be found or read.
        """
        types = {"collision": pin.COLLISION, "visual": pin.VISUAL}
        if kind not in types:
            raise InvalidParameter(f"geometry kind must be 'collision' or 'visual', got {kind!r}")
        if kind not in self._geometry:
            if self.urdf_xml is None:
                raise InvalidParameter(f"{self.source}: built without URDF text, so it has no {kind} geometry")
            dirs = [str(self.folder or Path.cwd())]  # relative mesh paths (package:// via ROS paths)
            try:
                geometry = pin.buildGeomFromUrdfString(self.model, self.urdf_xml, types[kind], package_dirs=dirs)
                self._geometry[kind] = geometry
            except (RuntimeError, ValueError) as exc:
                raise MalformedFile(f"{self.source}: cannot build its {kind} geometry: {native_message(exc)}") from None
        return self._geometry[kind].copy()

    # ------------------------------------------------------------ root frame
    def fixed_placement(self, frame: str) -> pin.SE3:
        """Placement ``oMf`` of a frame fixed to the root (does not depend on ``q``).

        Raises:
            UnknownName: no such frame.
            InvalidParameter: the frame moves with a joint.
        """
        f = self.model.frames[self.frame_id(frame)]
        if f.parentJoint != 0:
            raise InvalidParameter(
                f"frame {frame!r} moves with joint {self.model.names[f.parentJoint]!r}; a reference frame for "
                "the scene must be fixed to the robot's root (e.g. base_link)"
            )
        return pin.SE3(f.placement)

    def rooted_at(self, frame: str) -> Manipulator:
        """The same robot with ``frame`` (fixed to the root) as its world frame.

        A calibrated URDF is rooted at the tracker's ``measurement_frame``; rooted at
        ``base_link`` it expresses the same belief in the frame the scene is given in.
        Joint placements and frames on the root, the root's inertia, gravity and the
        root-fixed geometry are re-expressed with ``fMo = oMf^-1``; nothing else changes,
        so ``rooted_at(f).frame_placement(q, x) == oMf^-1 * frame_placement(q, x)``.
        Returns ``self`` when ``frame`` already is the world.

        Raises:
            UnknownName: no such frame.
            InvalidParameter: the frame moves with a joint.
        """
        oMf = self.fixed_placement(frame)
        if oMf.isIdentity(1e-15):
            return self
        fMo = oMf.inverse()
        m = pin.Model(self.model)
        for j in range(1, m.njoints):
            if m.parents[j] == 0:
                m.jointPlacements[j] = fMo * m.jointPlacements[j]
        for k in range(len(m.frames)):
            fr = m.frames[k]
            if fr.parentJoint == 0:
                fr.placement = fMo * fr.placement
                m.frames[k] = fr
        m.inertias[0] = m.inertias[0].se3Action(fMo)
        m.gravity = pin.Motion(fMo.rotation @ m.gravity.linear, fMo.rotation @ m.gravity.angular)
        return Manipulator(
            m, f"{self.source} (rooted at {frame})", self.urdf_xml, equipment=self.equipment, folder=self.folder
        )

    # ------------------------------------------------------------------ names
    @cached_property
    def nq(self) -> int:
        """Number of joints (configuration size)."""
        return int(self.model.nq)

    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        """Actuated joint names in configuration order."""
        return tuple(self.model.names[1:])

    @property
    def frame_names(self) -> tuple[str, ...]:
        """All frame names of the model (links, joints, fixed frames)."""
        return tuple(f.name for f in self.model.frames)

    @property
    def joints(self) -> tuple[JointInfo, ...]:
        """Joint names, kinds and limits in configuration order."""
        out = []
        for j in range(1, self.model.njoints):
            idx = self.model.joints[j].idx_q
            out.append(
                JointInfo(
                    name=self.model.names[j],
                    kind=joint_kind(self.model.joints[j]),
                    lower=float(self.model.lowerPositionLimit[idx]),
                    upper=float(self.model.upperPositionLimit[idx]),
                    velocity=float(self.model.velocityLimit[idx]),
                    effort=float(self.model.effortLimit[idx]),
                )
            )
        return tuple(out)

    @property
    def lower(self) -> np.ndarray:
        """Lower position limits, shape ``(nq,)`` (m or rad)."""
        return self._limits[0].copy()

    @property
    def upper(self) -> np.ndarray:
        """Upper position limits, shape ``(nq,)`` (m or rad)."""
        return self._limits[1].copy()

    @cached_property
    def _limits(self) -> tuple[np.ndarray, np.ndarray, tuple[tuple[str, float, float], ...]]:
        """Read once: the lower and upper limits (m, rad) and ``(name, lower, upper)`` of every joint."""
        lo = np.array(self.model.lowerPositionLimit, dtype=float)
        up = np.array(self.model.upperPositionLimit, dtype=float)
        return lo, up, tuple(zip(self.joint_names, lo.tolist(), up.tolist()))

    @property
    def velocity_limit(self) -> np.ndarray:
        """Velocity limits, shape ``(nq,)`` (m/s or rad/s)."""
        return np.array(self.model.velocityLimit, dtype=float)

    def joint_index(self, name: str) -> int:
        """Index of joint ``name`` in ``q`` (0-based).

        Raises:
            UnknownName: no such joint.
        """
        index = self._indices.get(name)
        if index is None:
            if not self.model.existJointName(name):
                raise UnknownName(f"unknown joint {name!r}; joints: {', '.join(self.joint_names)}")
            index = self._indices[name] = int(self.model.joints[self.model.getJointId(name)].idx_q)
        return index

    def frame_id(self, name: str) -> int:
        """Pinocchio frame id of ``name``.

        Raises:
            UnknownName: no such frame.
        """
        fid = self._frame_ids.get(name)
        if fid is None:  # looked up once per name (the model's frames are not renamed once it is wrapped)
            if not self.model.existFrame(name):
                raise UnknownName(
                    f"unknown frame {name!r}; frames include {TOOL_FRAME}, upper_hook, "
                    "lower_scanner, upper_scanner and every link"
                )
            fid = self._frame_ids[name] = int(self.model.getFrameId(name))
        return fid

    # --------------------------------------------------------- configurations
    def check_configuration(self, q: np.ndarray, *, within_limits: bool = False) -> np.ndarray:
        """Validate ``q`` and return it as a float array of shape ``(nq,)``.

        Args:
            q: configuration (m, rad).
            within_limits: also require lower <= q <= upper.

        Raises:
            InvalidParameter: wrong shape, NaN/inf, or (optionally) outside limits.
        """
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.nq,):
            raise InvalidParameter(f"configuration must have shape ({self.nq},), got {arr.shape}")
        values = arr.tolist()  # a few Python floats: cheaper to test than NumPy's reductions of 7 entries
        if not all(map(math.isfinite, values)):
            raise InvalidParameter(f"configuration has NaN or inf: {values}")
        if within_limits:
            for (name, lo, up), value in zip(self._limits[2], values):
                if not lo - 1e-12 <= value <= up + 1e-12:
                    raise InvalidParameter(f"{name} = {value:.6g} is outside its limits [{lo:.6g}, {up:.6g}]")
        return arr

    def neutral(self) -> np.ndarray:
        """The closed (zero) configuration, shape ``(nq,)``."""
        return np.array(pin.neutral(self.model), dtype=float)

    def random_configuration(self, rng: np.random.Generator | int | None = None, n: int | None = None) -> np.ndarray:
        """Uniform random configuration(s) within the joint limits.

        Args:
            rng: a NumPy generator or a seed (no global state is used).
            n: number of samples; ``None`` returns a single ``(nq,)`` array.

        Returns:
            ``(nq,)`` or ``(n, nq)`` array (m, rad).
        """
        gen = np.random.default_rng(rng)
        size = (self.nq,) if n is None else (int(n), self.nq)
        return gen.uniform(self.lower, self.upper, size=size)

    # ------------------------------------------------------------ kinematics
    def frame_placement(self, q: np.ndarray, frame: str = TOOL_FRAME) -> pin.SE3:
        """Placement ``oMf`` of ``frame`` in the base frame at ``q``.

        Args:
            q: configuration, shape ``(nq,)`` (m, rad).
            frame: frame name (default ``hook_tcp``).

        Returns:
            ``pin.SE3``: rotation (3, 3) and translation (3,) in metres, base frame.
        """
        fid = self.frame_id(frame)
        qa = self.check_configuration(q)
        return pin.SE3(self._kin.placement(qa, fid))

    def frame_placements(self, q: np.ndarray, frames: tuple[str, ...]) -> dict[str, pin.SE3]:
        """Placements of several frames at ``q`` from one FK pass."""
        ids = {name: self.frame_id(name) for name in frames}
        self._kin.forward(self.check_configuration(q))
        return {name: pin.SE3(self._kin.frame(fid)) for name, fid in ids.items()}

    def joint_placements(self, q: np.ndarray) -> tuple[pin.SE3, ...]:
        """Placements ``oMi`` of every joint ``1 .. njoints - 1`` at ``q`` (copies; base frame)."""
        self._kin.forward(self.check_configuration(q))
        return tuple(pin.SE3(self._kin.joint(j)) for j in range(1, self.model.njoints))

    def kinematics(self) -> Kinematics:
        """A new private :class:`~bushing_pin.kinematics.Kinematics` workspace of this model (for a hot loop)."""
        return Kinematics(self.model)

    def frame_jacobian(
        self, q: np.ndarray, frame: str = TOOL_FRAME, reference: ReferenceFrame = "local_world_aligned"
    ) -> np.ndarray:
        """Frame Jacobian, shape ``(6, nq)``, rows ``[v; w]``.

        Args:
            q: configuration, shape ``(nq,)`` (m, rad).
            frame: frame name.
            reference: ``"local"`` (velocity of the frame origin and angular
                velocity, both in the frame's axes), ``"world"`` (spatial
                velocity at the base origin, base axes: the POE space
                Jacobian), or ``"local_world_aligned"`` (velocity of the frame
                origin and angular velocity in base axes).

        Returns:
            Jacobian in m/s and rad/s per unit joint speed.
        """
        if reference not in REFERENCE_FRAMES:
            raise InvalidParameter(f"reference must be one of {sorted(REFERENCE_FRAMES)}, got {reference!r}")
        fid = self.frame_id(frame)
        qa = self.check_configuration(q)
        return np.array(self._kin.frame_jacobian(qa, fid, REFERENCE_FRAMES[reference]))

    # ------------------------------------------------------------- geometry
    def dimensions(self) -> Dimensions:
        """Read the paper's dimensions back from the joint placements (m).

        Valid for the nominal manipulator (joint frames aligned with S at q = 0);
        IK, scan and load use this instead of re-typing numbers.
        """
        jp = {self.model.names[j]: self.model.jointPlacements[j].translation for j in range(1, self.model.njoints)}
        try:
            h1 = jp["horizontal_slide"][2] + jp["vertical_lift"][2] + jp["turntable"][2]
            h5 = jp["luffing"][2]
            d5 = -jp["luffing"][1]
            d6 = jp["boom_translation"][1]
            a7 = -jp["hook_telescope"][0]
            d7 = -jp["hook_telescope"][1]
        except KeyError as exc:
            raise UnknownName(f"{self.source} is not the bushing manipulator: no joint {exc}") from None
        return Dimensions(h1=float(h1), h5=float(h5), d5=float(d5), d6=float(d6), a7=float(a7), d7=float(d7))
