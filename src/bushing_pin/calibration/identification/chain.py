"""The perturbed kinematic tree of the measured markers: batched FK and the analytic identification Jacobian.

The chain is every joint that supports at least one measured marker (the
union of their supports: for ``hook_tcp`` and ``upper_hook`` the seven joints,
``upper_hook`` riding on the first six). Joints outside it (wheels, a head,
the other arm) never move a marker: they may be of any type and are simply
carried along in ``q``. Chain joints are revolute (bounded or continuous,
``nq = 2`` as ``(cos, sin)``) or prismatic, about/along any axis through their
frame origin.

For configurations ``Q`` (N, nq) and a full error vector ``x``
(:class:`~bushing_pin.calibration.identification.params.ParameterLayout`) marker ``m`` is
measured in the measurement frame W as

    wMm(q) = B0 exp6(d_b) * prod_{j in support(m)} [ M_j exp6(d_j) exp(S_j (q_j + o_j)) ] * tool_m

with ``M_j`` Pinocchio's joint placements and ``S_j`` the joint's unit twist
(motion subspace). Every error parameter moves a marker by a spatial twist
(world frame W, at W's origin): a placement increment ``d_j`` by
``Ad(F_j) Jexp6(d_j)`` with ``F_j = wM_parent M_j exp6(d_j)``, an offset by
``Ad(wMi_j) S_j`` (a column of Pinocchio's WORLD Jacobian), the base by
``Ad(B0 exp6(d_b)) Jexp6(d_b)``; a joint that does not support marker ``m``
does not move it. A twist ``[v; w]`` moves a point ``p`` by ``v + w x p`` and
a rotation by ``w``; so the Jacobian is analytic and exact at any ``x``
(``Jexp6`` is the right Jacobian of ``exp6``), vectorised over N and the markers.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal, overload

import numpy as np
import pinocchio as pin

from bushing_pin import fastpath
from bushing_pin.calibration.identification.chain_kernel import chain_markers
from bushing_pin.calibration.identification.markers import Marker, as_markers
from bushing_pin.calibration.identification.params import ParameterLayout, check_measurement
from bushing_pin.errors import InvalidParameter, UnknownName
from bushing_pin.model import TOOL_FRAME, Manipulator
from bushing_pin.spatial import adjoint, hat


def se3_exp(d: np.ndarray) -> np.ndarray:
    """``exp6`` of a 6-vector ``[t; r]`` as a 4x4 matrix."""
    return np.array(pin.exp6(pin.Motion(np.asarray(d, float))).homogeneous)


def se3_jexp(d: np.ndarray) -> np.ndarray:
    """Right Jacobian of ``exp6`` at ``d`` (6x6): ``exp6(d + e) = exp6(d) exp6(Jexp6(d) e + O(e^2))``."""
    return np.array(pin.Jexp6(pin.Motion(np.asarray(d, float))))


@dataclass(frozen=True)
class Prediction:
    """Predicted markers and their Jacobian for N configurations and M markers.

    Attributes:
        R: ``(N, M, 3, 3)`` marker rotations in W.
        p: ``(N, M, 3)`` marker points / frame origins in W (m).
        J_point: ``(N, M, 3, size)`` d p / d x (m per unit), ``None`` when not requested.
        J_rot: ``(N, M, 3, size)`` rotation change in W per unit parameter (rad), ``None`` when not requested.
    """

    R: np.ndarray
    p: np.ndarray
    J_point: np.ndarray | None
    J_rot: np.ndarray | None


@dataclass(frozen=True)
class JacobianPrediction(Prediction):
    """A :class:`Prediction` with both Jacobians, what ``Chain.predict(..., jacobian=True)`` returns."""

    J_point: np.ndarray
    J_rot: np.ndarray


def _joint_type(model: pin.Model, j: int) -> str:
    """``revolute``, ``continuous`` (revolute with nq = 2) or ``prismatic``; else InvalidParameter."""
    joint = model.joints[j]
    short = joint.shortname()
    if joint.nv != 1 or not (short.startswith("JointModelR") or short.startswith("JointModelP")):
        raise InvalidParameter(
            f"joint {model.names[j]!r} ({short}) moves a measured marker, but only revolute, continuous and "
            "prismatic joints can be calibrated"
        )
    if short.startswith("JointModelP"):
        return "prismatic"
    return "continuous" if joint.nq == 2 else "revolute"


class Chain:
    """The joints of a Pinocchio model that move the measured markers, with their error model.

    Args:
        model: Pinocchio model (any joints; those supporting a marker must be 1-DoF).
        markers: the measured markers: a frame name (default ``hook_tcp``), a
            :class:`~bushing_pin.calibration.identification.markers.Marker`, or a sequence of them.
        base_nominal: nominal placement of the robot root in the measurement frame (4x4; default identity).

    Raises:
        UnknownName: a marker's frame is not in the model.
        InvalidParameter: a joint moving a marker is not revolute/prismatic, or no joint moves any marker.
    """

    def __init__(
        self,
        model: pin.Model,
        markers: str | Marker | Iterable[str | Marker] = TOOL_FRAME,
        base_nominal: np.ndarray | None = None,
    ) -> None:
        self.model = model
        self.markers = as_markers(markers)
        parents_of_marker, frame_M = [], []
        for mk in self.markers:
            if not model.existFrame(mk.frame):
                raise UnknownName(
                    f"marker {mk.name!r}: the model has no frame {mk.frame!r}; frames include "
                    + ", ".join(f.name for f in list(model.frames)[1:8])
                    + " ..."
                )
            fr = model.frames[model.getFrameId(mk.frame)]
            parents_of_marker.append(int(fr.parentJoint))
            M = np.array(fr.placement.homogeneous)
            M[:3, 3] = M[:3, 3] + M[:3, :3] @ np.array(mk.offset)
            frame_M.append(M)
        support = sorted({int(j) for p in parents_of_marker for j in model.supports[p][1:]})
        if not support:
            raise InvalidParameter(f"no joint moves the measured marker(s) {', '.join(m.name for m in self.markers)}")
        self.joint_ids = tuple(support)  # Pinocchio order: every parent before its children
        self.names = tuple(model.names[j] for j in self.joint_ids)
        self.kinds = tuple(_joint_type(model, j) for j in self.joint_ids)
        self.revolute = np.array([k != "prismatic" for k in self.kinds])
        self.idx_q = np.array([model.joints[j].idx_q for j in self.joint_ids])
        self.parents = tuple(
            self.joint_ids.index(model.parents[j]) if model.parents[j] != 0 else -1 for j in self.joint_ids
        )
        #: chain index of each marker's parent joint (-1: fixed to the root)
        self.marker_joint = tuple(self.joint_ids.index(p) if p != 0 else -1 for p in parents_of_marker)
        #: ``(M, n)`` True where joint k moves marker m
        self.marker_support = np.zeros((len(self.markers), len(self.joint_ids)), dtype=bool)
        for m, p in enumerate(parents_of_marker):
            for j in model.supports[p][1:]:
                self.marker_support[m, self.joint_ids.index(int(j))] = True
        q0 = pin.neutral(model)
        axes = []
        for j in self.joint_ids:
            jd = model.joints[j].createData()
            model.joints[j].calc(jd, q0)
            S = np.array(jd.S, float).reshape(6)
            if (np.linalg.norm(S[3:]) > 0.5 and np.linalg.norm(S[:3]) > 1e-12) or (
                np.linalg.norm(S[3:]) < 0.5 and np.linalg.norm(S[:3]) < 0.5
            ):
                raise InvalidParameter(
                    f"joint {model.names[j]}: only axis-through-origin revolute and prismatic joints are supported"
                )
            axes.append(S)
        self.axes = np.array(axes)  # (n, 6) unit twists [v; w] in the joint frames
        self._hat = np.array([np.cross(S[3:], np.eye(3)).T for S in self.axes])  # hat(w) per joint
        self._hat2 = self._hat @ self._hat
        self.placements = np.array([model.jointPlacements[j].homogeneous for j in self.joint_ids])
        #: ``(M, 4, 4)`` nominal marker placements in their parent joint frames
        self.marker_nominal = np.array(frame_M)
        self.base_nominal = (
            np.eye(4) if base_nominal is None else np.ascontiguousarray(base_nominal, float).reshape(4, 4)
        )
        self.nq = int(model.nq)
        #: the compiled fast path's arguments: parents and marker joints as int64, (M, 7 n + 6) moving columns
        self.parent_index, self.marker_parent_index = (
            np.array(self.parents, np.int64),
            np.array(self.marker_joint, np.int64),
        )
        moves = self.marker_support.astype(float)
        self.marker_columns = np.hstack([np.repeat(moves, 6, axis=1), moves, np.ones((len(self.markers), 6))])

    @classmethod
    def from_manipulator(
        cls,
        arm: Manipulator,
        markers: str | Marker | Iterable[str | Marker] = TOOL_FRAME,
        base_nominal: np.ndarray | None = None,
    ) -> Chain:
        """The chain of ``arm`` that moves ``markers`` (frame names or markers)."""
        for mk in as_markers(markers):
            arm.frame_id(mk.frame)  # raises UnknownName with the list of frames
        return cls(arm.model, markers, base_nominal)

    # ------------------------------------------------------------ names
    @property
    def n(self) -> int:
        """Number of chain joints."""
        return len(self.joint_ids)

    @property
    def marker_names(self) -> tuple[str, ...]:
        """Names of the measured markers, in order."""
        return tuple(m.name for m in self.markers)

    @property
    def frame(self) -> str:
        """The first marker's frame (the measured frame of a single-marker chain)."""
        return self.markers[0].frame

    @property
    def tool_nominal(self) -> np.ndarray:
        """The first marker's nominal placement in its parent joint frame (4x4)."""
        return self.marker_nominal[0]

    def marker_index(self, name: str) -> int:
        """Index of marker ``name``.

        Raises:
            UnknownName: not a measured marker of this chain.
        """
        names = self.marker_names
        if name not in names:
            raise UnknownName(f"unknown marker {name!r}; this chain measures {', '.join(names)}")
        return names.index(name)

    def layout(self, measurement: str) -> ParameterLayout:
        """The parameter layout of this chain for a measurement type."""
        return ParameterLayout(
            self.names, tuple(bool(r) for r in self.revolute), check_measurement(measurement), self.marker_names
        )

    # ------------------------------------------------------------ configurations
    def check_q(self, Q: np.ndarray) -> np.ndarray:
        """Validate configurations, shape ``(N, nq)``."""
        arr = np.asarray(Q, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != self.nq:
            raise InvalidParameter(f"configurations must have shape (N, {self.nq}), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InvalidParameter("configurations contain NaN or inf")
        return arr

    def joint_values(self, Q: np.ndarray) -> np.ndarray:
        """Chain joint values ``(N, n)`` (m, rad) of configurations ``(N, nq)`` (continuous: ``atan2(s, c)``)."""
        Q = np.asarray(Q, dtype=float)
        out = Q[:, self.idx_q].copy()
        for k, kind in enumerate(self.kinds):
            if kind == "continuous":
                out[:, k] = np.arctan2(Q[:, self.idx_q[k] + 1], Q[:, self.idx_q[k]])
        return out

    def with_joint_values(self, theta: np.ndarray, q_hold: np.ndarray | None = None) -> np.ndarray:
        """Configurations ``(N, nq)`` with chain joints at ``theta`` ``(N, n)`` and the rest at ``q_hold``.

        ``q_hold`` (``(nq,)``, default the neutral configuration) gives every joint outside the chain.
        """
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        base = np.array(pin.neutral(self.model), dtype=float) if q_hold is None else np.asarray(q_hold, float)
        Q = np.repeat(base[None], theta.shape[0], axis=0)
        for k, kind in enumerate(self.kinds):
            i = self.idx_q[k]
            if kind == "continuous":
                Q[:, i], Q[:, i + 1] = np.cos(theta[:, k]), np.sin(theta[:, k])
            else:
                Q[:, i] = theta[:, k]
        return Q

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` of the chain joints ``(n,)`` (continuous joints: -pi, pi)."""
        lo = np.array(self.model.lowerPositionLimit, dtype=float)[self.idx_q]
        hi = np.array(self.model.upperPositionLimit, dtype=float)[self.idx_q]
        for k, kind in enumerate(self.kinds):
            if kind == "continuous" or not (np.isfinite(lo[k]) and np.isfinite(hi[k]) and hi[k] > lo[k]):
                lo[k], hi[k] = (-np.pi, np.pi) if self.revolute[k] else (-1.0, 1.0)
        return lo, hi

    def random_configurations(
        self, rng: np.random.Generator | int, n: int, q_hold: np.ndarray | None = None
    ) -> np.ndarray:
        """``(n, nq)`` configurations: chain joints uniform within their limits, the rest at ``q_hold``."""
        gen = np.random.default_rng(rng)
        lo, hi = self.joint_limits()
        return self.with_joint_values(gen.uniform(lo, hi, size=(int(n), self.n)), q_hold)

    # ------------------------------------------------------------ kinematics
    def _joint_motion(self, k: int, theta: np.ndarray) -> np.ndarray:
        """``exp(S_k theta)`` for ``(N,)`` joint values, shape ``(N, 4, 4)`` (Rodrigues / translation)."""
        N = theta.shape[0]
        E = np.zeros((N, 4, 4))
        E[:, 3, 3] = 1.0
        if self.revolute[k]:
            E[:, :3, :3] = (
                np.eye(3)
                + np.sin(theta)[:, None, None] * self._hat[k]
                + (1.0 - np.cos(theta))[:, None, None] * self._hat2[k]
            )
        else:
            E[:, 0, 0] = E[:, 1, 1] = E[:, 2, 2] = 1.0
            E[:, :3, 3] = theta[:, None] * self.axes[k, :3]
        return E

    @overload
    def predict(
        self, x: np.ndarray, Q: np.ndarray, layout: ParameterLayout, jacobian: Literal[True] = True
    ) -> JacobianPrediction: ...
    @overload
    def predict(self, x: np.ndarray, Q: np.ndarray, layout: ParameterLayout, jacobian: bool) -> Prediction: ...
    def predict(self, x: np.ndarray, Q: np.ndarray, layout: ParameterLayout, jacobian: bool = True) -> Prediction:
        """Every marker in W and (optionally) its Jacobian w.r.t. the full parameter vector.

        Args:
            x: full parameter vector of ``layout`` (SI).
            Q: ``(N, nq)`` configurations (m, rad).
            layout: the parameter layout (its measurement type fixes the tool part; its markers must be
                this chain's).
            jacobian: also return ``J_point`` and ``J_rot``.

        Returns:
            A :class:`Prediction` (points/frame origins in m, rotations; Jacobians per unit parameter).

        The fast path (:func:`~bushing_pin.calibration.identification.chain_kernel.chain_markers`) keeps
        rotations and origins and never forms the twists' adjoints; inside :func:`bushing_pin.fastpath.reference`
        the homogeneous matrices below run instead (the same values to rounding).
        """
        x, Q, theta = self._checked(x, Q, layout)
        if fastpath.fast():
            R, p, J_point, J_rot = chain_markers(self, x, theta, layout, jacobian)
            if J_point is None or J_rot is None:
                return Prediction(R=R, p=p, J_point=None, J_rot=None)
            return JacobianPrediction(R=R, p=p, J_point=J_point, J_rot=J_rot)
        N, n, M = Q.shape[0], self.n, len(self.markers)
        d_base = x[layout.base_slice]
        B = self.base_nominal @ se3_exp(d_base)
        F = np.empty((n, N, 4, 4))  # joint frames before their motion, in W
        T = np.empty((n, N, 4, 4))  # joint frames after their motion, in W
        Jr = []
        for k in range(n):
            d = x[layout.placement_slice(k)]
            Mk = self.placements[k] @ se3_exp(d)
            parent = B[None] if self.parents[k] < 0 else T[self.parents[k]]
            F[k] = parent @ Mk
            T[k] = F[k] @ self._joint_motion(k, theta[:, k])
            if jacobian:
                Jr.append(se3_jexp(d))
        last = np.empty((N, M, 4, 4))  # each marker's parent joint frame in W
        wMm = np.empty((N, M, 4, 4))
        for m in range(M):
            k = self.marker_joint[m]
            last[:, m] = np.broadcast_to(B, (N, 4, 4)) if k < 0 else T[k]
            wMm[:, m] = last[:, m] @ self.marker_placement(m, x[layout.marker_slice(m)])
        R, p = wMm[..., :3, :3], wMm[..., :3, 3]
        if not jacobian:
            return Prediction(R=R, p=p, J_point=None, J_rot=None)
        common = 7 * n + 6
        tw = np.zeros((N, 6, common))
        for k in range(n):
            tw[:, :, layout.placement_slice(k)] = adjoint(F[k]) @ Jr[k]
            tw[:, :, layout.offset_slice.start + k] = adjoint(T[k]) @ self.axes[k]
        tw[:, :, layout.base_slice] = (adjoint(B) @ se3_jexp(d_base))[None]
        J_point = np.zeros((N, M, 3, layout.size))
        J_rot = np.zeros((N, M, 3, layout.size))
        for m in range(M):
            cols = np.ones(common, dtype=bool)
            for j in np.flatnonzero(~self.marker_support[m]):
                cols[layout.placement_slice(int(j))] = False
                cols[layout.offset_slice.start + j] = False
            tw_m = tw * cols  # joints that do not support marker m do not move it
            # point velocity v + w x p = v - hat(p) w ; rotation velocity w
            J_point[:, m, :, :common] = tw_m[:, :3] - hat(p[:, m]) @ tw_m[:, 3:]
            J_rot[:, m, :, :common] = tw_m[:, 3:]
            sl = layout.marker_slice(m)
            if layout.tool_size == 3:
                J_point[:, m, :, sl] = last[:, m, :3, :3]
            else:
                tw_t = adjoint(wMm[:, m]) @ se3_jexp(x[sl])
                J_point[:, m, :, sl] = tw_t[:, :3] - hat(p[:, m]) @ tw_t[:, 3:]
                J_rot[:, m, :, sl] = tw_t[:, 3:]
        return JacobianPrediction(R=R, p=p, J_point=J_point, J_rot=J_rot)

    def point_jacobian(self, x: np.ndarray, Q: np.ndarray, layout: ParameterLayout) -> tuple[np.ndarray, np.ndarray]:
        """The markers' points and their Jacobian only (what position and distance residuals use).

        Args:
            x: full parameter vector of ``layout`` (SI).
            Q: ``(N, nq)`` configurations (m, rad).
            layout: the parameter layout (as :meth:`predict`).

        Returns:
            ``(p, J_point)``: ``(N, M, 3)`` points in W (m) and ``(N, M, 3, size)`` d p / d x, the values of
            :meth:`predict`'s (the fast path skips the rotation Jacobian; the reference runs :meth:`predict`).
        """
        if not fastpath.fast():
            pred = self.predict(x, Q, layout, jacobian=True)
            return pred.p, pred.J_point
        x, _, theta = self._checked(x, Q, layout)
        _, p, J_point, _ = chain_markers(self, x, theta, layout, True, rotations=False)
        assert J_point is not None
        return p, J_point

    def _checked(
        self, x: np.ndarray, Q: np.ndarray, layout: ParameterLayout
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, Q, theta)``: the checked parameter vector and configurations, ``(N, n)`` joint values + offsets."""
        x = layout.check(x)
        if layout.markers != self.marker_names or layout.n_joints != self.n:
            raise InvalidParameter(
                f"layout of markers {layout.markers} and {layout.n_joints} joints does not fit this chain "
                f"({self.marker_names}, {self.n} joints)"
            )
        Q = self.check_q(Q)
        return x, Q, self.joint_values(Q) + x[layout.offset_slice]

    def marker_placement(self, m: int, dt: np.ndarray) -> np.ndarray:
        """Marker ``m`` in its parent joint frame (4x4) for its tool parameters ``dt``.

        Args:
            m: marker index.
            dt: ``(3,)`` point offset (m, parent-joint axes; translation corrected, rotation kept) or
                ``(6,)`` frame increment ``[t (m); r (rad)]`` applied on the right of the nominal frame.
        """
        dt = np.asarray(dt, dtype=float)
        nominal = self.marker_nominal[m]
        if dt.shape == (3,):
            tool = nominal.copy()
            tool[:3, 3] += dt
            return tool
        if dt.shape == (6,):
            return nominal @ se3_exp(dt)
        raise InvalidParameter(f"tool parameters must have shape (3,) or (6,), got {dt.shape}")

    def tool_placement(self, dt: np.ndarray) -> np.ndarray:
        """The first marker's placement in its parent joint frame (see :meth:`marker_placement`)."""
        return self.marker_placement(0, dt)

    def point_from_frame(self, m: int, dt6: np.ndarray) -> np.ndarray:
        """The point offset ``(3,)`` (parent-joint axes, m) of marker ``m`` whose frame increment is ``dt6``."""
        return self.marker_placement(m, dt6)[:3, 3] - self.marker_nominal[m][:3, 3]

    def with_nominal_base(self, base_nominal: np.ndarray) -> Chain:
        """A copy whose nominal base placement (4x4, root in W) is ``base_nominal``."""
        return Chain(self.model, self.markers, base_nominal)

    def with_markers(self, markers: str | Marker | Iterable[str | Marker]) -> Chain:
        """The same model and base with other measured markers."""
        return Chain(self.model, markers, self.base_nominal)
