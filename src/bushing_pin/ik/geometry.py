"""The closed-form structure of the arm, read from the Pinocchio model once per arm.

The analytic IK relies on the structure of the manipulator (docs/errata.md):

* orientation ``R = Rz(theta4) Rx(theta5)``; boom direction
  ``b = R[:, 1] = (-s4 c5, c4 c5, s5)``;
* tool origin ``p = (theta2, theta1, H + theta3) + Rz(theta4) (-a7, -d5, 0) + L b``
  with the boom length ``L = d6 - d7 + theta6 - theta7`` and ``H = h1 + h5``.

:class:`ArmGeometry` holds the few numbers this needs (dimensions from
:meth:`Manipulator.dimensions`, limits from the model), and checks the formula
above against Pinocchio's FK at a few configurations when it is built. A model
that follows it (the nominal URDF, any ``--set`` dimensions) is *exact*: the closed
form is its IK. A model of the same chain that deviates from it (a calibrated
URDF: tilted axes, shifted joints, another root frame) gets an *approximate*
geometry, read from its FK at q = 0 in its ``base_link`` frame, which seeds the
Newton refinement of :mod:`bushing_pin.ik.refine`. :func:`geometry_of` (exact
models only) and :func:`geometry_and_scratch` cache both per arm.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from bushing_pin.dimensions import JOINT_NAMES
from bushing_pin.errors import BushingPinError, InvalidParameter
from bushing_pin.model import TOOL_FRAME, Manipulator

#: Indices of the joints in ``q`` (chain order, :data:`~bushing_pin.dimensions.JOINT_NAMES`).
I_LONG, I_HOR, I_LIFT, I_TURN, I_LUFF, I_BOOM, I_HOOK = range(7)
#: Chassis joints in the order of the position components they move: x <- theta2, y <- theta1, z <- theta3.
CHASSIS_OF_AXIS = (I_HOR, I_LONG, I_LIFT)

#: Agreement needed between a fixed turntable/luffing value and the one the direction needs (rad).
ANGLE_TOLERANCE = 1e-9
#: Agreement needed between a fixed chassis joint and the target when the boom is perpendicular to it (m).
POSITION_TOLERANCE = 1e-10
#: Slack on joint limits and on the feasible L interval, for targets computed at a limit (m, rad).
LIMIT_TOLERANCE = 1e-12
#: Below this |cos theta5| the boom is vertical and theta4 does not change the direction.
SINGULAR_COS = 1e-12
#: Largest |FK(formula) - FK(Pinocchio)| for the closed form to be the model's IK (m).
STRUCTURE_TOLERANCE = 1e-9
#: Largest |FK(formula) - FK(Pinocchio)| for the closed form to seed the refinement (m): beyond it the
#: model is not this structure (a calibrated model deviates by millimetres).
SEED_TOLERANCE = 0.1
#: The upper hook's rope mouth (on the boom-translation link, d7 + theta7 ahead of ``hook_tcp``).
UPPER_HOOK_FRAME = "upper_hook"
#: Name of the frame in which the structure is read (the chassis deck, the paper's frame S).
BASE_FRAME = "base_link"


class KernelLimits(NamedTuple):
    """Limits in the order :mod:`bushing_pin.ik.kernel` takes them (m).

    Attributes:
        boom_lo, boom_hi: the boom lengths the two boom joints allow.
        bound: ``(lo2, up2, lo1, up1, lo3, up3)`` of the chassis joints for the interval.
        clamp: ``(lo1, up1, lo2, up2, lo3, up3, lo6, up6, lo7, up7)`` for :func:`~bushing_pin.ik.kernel.assemble`.
        boom_joints: ``(lo6, up6, lo7, up7)`` for :func:`~bushing_pin.ik.kernel.middle`.
    """

    boom_lo: float
    boom_hi: float
    bound: tuple[float, ...]
    clamp: tuple[float, ...]
    boom_joints: tuple[float, ...]


def _kernel_limits(k: float, blo: list[float], bhi: list[float], lo: list[float], up: list[float]) -> KernelLimits:
    return KernelLimits(
        boom_lo=k + lo[I_BOOM] - up[I_HOOK],
        boom_hi=k + up[I_BOOM] - lo[I_HOOK],
        bound=(blo[I_HOR], bhi[I_HOR], blo[I_LONG], bhi[I_LONG], blo[I_LIFT], bhi[I_LIFT]),
        clamp=(
            lo[I_LONG],
            up[I_LONG],
            lo[I_HOR],
            up[I_HOR],
            lo[I_LIFT],
            up[I_LIFT],
            lo[I_BOOM],
            up[I_BOOM],
            lo[I_HOOK],
            up[I_HOOK],
        ),
        boom_joints=(lo[I_BOOM], up[I_BOOM], lo[I_HOOK], up[I_HOOK]),
    )


@dataclass(frozen=True)
class ArmGeometry:
    """Constants of the closed form (metres, radians), read from one arm.

    Attributes:
        H: height of the luffing axis above the base frame at theta3 = 0, h1 + h5 (m).
        d5: offset of the luffing axis behind the turntable axis (m).
        a7: lateral offset of the hook boom (m).
        k: boom length at theta6 = theta7 = 0, d6 - d7 (m).
        lower: ``(7,)`` lower joint limits (m, rad).
        upper: ``(7,)`` upper joint limits (m, rad).
        names: joint names in configuration order.
    """

    H: float
    d5: float
    a7: float
    k: float
    lower: np.ndarray
    upper: np.ndarray
    names: tuple[str, ...]

    @cached_property
    def lo(self) -> tuple[float, ...]:
        """Lower limits as Python floats (fast scalar arithmetic)."""
        return tuple(float(x) for x in self.lower)

    @cached_property
    def up(self) -> tuple[float, ...]:
        """Upper limits as Python floats."""
        return tuple(float(x) for x in self.upper)

    @cached_property
    def boom_range(self) -> tuple[float, float]:
        """Smallest and largest boom length ``L`` the two boom joints allow (m)."""
        lo, up = self.lo, self.up
        return (self.k + lo[I_BOOM] - up[I_HOOK], self.k + up[I_BOOM] - lo[I_HOOK])

    @cached_property
    def fast(self) -> tuple[float, ...]:
        """The constants of the lean single-target path, one flat tuple of Python floats (built once).

        ``(a7, d5, H, k, lo5, up5, lo4, up4, lo5 - tol, up5 + tol, lo4 - tol, up4 + tol)`` with ``tol`` =
        :data:`LIMIT_TOLERANCE` and the paper's 1-based joint numbers (``lo``/``up`` = lower/upper limit),
        unpacked in one step by :func:`bushing_pin.ik.analytic._fast_middle`; the limits of the interval
        arithmetic come from :attr:`free_limits`.
        """
        lo, up, tol = self.lo, self.up, LIMIT_TOLERANCE
        return (
            self.a7,
            self.d5,
            self.H,
            self.k,
            lo[I_LUFF],
            up[I_LUFF],
            lo[I_TURN],
            up[I_TURN],
            lo[I_LUFF] - tol,
            up[I_LUFF] + tol,
            lo[I_TURN] - tol,
            up[I_TURN] + tol,
        )

    def kernel_limits(self, fix: dict[int, float]) -> KernelLimits:
        """The limit arguments of :mod:`bushing_pin.ik.kernel` with ``fix`` (joint index -> value) applied.

        A fixed chassis joint bounds the boom length through a window of +-:data:`POSITION_TOLERANCE`
        around its value (the agreement it needs when the boom is perpendicular to it) and is clamped
        exactly onto it; a fixed boom joint narrows the boom range and its own interval to its value.
        """
        if not fix:
            return self.free_limits
        lo, up = list(self.lo), list(self.up)
        window = POSITION_TOLERANCE - LIMIT_TOLERANCE
        bound_lo, bound_hi = list(lo), list(up)
        for j, v in fix.items():
            lo[j] = up[j] = v
            bound_lo[j], bound_hi[j] = (v - window, v + window) if j in CHASSIS_OF_AXIS else (v, v)
        return _kernel_limits(self.k, bound_lo, bound_hi, lo, up)

    @cached_property
    def free_limits(self) -> KernelLimits:
        """:meth:`kernel_limits` without fixed joints (computed once)."""
        return _kernel_limits(self.k, list(self.lo), list(self.up), list(self.lo), list(self.up))

    def chassis_offset(self, c4: float, s4: float) -> tuple[float, float, float]:
        """``(0, 0, H) + Rz(theta4) (-a7, -d5, 0)`` (m), base frame."""
        return (-self.a7 * c4 + self.d5 * s4, -self.a7 * s4 - self.d5 * c4, self.H)

    def fk(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closed-form tool position and boom direction, ``(..., 7)`` -> ``((..., 3), (..., 3))``."""
        q = np.asarray(q, dtype=float)
        c4, s4 = np.cos(q[..., I_TURN]), np.sin(q[..., I_TURN])
        c5, s5 = np.cos(q[..., I_LUFF]), np.sin(q[..., I_LUFF])
        L = self.k + q[..., I_BOOM] - q[..., I_HOOK]
        b = np.stack([-s4 * c5, c4 * c5, s5], axis=-1)
        p = (
            np.stack(
                [
                    q[..., I_HOR] - self.a7 * c4 + self.d5 * s4,
                    q[..., I_LONG] - self.a7 * s4 - self.d5 * c4,
                    q[..., I_LIFT] + self.H,
                ],
                axis=-1,
            )
            + L[..., None] * b
        )
        return p, b


