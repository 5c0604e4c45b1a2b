"""Time parameterisation: trapezoidal profiles in joint space and along Cartesian lines.

A *path* is a sequence of configurations ``Q`` (M, nq) with a monotonic path
parameter ``sigma`` (M,): for a joint move ``sigma`` in [0, 1] and ``Q`` is the
straight joint-space segment; for a Cartesian line ``sigma`` is the hook's arc
length (m) and ``Q`` is obtained by resolved-rate motion with the tool
Jacobian (closed-loop: every sample is corrected back onto the line).

:func:`time_parameterize` puts a trapezoidal speed profile on ``sigma`` whose
cruise speed is the largest that keeps every joint within its velocity limit at
every sample (``|dq_i/dsigma| * sigma_dot <= v_i``) and, for lines, the hook at
or below the hook speed limit (m/s); the ramps use ``t_ramp`` (s). Along a line
the hook speed is therefore constant at cruise: the Jacobian holds the
Cartesian speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from bushing_pin.errors import ConvergenceError, InvalidParameter, Unreachable
from bushing_pin.model import TOOL_FRAME, Manipulator


@dataclass(frozen=True)
class Segment:
    """One time-parameterised motion of a workflow state.

    Attributes:
        state: workflow state it belongs to (``"stretching"``, ...).
        label: what the motion does (``"extract"``, ...).
        kind: ``"joint"`` (straight in joint space), ``"line"`` (hook on a Cartesian line) or ``"hold"``.
        t: ``(N,)`` times from the start of the segment (s).
        q: ``(N, nq)`` configurations (m, rad).
        bushing: where the bushing is during the segment: ``"installed"``, ``"carried"`` (on the hooks)
            or ``"trolley"``.
        hook_speed: hook speed limit used for the segment (m/s), ``None`` for joint moves.
    """

    state: str
    label: str
    kind: str
    t: np.ndarray
    q: np.ndarray
    bushing: str = "installed"
    hook_speed: float | None = None

    @property
    def duration(self) -> float:
        """Length of the segment (s)."""
        return float(self.t[-1]) if len(self.t) else 0.0

    def to_dict(self) -> dict:
        """JSON summary (no samples): state, label, kind, duration (s), start/end q."""
        return {
            "state": self.state,
            "label": self.label,
            "kind": self.kind,
            "duration_s": self.duration,
            "samples": len(self.t),
            "bushing": self.bushing,
            "hook_speed_m_s": self.hook_speed,
            "q_start": self.q[0].tolist(),
            "q_end": self.q[-1].tolist(),
        }


def trapezoid(length: float, v_max: float, a_max: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Trapezoidal (or triangular) profile covering ``length`` with speed <= ``v_max`` and accel <= ``a_max``.

    Returns:
        ``(t, s)``: sample times (s) with spacing <= ``dt`` ending exactly at the
        final time, and the covered distance ``s(t)`` in [0, length].
    """
    if length < 0 or v_max <= 0 or a_max <= 0 or dt <= 0:
        raise InvalidParameter(
            f"trapezoid needs length >= 0 and positive v_max, a_max, dt; got {length}, {v_max}, {a_max}, {dt}"
        )
    if length == 0:
        return np.zeros(1), np.zeros(1)
    t_acc = v_max / a_max
    if a_max * t_acc**2 >= length:  # triangular
        t_acc = np.sqrt(length / a_max)
        v_peak, t_cruise = a_max * t_acc, 0.0
    else:
        v_peak = v_max
        t_cruise = (length - a_max * t_acc**2) / v_max
    total = 2 * t_acc + t_cruise
    n = max(2, int(np.ceil(total / dt)) + 1)
    t = np.linspace(0.0, total, n)
    s = np.where(
        t < t_acc,
        0.5 * a_max * t**2,
        np.where(
            t < t_acc + t_cruise,
            0.5 * a_max * t_acc**2 + v_peak * (t - t_acc),
            length - 0.5 * a_max * np.clip(total - t, 0, None) ** 2,
        ),
    )
    return t, np.clip(s, 0.0, length)


