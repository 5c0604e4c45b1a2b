"""Virtual-joint (lumped-compliance) stiffness model of the manipulator.

The structure is an open chain of rigid links with compliance lumped in
*virtual joints* (the VJM of heavy industrial robots):

* one 1-D spring per actuated joint, along its motion (compliance ``c_j`` in
  m/N for the prismatic joints, rad/(N m) for the turntable and the luffing
  joint), whose Jacobian column is the joint's column of the frame Jacobian;
* one 6-D spring at the tip of each boom segment, with the Euler-Bernoulli tip
  compliance of :mod:`bushing_pin.load.beam`. The segments follow the arm:
  ``luffing_boom`` (luffing axis -> boom head at theta6 = 0, length d6),
  ``inner_cylinder`` (its overhang, length theta6), ``cross_arm`` (boom head ->
  upper hook, length a7) and ``hook_boom`` (upper hook -> lower hook, length
  d7 + theta7). Their end points are read from the Pinocchio model at ``q``.

For hooks ``k`` loaded by wrenches ``F_k = [f; m]`` (at the frame origin, base
axes) the deflection twists ``delta_k = [d; phi]`` are

``delta = J C J^T F``  (the brief's ``J K^-1 J^T F``),

with ``J`` the stacked ``(12, n_v)`` Jacobian of the virtual joints for both
hooks and ``C = K^-1`` block-diagonal. The Cartesian compliance ``J C J^T``
``(12, 12)`` is symmetric positive semi-definite and linear in the parameter
vector ``theta`` (7 joint compliances + 4 x 6 segment flexibilities), which
:meth:`StiffnessModel.regressor` exposes for identification.

Small-deflection assumption: the Jacobians are those of the undeformed arm.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from bushing_pin import fastpath
from bushing_pin.errors import InvalidParameter, UnknownName
from bushing_pin.kinematics import Kinematics
from bushing_pin.load.beam import (
    FLEXIBILITY_NAMES,
    FLEXIBILITY_UNITS,
    Section,
    tip_compliance_basis,
)
from bushing_pin.load.compliance_jit import compliance_times as _compliance_times
from bushing_pin.load.compliance_jit import segment_springs
from bushing_pin.load.loadcase import HOOK_FRAMES
from bushing_pin.model import Manipulator
from bushing_pin.spatial import hat

#: Boom segments in chain order, and the hooks each one carries.
SEGMENTS: tuple[str, ...] = ("luffing_boom", "inner_cylinder", "cross_arm", "hook_boom")
SEGMENT_LOADS: dict[str, tuple[str, ...]] = {
    "luffing_boom": HOOK_FRAMES,
    "inner_cylinder": HOOK_FRAMES,
    "cross_arm": HOOK_FRAMES,
    "hook_boom": (HOOK_FRAMES[0],),
}

#: Nominal sections (m) before the fit to the paper's FEA: thin-walled steel tubes sized like the URDF boxes.
NOMINAL_SECTIONS: dict[str, Section] = {
    "luffing_boom": Section.box(0.40, 0.40, 0.012),
    "inner_cylinder": Section.tube(0.13, 0.020),
    "cross_arm": Section.box(0.25, 0.25, 0.010),
    "hook_boom": Section.box(0.30, 0.25, 0.008),
}
#: Nominal joint stiffnesses (N/m or N m/rad) before the fit: slides/lift 1e9, slewing ring and
#: luffing cylinder 1e10 N m/rad, the boom cylinders 5e8 N/m.
NOMINAL_JOINT_STIFFNESS: dict[str, float] = {
    "longitudinal_slide": 1e9,
    "horizontal_slide": 1e9,
    "vertical_lift": 1e9,
    "turntable": 1e10,
    "luffing": 1e10,
    "boom_translation": 5e8,
    "hook_telescope": 5e8,
}


def parameter_names(joint_names: tuple[str, ...]) -> tuple[str, ...]:
    """Names of the entries of ``theta``: ``joint:<name>`` then ``<segment>:<flexibility>``."""
    return tuple(f"joint:{j}" for j in joint_names) + tuple(f"{s}:{f}" for s in SEGMENTS for f in FLEXIBILITY_NAMES)


def parameter_units(joint_kinds: tuple[str, ...]) -> tuple[str, ...]:
    """Units of the entries of ``theta`` (joint kinds ``"prismatic"``/``"revolute"`` in chain order)."""
    joint = tuple("m/N" if k == "prismatic" else "rad/(N m)" for k in joint_kinds)
    return joint + FLEXIBILITY_UNITS * len(SEGMENTS)


@dataclass(frozen=True)
class ComplianceGeometry:
    """Virtual-joint Jacobians of both hooks at one configuration.

    Attributes:
        q: ``(7,)`` configuration (m, rad).
        joint_jacobian: ``(12, 7)`` rows ``[v; w]`` of ``hook_tcp`` then ``upper_hook``
            (``local_world_aligned``).
        segment_jacobians: ``(4, 12, 6)`` Jacobians of the segment tip springs
            (virtual coordinates ``[d; phi]`` in the segment axes ``(a, u, w)``).
        segment_lengths: ``(4,)`` (m).
        segment_axes: ``(4, 3, 3)`` columns ``a, u, w`` in base axes.
        segment_tips: ``(4, 3)`` tip points (m, base frame).
    """

    q: np.ndarray
    joint_jacobian: np.ndarray
    segment_jacobians: np.ndarray
    segment_lengths: np.ndarray
    segment_axes: np.ndarray
    segment_tips: np.ndarray

    def basis(self) -> np.ndarray:
        """``(n_theta, 12, 12)``: the Cartesian compliance is ``sum_k theta_k basis[k]``."""
        Jq = self.joint_jacobian
        out = [np.outer(Jq[:, j], Jq[:, j]) for j in range(Jq.shape[1])]
        for G, length in zip(self.segment_jacobians, self.segment_lengths):
            out.extend(G @ S @ G.T for S in tip_compliance_basis(length))
        return np.array(out)


def compliance_geometry(arm: Manipulator, q: np.ndarray) -> ComplianceGeometry:
    """Jacobians of every virtual joint for both hooks at ``q`` (small-deflection, undeformed arm).

    One pass of the joints' Jacobians in the arm's shared workspace (kept with the arm's constants: the
    joints' ids, the boom's axis, its head's offset), both hook Jacobians read from it, the four segments'
    frames and spring Jacobians built in one compiled pass (:func:`~bushing_pin.load.compliance_jit.segment_springs`:
    the operations of :func:`_compliance_geometry_reference`, which runs inside
    :func:`bushing_pin.fastpath.reference`; the numbers agree to rounding).

    Raises:
        InvalidParameter: a segment of zero (cross arm, hook boom) or negative (boom) length at ``q``.
    """
    if not fastpath.fast():
        return _compliance_geometry_reference(arm, q)
    qa = arm.check_configuration(q)
    const = _arm_constants(arm)
    kin = const.kin
    kin.joint_jacobians(qa)  # also places the joints (oMi)
    J = np.empty((12, kin.model.nv))
    low_hook, up_hook = (kin.frame(fid).translation for fid in const.fids)
    for k, fid in enumerate(const.fids):
        J[6 * k : 6 * k + 6] = kin.frame_jacobian_after(fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    G, lengths, axes, tips, bad, length = segment_springs(
        kin.joint(const.jl).homogeneous,
        kin.joint(const.jb).homogeneous,
        np.array(low_hook),
        np.array(up_hook),
        const.head_offset,
        const.boom_axis,
        const.loads,
    )
    if bad >= 0:
        kind = "negative length" if bad < 2 else "zero length"
        raise InvalidParameter(f"segment {SEGMENTS[bad]} has {kind} {length:.4g} m at q = {qa.tolist()}")
    return ComplianceGeometry(qa, J, G, lengths, axes, tips)


@dataclass(frozen=True)
class _ArmConstants:
    """What :func:`compliance_geometry` needs of an arm that does not depend on ``q`` (and its own workspace)."""

    kin: Kinematics
    jl: int
    jb: int
    fids: tuple[int, int]
    head_offset: np.ndarray  # (3,) the boom joint's origin in the luffing joint's frame (m)
    boom_axis: np.ndarray
    loads: np.ndarray  # (4, 2) 1.0 where segment s carries hook k


_CONSTANTS: weakref.WeakKeyDictionary[Manipulator, _ArmConstants] = weakref.WeakKeyDictionary()


def _arm_constants(arm: Manipulator) -> _ArmConstants:
    """The arm's :class:`_ArmConstants`, built on first use and kept while the arm lives.

    Its workspace is the arm's shared one (:meth:`~bushing_pin.model.Manipulator.workspace`; the arm's own data
    is not written), reused by every call on this arm: one thread at a time (the Monte Carlo runs processes).
    """
    const = _CONSTANTS.get(arm)
    if const is None or const.kin.model is not arm.model:
        model = arm.model
        jl, jb = model.getJointId("luffing"), model.getJointId("boom_translation")
        fids = (arm.frame_id(HOOK_FRAMES[0]), arm.frame_id(HOOK_FRAMES[1]))
        loads = np.array([[float(f in SEGMENT_LOADS[s]) for f in HOOK_FRAMES] for s in SEGMENTS])
        const = _ArmConstants(
            arm.workspace(),
            jl,
            jb,
            fids,
            np.array(model.jointPlacements[jb].translation, dtype=float),
            _prismatic_axis(model, jb),
            loads,
        )
        _CONSTANTS[arm] = const
    return const


def _compliance_geometry_reference(arm: Manipulator, q: np.ndarray) -> ComplianceGeometry:
    """:func:`compliance_geometry` one segment at a time, two Jacobian passes (the reference arithmetic)."""
    qa = arm.check_configuration(q)
    kin = arm.kinematics()  # a private workspace: arm.data is not written
    model, data = kin.model, kin.data
    jl, jb = model.getJointId("luffing"), model.getJointId("boom_translation")
    kin.forward_frames(qa)
    oMl = pin.SE3(data.oMi[jl])
    oMb = pin.SE3(data.oMi[jb])
    fids = [arm.frame_id(f) for f in HOOK_FRAMES]
    head0 = (oMl * model.jointPlacements[jb]).translation  # luffing-boom tip (theta6 = 0)
    head = oMb.translation
    up_hook = data.oMf[fids[1]].translation.copy()
    low_hook = data.oMf[fids[0]].translation.copy()
    Rb = oMb.rotation
    boom_axis = Rb @ _prismatic_axis(model, jb)
    z_l = Rb[:, 2]
    ends = {
        "luffing_boom": (oMl.translation, head0, boom_axis),
        "inner_cylinder": (head0, head, boom_axis),
        "cross_arm": (head, up_hook, None),
        "hook_boom": (up_hook, low_hook, None),
    }
    J = np.vstack([np.array(kin.frame_jacobian(qa, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)) for fid in fids])
    points = {HOOK_FRAMES[0]: low_hook, HOOK_FRAMES[1]: up_hook}
    n_seg = len(SEGMENTS)
    G_all = np.zeros((n_seg, 12, 6))
    lengths = np.empty(n_seg)
    axes = np.empty((n_seg, 3, 3))
    tips = np.empty((n_seg, 3))
    for i, name in enumerate(SEGMENTS):
        root, tip, a = ends[name]
        span = tip - root
        if a is None:
            length = float(np.linalg.norm(span))
            if length < 1e-9:
                raise InvalidParameter(f"segment {name} has zero length at q = {qa.tolist()}")
            a = span / length
        else:
            length = float(span @ a)
            if length < -1e-9:
                raise InvalidParameter(f"segment {name} has negative length {length:.4g} m at q = {qa.tolist()}")
            length = max(length, 0.0)
        u = z_l - (z_l @ a) * a
        u /= np.linalg.norm(u)
        R = axes[i]
        R[:, 0], R[:, 1], R[:, 2] = a, u, np.cross(a, u)
        G = G_all[i]
        for k, frame in enumerate(HOOK_FRAMES):
            if frame in SEGMENT_LOADS[name]:
                G[6 * k : 6 * k + 3, :3] = R
                G[6 * k : 6 * k + 3, 3:] = -hat(points[frame] - tip) @ R
                G[6 * k + 3 : 6 * k + 6, 3:] = R
        lengths[i] = length
        tips[i] = tip
    return ComplianceGeometry(qa, J, G_all, lengths, axes, tips)


def _prismatic_axis(model: pin.Model, joint_id: int) -> np.ndarray:
    """Unit motion axis of a prismatic joint in its own frame."""
    jm = model.joints[joint_id]
    jd = jm.createData()
    jm.calc(jd, pin.neutral(model))
    v = np.array(jd.S, dtype=float).reshape(6)[:3]
    return v / np.linalg.norm(v)


@dataclass(frozen=True)
class StiffnessModel:
    """Lumped compliances of the arm, linear parameter vector ``theta``.

    Attributes:
        theta: ``(31,)`` 7 joint compliances (m/N or rad/(N m)) then for each of
            :data:`SEGMENTS` the six flexibilities of :data:`~bushing_pin.load.beam.FLEXIBILITY_NAMES`.
        names: parameter names (:func:`parameter_names`).
        units: parameter units.
        sections: the sections the flexibilities came from (``None`` after a fit
            or an identification changed them).
    """

    theta: np.ndarray
    names: tuple[str, ...]
    units: tuple[str, ...]
    sections: dict[str, Section] | None = field(default=None)

    def __post_init__(self) -> None:
        th = np.asarray(self.theta, dtype=float)
        if th.shape != (len(self.names),):
            raise InvalidParameter(f"theta must have shape ({len(self.names)},), got {th.shape}")
        if not np.all(np.isfinite(th)) or np.any(th < 0):
            bad = [n for n, v in zip(self.names, th) if not np.isfinite(v) or v < 0]
            raise InvalidParameter(f"compliances must be finite and >= 0; bad: {', '.join(bad)}")
        object.__setattr__(self, "theta", th)

    @classmethod
    def from_sections(
        cls,
        arm: Manipulator,
        sections: dict[str, Section] | None = None,
        joint_stiffness: dict[str, float] | None = None,
    ) -> StiffnessModel:
        """Build from sections per segment and joint stiffnesses (N/m, N m/rad; ``inf`` = rigid).

        Unlisted entries take :data:`NOMINAL_SECTIONS` / :data:`NOMINAL_JOINT_STIFFNESS`.

        Raises:
            UnknownName: a segment or joint that does not exist.
            InvalidParameter: a stiffness <= 0.
        """
        secs = dict(NOMINAL_SECTIONS)
        for key, value in (sections or {}).items():
            if key not in SEGMENTS:
                raise UnknownName(f"unknown segment {key!r}; segments: {', '.join(SEGMENTS)}")
            secs[key] = value
        stiff = dict(NOMINAL_JOINT_STIFFNESS)
        for joint, k_joint in (joint_stiffness or {}).items():
            arm.joint_index(joint)
            if not k_joint > 0:
                raise InvalidParameter(f"joint stiffness of {joint} = {k_joint!r} must be > 0 (inf = rigid)")
            stiff[joint] = float(k_joint)
        joints = np.array([1.0 / stiff[j] for j in arm.joint_names])
        theta = np.concatenate([joints] + [secs[s].flexibilities() for s in SEGMENTS])
        kinds = tuple(j.kind for j in arm.joints)
        return cls(theta, parameter_names(arm.joint_names), parameter_units(kinds), secs)

    def with_theta(self, theta: np.ndarray) -> StiffnessModel:
        """The same parameterisation with new values (sections dropped)."""
        return StiffnessModel(np.asarray(theta, dtype=float), self.names, self.units, None)

    def cartesian_compliance(self, geometry: ComplianceGeometry) -> np.ndarray:
        """``J C J^T``, shape ``(12, 12)``: maps the stacked hook wrenches to the stacked deflection twists.

        Assembled block by block (``J_q diag(c) J_q^T`` plus ``G_s C_s G_s^T`` per segment): the sum of
        :meth:`cartesian_compliance_from_basis` in another order, equal to it to rounding (relative 1e-15).
        """
        Jq = geometry.joint_jacobian
        nj = Jq.shape[1]
        out = (Jq * self.theta[:nj]) @ Jq.T
        for s, (G, length) in enumerate(zip(geometry.segment_jacobians, geometry.segment_lengths)):
            out += G @ _tip_matrix(float(length), self.theta[nj + 6 * s : nj + 6 * s + 6]) @ G.T
        return out

    def cartesian_compliance_from_basis(self, geometry: ComplianceGeometry) -> np.ndarray:
        """``J C J^T`` as ``sum_k theta_k basis[k]`` (the reference :meth:`cartesian_compliance` is tested on)."""
        return np.tensordot(self.theta, geometry.basis(), axes=1)

    def deflection(self, arm: Manipulator, q: np.ndarray, wrenches: np.ndarray) -> np.ndarray:
        """Deflection twists of both hooks, shape ``(2, 6)`` rows ``[d (m); phi (rad)]``, base axes.

        Args:
            arm: the manipulator.
            q: ``(7,)`` configuration (m, rad).
            wrenches: ``(2, 6)`` ``[f; m]`` at ``hook_tcp`` and ``upper_hook`` (N, N m), base axes.
        """
        W = _check_wrenches(wrenches)
        geometry = compliance_geometry(arm, q)
        if not fastpath.fast():
            return (self.cartesian_compliance(geometry) @ W.reshape(12)).reshape(2, 6)
        return self.compliance_times(geometry, W.reshape(12)).reshape(2, 6)

    def compliance_times(self, geometry: ComplianceGeometry, wrench: np.ndarray) -> np.ndarray:
        """``(12,)`` deflection twists ``[d (m); phi (rad)]`` of the stacked hook wrenches (N, N m; base axes).

        ``J C J^T w`` without the ``(12, 12)`` matrix (each spring's Jacobian applied to ``w`` and back, compiled:
        :func:`bushing_pin.load.compliance_jit.compliance_times`): :meth:`cartesian_compliance` times ``wrench``,
        to rounding.
        """
        return _compliance_times(
            np.ascontiguousarray(geometry.joint_jacobian, dtype=float),
            self.theta,
            np.ascontiguousarray(geometry.segment_jacobians, dtype=float),
            np.ascontiguousarray(geometry.segment_lengths, dtype=float),
            np.ascontiguousarray(wrench, dtype=float),
        )

    def deflections(self, arm: Manipulator, Q: np.ndarray, wrenches: np.ndarray) -> np.ndarray:
        """Deflections along a path: ``Q`` ``(N, 7)`` -> ``(N, 2, 6)``; wrenches ``(2, 6)`` or ``(N, 2, 6)``."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        W = np.asarray(wrenches, dtype=float)
        Ws = np.broadcast_to(W, (len(Q), 2, 6)) if W.ndim == 2 else W
        return np.array([self.deflection(arm, q, w) for q, w in zip(Q, Ws)])

    def contributions(self, geometry: ComplianceGeometry, wrenches: np.ndarray) -> dict[str, np.ndarray]:
        """Deflection ``(2, 6)`` caused by each joint and each segment (they add up to the total)."""
        W = _check_wrenches(wrenches).reshape(12)
        B = geometry.basis()
        out: dict[str, np.ndarray] = {}
        for name, th, Bk in zip(self.names, self.theta, B):
            key = name.split(":")[0] if not name.startswith("joint:") else name
            out[key] = out.get(key, np.zeros(12)) + th * (Bk @ W)
        return {k: v.reshape(2, 6) for k, v in out.items()}

    def regressor(self, geometry: ComplianceGeometry, wrenches: np.ndarray) -> np.ndarray:
        """``(12, n_theta)`` matrix ``Phi`` with ``delta = Phi @ theta`` (identification)."""
        W = _check_wrenches(wrenches).reshape(12)
        return np.einsum("kij,j->ik", geometry.basis(), W)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready parameters (SI units)."""
        out: dict[str, object] = {
            "theta": {n: float(v) for n, v in zip(self.names, self.theta)},
            "units": dict(zip(self.names, self.units)),
        }
        if self.sections is not None:
            out["sections"] = {k: v.to_dict() for k, v in self.sections.items()}
        return out


def _tip_matrix(length: float, flex: np.ndarray) -> np.ndarray:
    """:func:`~bushing_pin.load.beam.tip_compliance` ``(6, 6)`` written out (its basis has 10 non-zero entries)."""
    return _tip_matrices(np.array([float(length)]), np.asarray(flex, dtype=float))[0]


def _tip_matrices(lengths: np.ndarray, flex: np.ndarray) -> np.ndarray:
    """``(n, 6, 6)`` tip compliances of ``n`` segments of ``lengths`` (m), ``flex`` ``(6 n,)`` segment by segment.

    Rows/columns ``[d_a, d_u, d_w, phi_a, phi_u, phi_w]``; each segment's six flexibilities in the order of
    :data:`~bushing_pin.load.beam.FLEXIBILITY_NAMES` (axial, torsion, bending u, bending w, shear u, shear w).
    """
    f = flex.reshape(len(lengths), 6).T
    lv, l2, l3 = lengths, lengths**2 / 2.0, lengths**3 / 3.0
    C = np.zeros((len(lengths), 6, 6))
    C[:, 0, 0] = f[0] * lv
    C[:, 3, 3] = f[1] * lv
    C[:, 1, 1] = f[2] * l3 + f[4] * lv
    C[:, 1, 5] = C[:, 5, 1] = f[2] * l2
    C[:, 5, 5] = f[2] * lv
    C[:, 2, 2] = f[3] * l3 + f[5] * lv
    C[:, 2, 4] = C[:, 4, 2] = -f[3] * l2
    C[:, 4, 4] = f[3] * lv
    return C


def _check_wrenches(wrenches: np.ndarray) -> np.ndarray:
    W = np.asarray(wrenches, dtype=float)
    if W.shape != (2, 6) or not np.all(np.isfinite(W)):
        raise InvalidParameter(f"wrenches must be a finite (2, 6) array [f; m] for {HOOK_FRAMES}, got {W.shape}")
    return W