class _Scratch:
    """Pinocchio data and the tool frame id, private to the IK (does not touch ``arm.data``).

    Attributes:
        exact: the closed form is the model's IK (deviation <= :data:`STRUCTURE_TOLERANCE`).
        deviation: largest closed-form vs Pinocchio FK difference found (m or rotation-matrix entries).
        oMbase: placement of :data:`BASE_FRAME` in the model's world (identity for the nominal URDF); the
            closed form works in that frame.
    """

    def __init__(self, arm: Manipulator) -> None:
        self.kin = arm.workspace()  # every use reads what it needs before it returns
        self.model, self.data = self.kin.model, self.kin.data
        self.fid = arm.frame_id(TOOL_FRAME)
        self.exact = True
        self.deviation = 0.0
        self.oMbase = pin.SE3.Identity()

    @cached_property
    def upper_fid(self) -> int:
        """Frame id of ``upper_hook`` (the upper hook's rope mouth)."""
        if not self.model.existFrame(UPPER_HOOK_FRAME):
            raise InvalidParameter(f"the model has no frame {UPPER_HOOK_FRAME!r}")
        return int(self.model.getFrameId(UPPER_HOOK_FRAME))

    @cached_property
    def bMo(self) -> pin.SE3:
        """The model's world in :data:`BASE_FRAME`, ``oMbase^-1`` (read after :func:`_build` set ``oMbase``)."""
        return self.oMbase.inverse()

    def placement(self, q: np.ndarray) -> pin.SE3:
        """``oMtool`` at ``q`` from Pinocchio."""
        return self.kin.placement(q, self.fid)


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def geometry_of(arm: Manipulator) -> ArmGeometry:
    """The (cached) closed-form constants of ``arm``.

    Raises:
        InvalidParameter: the model's joints are not the manipulator's chain
            (names, order) or its FK does not follow the closed form to
            :data:`STRUCTURE_TOLERANCE` (a calibrated model: :func:`bushing_pin.ik.solve`
            refines the closed form on it).
    """
    entry = _entry(arm)
    if not entry[1].exact:
        raise InvalidParameter(
            f"{arm.source}: the model does not follow the closed form exactly (deviation "
            f"{entry[1].deviation:.3g} m); bushing_pin.ik.solve and solve_batch refine the closed form on it"
        )
    return entry[0]