def time_parameterize(
    Q: np.ndarray,
    sigma: np.ndarray,
    velocity_limit: np.ndarray,
    *,
    sigma_speed: float | None = None,
    t_ramp: float = 1.0,
    dt: float = 0.1,
) -> tuple[np.ndarray, np.ndarray]:
    """Trapezoidal timing of a sampled path.

    Args:
        Q: ``(M, nq)`` path samples (m, rad).
        sigma: ``(M,)`` strictly increasing path parameter.
        velocity_limit: ``(nq,)`` joint speed limits (m/s, rad/s).
        sigma_speed: extra limit on ``d sigma / dt`` (e.g. the hook speed, m/s).
        t_ramp: acceleration (and deceleration) time at full cruise speed (s).
        dt: largest output sample spacing (s).

    Returns:
        ``(t (N,), q (N, nq))``.
    """
    Q = np.asarray(Q, dtype=float)
    sigma = np.asarray(sigma, dtype=float)
    if Q.ndim != 2 or sigma.shape != (len(Q),) or len(Q) < 2:
        raise InvalidParameter(f"path needs Q (M, nq) and sigma (M,) with M >= 2; got {Q.shape}, {sigma.shape}")
    ds = np.diff(sigma)
    if np.any(ds <= 0):
        raise InvalidParameter("path parameter sigma must be strictly increasing")
    slope = np.abs(np.diff(Q, axis=0)) / ds[:, None]  # |dq/dsigma| per interval
    with np.errstate(divide="ignore"):
        ratio = np.where(slope > 0, np.asarray(velocity_limit)[None, :] / slope, np.inf)
    v = float(np.min(ratio))
    if sigma_speed is not None:
        v = min(v, float(sigma_speed))
    if not np.isfinite(v):  # the path does not move
        return np.array([0.0]), Q[:1].copy()
    length = float(sigma[-1] - sigma[0])
    t, s = trapezoid(length, v, v / t_ramp, dt)
    q = np.stack([np.interp(s + sigma[0], sigma, Q[:, j]) for j in range(Q.shape[1])], axis=1)
    return t, q


