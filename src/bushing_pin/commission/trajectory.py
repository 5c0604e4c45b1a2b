"""The machine's trajectory: the checked plan as joint samples, as CSV and as a ROS 2 ``JointTrajectory`` in MCAP.

* ``trajectory.csv``: ``#`` comment lines (what it is, the sample rate), a header ``time_s,<joint>,...``, then one
  row per sample: the time from the start (s) and every joint in the model's order (m for a prismatic joint,
  rad for a revolute one). The plan is resampled at a stated rate (default :data:`DEFAULT_RATE`) and every
  keyframe of the five states (the hook-up among them) is a row of its own, at its time in the plan.
* ``trajectory.mcap``: the same samples as one ``trajectory_msgs/msg/JointTrajectory`` message (CDR, ROS 2
  profile; ``time_from_start`` per point, positions only) on the topic :data:`TOPIC`: what ``ros2 bag`` and
  Foxglove read.

The samples are the plan's piecewise-linear timeline (:meth:`~bushing_pin.workflow.plan.ReplacementPlan.timeline`)
at those times, so no sample is outside the joint limits and no step between two samples is faster than the
plan's own speeds (checked: :func:`check_limits`).
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from bushing_pin.errors import InvalidParameter
from bushing_pin.model import Manipulator
from bushing_pin.workflow.plan import ReplacementPlan

#: Default sample rate of the written trajectory (Hz).
DEFAULT_RATE = 10.0
#: Topic of the MCAP's message.
TOPIC = "/bushing_pin/joint_trajectory"
#: ROS 2 message definition of ``trajectory_msgs/msg/JointTrajectory`` with its dependencies (concatenated form).
JOINT_TRAJECTORY_MSGDEF = """std_msgs/Header header
string[] joint_names
JointTrajectoryPoint[] points
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: trajectory_msgs/JointTrajectoryPoint
float64[] positions
float64[] velocities
float64[] accelerations
float64[] effort
builtin_interfaces/Duration time_from_start
================================================================================
MSG: builtin_interfaces/Duration
int32 sec
uint32 nanosec
"""


@dataclass(frozen=True)
class JointTrajectory:
    """Joint samples of the plan (SI).

    Attributes:
        t: ``(N,)`` time from the start (s), increasing.
        q: ``(N, nq)`` configurations (m, rad).
        joint_names: the names of ``q``'s columns.
        rate: the sample rate (Hz); keyframes add rows between the regular samples.
        keyframes: ``{name: row}`` of every keyframe.
        frame: the frame the plan is in (the ROS message's ``header.frame_id``).
    """

    t: np.ndarray
    q: np.ndarray
    joint_names: tuple[str, ...]
    rate: float
    keyframes: dict[str, int]
    frame: str = "measurement_frame"

    def to_dict(self) -> dict[str, object]:
        """JSON summary (no samples)."""
        return {
            "samples": len(self.t),
            "duration_s": float(self.t[-1]),
            "rate_hz": self.rate,
            "joint_names": list(self.joint_names),
            "keyframe_rows": dict(self.keyframes),
            "keyframe_times_s": {k: float(self.t[i]) for k, i in self.keyframes.items()},
            "topic": TOPIC,
        }


def sample_plan(plan: ReplacementPlan, rate: float = DEFAULT_RATE, frame: str = "measurement_frame") -> JointTrajectory:
    """The plan at ``rate`` Hz plus one row per keyframe (its plan sample, exactly).

    Raises:
        InvalidParameter: a rate outside (0, 1000] Hz.
    """
    if not (np.isfinite(rate) and 0.0 < rate <= 1000.0):
        raise InvalidParameter(f"trajectory rate = {rate!r} Hz must be in (0, 1000]")
    t_all, q_all, _, _ = plan.timeline()
    # the timeline repeats the time where two segments meet: keep the later sample of each time
    rev_t = t_all[::-1]
    _, first = np.unique(rev_t, return_index=True)
    keep = len(t_all) - 1 - first
    t_u, q_u = t_all[keep], q_all[keep]
    grid = np.arange(0.0, t_u[-1] + 1e-12, 1.0 / rate)
    key_times = {}
    for name, q in plan.keyframes.to_dict().items():
        i = int(np.argmin(np.max(np.abs(q_all - np.asarray(q)), axis=1)))
        key_times[name] = float(t_all[i])
    times = np.unique(np.concatenate([grid, list(key_times.values()), [t_u[-1]]]))
    q = np.stack([np.interp(times, t_u, q_u[:, j]) for j in range(q_u.shape[1])], axis=1)
    for name, tk in key_times.items():  # the keyframe itself, not an interpolation next to it
        q[int(np.searchsorted(times, tk))] = np.asarray(plan.keyframes.to_dict()[name])
    rows = {name: int(np.searchsorted(times, tk)) for name, tk in key_times.items()}
    return JointTrajectory(times, q, tuple(plan.joint_names), float(rate), rows, frame)


def check_limits(traj: JointTrajectory, arm: Manipulator, tol: float = 1e-9) -> dict[str, float]:
    """The largest position-limit excess (m or rad) and speed over the limit (ratio) of the samples.

    Raises:
        InvalidParameter: a sample outside a joint's limits or a step faster than its velocity limit.
    """
    low, high, vmax = np.asarray(arm.lower), np.asarray(arm.upper), np.asarray(arm.velocity_limit)
    below, above = low - traj.q, traj.q - high
    worst = float(max(below.max(), above.max()))
    if worst > tol:
        row, j = np.unravel_index(int(np.argmax(np.maximum(below, above))), traj.q.shape)
        raise InvalidParameter(
            f"trajectory sample {row} (t = {traj.t[row]:.3f} s): {traj.joint_names[j]} = {traj.q[row, j]:.6g} "
            f"outside its limits [{low[j]:.6g}, {high[j]:.6g}]"
        )
    ratio = 0.0
    if len(traj.t) > 1:
        speed = np.abs(np.diff(traj.q, axis=0)) / np.diff(traj.t)[:, None]
        ratio = float(np.max(speed / vmax))
        if ratio > 1.0 + 1e-6:
            row, j = np.unravel_index(int(np.argmax(speed / vmax)), speed.shape)
            raise InvalidParameter(
                f"trajectory step {row} (t = {traj.t[row]:.3f} s): {traj.joint_names[j]} at "
                f"{speed[row, j]:.6g} per s, over its velocity limit {vmax[j]:.6g}"
            )
    return {"max_position_excess": max(worst, 0.0), "max_speed_ratio": ratio}


def to_csv(traj: JointTrajectory, kinds: tuple[str, ...]) -> str:
    """``trajectory.csv`` (module docstring)."""
    units = ", ".join(f"{n} {'rad' if k == 'revolute' else 'm'}" for n, k in zip(traj.joint_names, kinds))
    keys = ", ".join(f"{k} at {traj.t[i]:.3f} s" for k, i in traj.keyframes.items())
    lines = [
        "# bushing-pin commission: the checked plan as joint samples",
        f"# sample rate {traj.rate:g} Hz, plus one row per keyframe; {len(traj.t)} rows, {traj.t[-1]:.3f} s",
        f"# time_s in s; joints: {units}",
        f"# keyframes: {keys}",
        ",".join(["time_s", *traj.joint_names]),
    ]
    for t, q in zip(traj.t, traj.q):
        lines.append(",".join([f"{t:.6f}", *(f"{v:.9f}" for v in q)]))
    return "\n".join(lines) + "\n"


def to_mcap(traj: JointTrajectory) -> bytes:
    """``trajectory.mcap``: one ROS 2 ``JointTrajectory`` message (log time 0: the file is reproducible)."""
    from mcap_ros2.writer import Writer

    buf = io.BytesIO()
    writer = Writer(buf)
    schema = writer.register_msgdef("trajectory_msgs/msg/JointTrajectory", JOINT_TRAJECTORY_MSGDEF)
    points = []
    for t, q in zip(traj.t, traj.q):
        ns = round(float(t) * 1e9)
        points.append(
            {
                "positions": [float(v) for v in q],
                "velocities": [],
                "accelerations": [],
                "effort": [],
                "time_from_start": {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000},
            }
        )
    message = {
        "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": traj.frame},
        "joint_names": list(traj.joint_names),
        "points": points,
    }
    writer.write_message(TOPIC, schema, message, log_time=0, publish_time=0)
    writer.finish()
    return buf.getvalue()