def _entry(arm: Manipulator) -> tuple[ArmGeometry, _Scratch]:
    entry = _CACHE.get(arm)
    if entry is None:
        entry = _build(arm)
        _CACHE[arm] = entry
    return entry


def scratch_of(arm: Manipulator) -> _Scratch:
    """The IK's own Pinocchio data for ``arm`` (built with :func:`geometry_of`)."""
    return geometry_and_scratch(arm)[1]


#: ``(weak reference to the arm of the last look-up, its cache entry)``: the single-target solve is
#: usually called many times on one arm; this skips the weak dictionary (cleared when that arm dies).
_LAST: tuple = (lambda: None, None)


def _forget(ref: weakref.ref) -> None:
    global _LAST
    if _LAST[0] is ref:
        _LAST = (lambda: None, None)


def geometry_and_scratch(arm: Manipulator) -> tuple[ArmGeometry, _Scratch]:
    """Both cached objects of ``arm`` in one look-up."""
    global _LAST
    last = _LAST  # one read: the pair stays consistent even if another thread replaces it
    if last[0]() is arm:
        return last[1]
    entry = _entry(arm)
    _LAST = (weakref.ref(arm, _forget), entry)
    return entry


def _build(arm: Manipulator) -> tuple[ArmGeometry, _Scratch]:
    if arm.joint_names != JOINT_NAMES:
        raise InvalidParameter(
            f"{arm.source}: the analytic IK needs the joints {list(JOINT_NAMES)} in this order, "
            f"got {list(arm.joint_names)}"
        )
    scratch = _Scratch(arm)
    exact = _exact_geometry(arm)
    if exact is not None:
        err = _deviation(exact, scratch, pin.SE3.Identity())
        if err <= STRUCTURE_TOLERANCE:
            scratch.deviation = err
            return exact, scratch
    if arm.model.existFrame(BASE_FRAME):
        scratch.oMbase = arm.fixed_placement(BASE_FRAME)
    approx = _approximate_geometry(arm, scratch)
    scratch.exact = False
    scratch.deviation = _deviation(approx, scratch, scratch.oMbase)
    if scratch.deviation > SEED_TOLERANCE:
        raise InvalidParameter(
            f"{arm.source}: the model does not follow the closed form p = (t2, t1, H + t3) + Rz(t4)(-a7, -d5, 0) + L b,"
            f" R = Rz(t4) Rx(t5) even approximately (deviation {scratch.deviation:.3g} m or rotation-matrix entries "
            f"in {BASE_FRAME}, allowed {SEED_TOLERANCE} m); use the numeric IK (solve_numeric, "
            "`bushing-pin ik --numeric`)"
        )
    return approx, scratch