def joint_move(
    arm: Manipulator,
    q_from: np.ndarray,
    q_to: np.ndarray,
    *,
    t_ramp: float = 1.0,
    dt: float = 0.1,
    speed_scale: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Straight joint-space move, synchronised so the slowest joint runs at its limit.

    Args:
        arm: the manipulator (its velocity limits).
        q_from: ``(nq,)`` start configuration (m, rad).
        q_to: ``(nq,)`` end configuration (m, rad).
        t_ramp: acceleration and deceleration time of the trapezoidal profile (s).
        dt: sample period (s).
        speed_scale: fraction (0, 1] of each joint's velocity limit to use.

    Returns:
        ``(t (N,), q (N, nq))``.
    """
    if not 0 < speed_scale <= 1:
        raise InvalidParameter(f"speed_scale = {speed_scale} must be in (0, 1]")
    qa = arm.check_configuration(q_from, within_limits=True)
    qb = arm.check_configuration(q_to, within_limits=True)
    return time_parameterize(
        np.stack([qa, qb]), np.array([0.0, 1.0]), arm.velocity_limit * speed_scale, t_ramp=t_ramp, dt=dt
    )


def line_path(
    arm: Manipulator,
    q0: np.ndarray,
    direction: np.ndarray,
    distance: float,
    *,
    frame: str = TOOL_FRAME,
    locked: tuple[str, ...] = ("hook_telescope",),
    weights: dict[str, float] | None = None,
    step: float = 0.005,
    deflection=None,
) -> tuple[np.ndarray, np.ndarray]:
    """Configurations that move ``frame`` along a straight line with fixed orientation.

    Resolved-rate with a weighted, damped pseudo-inverse of the frame Jacobian
    (``local_world_aligned``), locked joints removed; each sample is iterated to
    the line (position error < 1e-7 m, orientation < 1e-7 rad).

    Args:
        arm: the manipulator.
        q0: start configuration (m, rad); the line starts at ``frame``'s origin there.
        direction: ``(3,)`` line direction in the base frame (normalised here).
        distance: travel (m, >= 0).
        frame: the frame that runs on the line (default the hook).
        locked: joints that keep their value (the hook spacing by default).
        weights: per-joint motion weights (default: 1 for the boom and turntable/luffing,
            1e-4 for the three heavy sliding axes). Each step first tries the joints of weight >= 1e-3
            alone (along the boom: the boom translation only) and adds the heavy ones only if needed.
        step: path sample spacing (m).
        deflection (Callable | None): optional callable ``q -> (3,)`` predicted static deflection of the
            loaded hook (m, base frame); the commanded nominal position is the line
            point minus it, so the loaded hook runs on the line (load compensation).

    Returns:
        ``(Q (M, nq), sigma (M,))`` with ``sigma`` the travelled distance (m).

    Raises:
        Unreachable: a sample would leave the joint limits.
        ConvergenceError: a sample does not converge onto the line.
    """
    u = np.asarray(direction, dtype=float)
    if u.shape != (3,) or not np.isfinite(u).all() or np.linalg.norm(u) < 1e-12:
        raise InvalidParameter(f"line direction must be a non-zero (3,) vector, got {direction!r}")
    u = u / np.linalg.norm(u)
    if not np.isfinite(distance) or distance < 0:
        raise InvalidParameter(f"line distance = {distance} must be >= 0 (m)")
    q = arm.check_configuration(q0, within_limits=True).copy()
    w = {"longitudinal_slide": 1e-4, "horizontal_slide": 1e-4, "vertical_lift": 1e-4}
    w.update(weights or {})
    wvec = np.array([0.0 if n in locked else w.get(n, 1.0) for n in arm.joint_names])
    w_light = np.where(wvec < 1e-3, 0.0, wvec)
    fid = arm.frame_id(frame)
    kin = arm.kinematics()  # a private workspace: arm.data is not written
    d = kin.data
    kin.forward_frames(q)
    p0 = d.oMf[fid].translation.copy()
    if deflection is not None:  # the loaded hook is where the nominal FK plus the deflection puts it
        deflection = _last_call(deflection)  # a sample's last iterate is the next one's first: evaluated once
        p0 = p0 + np.asarray(deflection(q), dtype=float)
    R0 = d.oMf[fid].rotation.copy()
    n = max(2, int(np.ceil(distance / step)) + 1)
    sigma = np.linspace(0.0, distance, n)
    out = np.empty((n, arm.nq))
    lo, hi = arm.lower, arm.upper
    for k, s in enumerate(sigma):
        for _ in range(30):
            kin.forward_frames(q)
            target = p0 + s * u
            if deflection is not None:
                target = target - np.asarray(deflection(q), dtype=float)
            err = np.concatenate([target - d.oMf[fid].translation, pin.log3(R0 @ d.oMf[fid].rotation.T)])
            if np.linalg.norm(err[:3]) < 1e-7 and np.linalg.norm(err[3:]) < 1e-7:
                break
            J = kin.frame_jacobian(q, fid)
            for wk in (w_light, wvec):  # the light joints alone if they can, else the heavy slides too
                JW = J * wk[None, :]
                dq = wk * (J.T @ np.linalg.solve(JW @ J.T + 1e-14 * np.eye(6), err))
                if np.linalg.norm(J @ dq - err) <= 1e-9 + 1e-6 * np.linalg.norm(err):
                    break
            q = q + dq
        else:
            raise ConvergenceError(
                f"line sample at {s:.4f} m of {distance:.4f} m did not converge (residual {np.linalg.norm(err):.2e})"
            )
        bad = np.flatnonzero((q < lo - 1e-9) | (q > hi + 1e-9))
        if bad.size:
            j = int(bad[0])
            raise Unreachable(
                f"straight line of {distance:.3f} m leaves the limits of {arm.joint_names[j]} "
                f"at {s:.3f} m: {q[j]:.4f} not in [{lo[j]:.4f}, {hi[j]:.4f}]"
            )
        out[k] = q
    return out, sigma


def _last_call(fn):
    """``fn`` remembering its last argument and value (``q -> (3,)``): the same ``q`` is not evaluated twice."""
    last: list = [None, None]

    def cached(q: np.ndarray) -> np.ndarray:
        key = np.asarray(q, dtype=float).tobytes()
        if key != last[0]:
            last[0], last[1] = key, np.asarray(fn(q), dtype=float)
        return last[1]

    return cached


def line_move(
    arm: Manipulator,
    q0: np.ndarray,
    direction: np.ndarray,
    distance: float,
    *,
    hook_speed: float,
    t_ramp: float = 1.0,
    dt: float = 0.1,
    **kw,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`line_path` timed with the hook speed limit (m/s) and the joint limits.

    Returns:
        ``(t (N,), q (N, nq))``.
    """
    if not hook_speed > 0:
        raise InvalidParameter(f"hook_speed = {hook_speed} must be > 0 (m/s)")
    Q, sigma = line_path(arm, q0, direction, distance, **kw)
    if distance == 0:
        return np.array([0.0]), Q[:1]
    return time_parameterize(Q, sigma, arm.velocity_limit, sigma_speed=hook_speed, t_ramp=t_ramp, dt=dt)