def _exact_geometry(arm: Manipulator) -> ArmGeometry | None:
    """The closed-form constants from the joint placements (the nominal layout), or None if unreadable."""
    try:
        dims = arm.dimensions()
    except BushingPinError:
        return None
    return ArmGeometry(
        H=dims.H, d5=dims.d5, a7=dims.a7, k=dims.d6 - dims.d7, lower=arm.lower, upper=arm.upper, names=arm.joint_names
    )


def _approximate_geometry(arm: Manipulator, scratch: _Scratch) -> ArmGeometry:
    """Closed-form constants that reproduce the model's FK at q = 0 in :data:`BASE_FRAME` (seed only).

    ``H`` and ``d5`` from the luffing axis' origin, ``a7`` and ``k`` from the tool's: at q = 0 the closed
    form puts the tool at ``(-a7, k - d5, H)``.
    """
    model, data = scratch.model, scratch.data
    scratch.kin.forward_frames(np.zeros(model.nq))
    bMo = scratch.oMbase.inverse()
    luff = (bMo * data.oMi[model.getJointId(JOINT_NAMES[I_LUFF])]).translation
    turn = (bMo * data.oMi[model.getJointId(JOINT_NAMES[I_TURN])]).translation
    tool = (bMo * data.oMf[scratch.fid]).translation
    d5 = float(turn[1] - luff[1])
    return ArmGeometry(
        H=float(luff[2]),
        d5=d5,
        a7=float(-tool[0]),
        k=float(tool[1] + d5),
        lower=arm.lower,
        upper=arm.upper,
        names=arm.joint_names,
    )


#: The configurations :func:`_deviation` compares at (m, rad): q = 0 and four fixed random ones.
_PROBES: tuple[tuple[float, ...], ...] = tuple(
    tuple(row) for row in np.vstack([np.zeros(7), np.random.default_rng(7).uniform(-1.0, 1.0, (4, 7))]).tolist()
)


def _deviation(geo: ArmGeometry, scratch: _Scratch, oMbase: pin.SE3) -> float:
    """Largest difference between the closed form (in ``oMbase``) and Pinocchio's FK at a few configurations.

    The closed form of :meth:`ArmGeometry.fk` and ``R = Rz(theta4) Rx(theta5)`` in Python floats, one
    configuration of :data:`_PROBES` at a time.
    """
    bMo = oMbase.inverse()
    a7, d5, H, k = geo.a7, geo.d5, geo.H, geo.k
    err = 0.0
    for q in _PROBES:
        oMf = bMo * scratch.placement(np.array(q))
        t, Rf = oMf.translation.tolist(), oMf.rotation.tolist()
        c4, s4, c5, s5 = math.cos(q[3]), math.sin(q[3]), math.cos(q[4]), math.sin(q[4])
        L = k + q[I_BOOM] - q[I_HOOK]
        b = (-s4 * c5, c4 * c5, s5)
        p = (
            q[I_HOR] - a7 * c4 + d5 * s4 + L * b[0],
            q[I_LONG] - a7 * s4 - d5 * c4 + L * b[1],
            q[I_LIFT] + H + L * b[2],
        )
        R = ((c4, -s4 * c5, s4 * s5), (s4, c4 * c5, -c4 * s5), (0.0, s5, c5))
        for i in range(3):
            err = max(err, abs(t[i] - p[i]), *(abs(Rf[i][j] - R[i][j]) for j in range(3)))
    return err
