"""Tracker sessions of a campaign: one base frame per session (and, where asked, one marker offset), the joints shared.

A laser tracker moved between two measuring sessions (another station in the hall, or the same one
after a restart) measures in another frame: the robot's root in that session's frame W_s is another
base placement ``B_s``. A campaign CSV names the session of every row in a ``session`` column (an
integer or a text label); each session gets its own base frame, every other parameter (joint
placements, offsets, marker points or frames) is shared. With ``markers=True``
(``--session-frames base+markers``) every session also gets its own marker points (position data) or
marker frames (pose data): the probe's mounting moved between sessions; the joint parameters stay
shared and the calibrated URDF carries the first session's markers.

The fit (:func:`register_sessions`, then :func:`refine_sessions` on the chosen model) is joint least
squares over the shared parameters and the bases of sessions 2..S (session 1's base is the layout's
``base`` group, so the calibrated URDF is in the first session's frame). Every other part of
:func:`~bushing_pin.commission.calibration.fit_campaign` (gross-error screen, model selection, checks,
before/after) runs on the campaign *re-expressed in the first session's frame* with the estimated
relative frames ``T_s = B_1 B_s^-1`` (:func:`to_first_frame`): a rigid change of frame keeps every
residual's norm, so those checks see exactly the joint fit's residuals. Per-session markers are moved
onto the first session's by the model's own prediction (:func:`in_first_frame`): a point ``y`` of session
``s`` becomes ``T_s y + p_1(q) - p_s(q)`` and a frame ``R`` becomes ``T_s R R_s(q)^T R_1(q)`` (``p_s, R_s``:
the marker with session ``s``'s offset, in the first frame), which keeps every residual's norm too.

Everything in SI units (m, rad); frames are 4x4 homogeneous matrices (root in W_s).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin
from scipy.optimize import least_squares

from bushing_pin.calibration.identification.campaign import Campaign
from bushing_pin.calibration.identification.chain import Chain, se3_exp
from bushing_pin.calibration.identification.identify import identify
from bushing_pin.calibration.identification.params import ParameterLayout
from bushing_pin.calibration.identification.residuals import (
    Noise,
    marker_rows,
    matrix_to_quat,
    quat_to_matrix,
    residuals,
    rows_per_measurement,
)
from bushing_pin.calibration.identification.result import CalibrationResult, Convergence, FitOptions
from bushing_pin.errors import BushingPinError, DegenerateInput, InvalidParameter

SESSION_COLUMN = "session"  #: the campaign CSV column naming every row's tracker session
MIN_SESSION_CONFIGURATIONS = 3  #: a session's frame needs at least this many configurations (rigid registration)


@dataclass(frozen=True)
class Sessions:
    """The tracker session of every observation of a campaign.

    Attributes:
        labels: the session labels, in order of first appearance (the first is the URDF's frame).
        index: ``(K,)`` index into ``labels`` of every observation.
    """

    labels: tuple[str, ...]
    index: np.ndarray

    @classmethod
    def from_labels(cls, per_observation: tuple[str, ...] | list[str]) -> Sessions:
        """Sessions of observations labelled one by one (labels in order of first appearance)."""
        labels = tuple(dict.fromkeys(per_observation))
        lookup = {name: k for k, name in enumerate(labels)}
        return cls(labels, np.array([lookup[s] for s in per_observation], dtype=int))

    @property
    def n(self) -> int:
        """Number of sessions S."""
        return len(self.labels)

    def rows(self, s: int) -> np.ndarray:
        """Observations of session ``s``."""
        return np.flatnonzero(self.index == s)

    def subset(self, rows: np.ndarray) -> Sessions:
        """The sessions of some observations (as :meth:`Campaign.subset`; labels kept)."""
        return Sessions(self.labels, self.index[np.asarray(rows, dtype=int)])


def check_sessions(campaign: Campaign, sessions: Sessions) -> None:
    """Refuse sessions a campaign cannot have: distances, a wrong length, a session of too few configurations.

    Raises:
        InvalidParameter: the reason, naming the session.
    """
    if campaign.measurement == "distance":
        raise InvalidParameter(
            "a session column in a distance campaign: distances do not depend on the tracker's frame, drop it"
        )
    if sessions.index.shape != (campaign.n_measurements,):
        raise InvalidParameter(f"{sessions.index.shape[0]} session labels for {campaign.n_measurements} observations")
    assert campaign.config is not None
    for s, label in enumerate(sessions.labels):
        n = np.unique(campaign.config[sessions.rows(s)]).size
        if n < MIN_SESSION_CONFIGURATIONS:
            raise InvalidParameter(
                f"session {label!r} has {n} configuration(s); its frame needs at least {MIN_SESSION_CONFIGURATIONS}"
            )


@dataclass(frozen=True)
class SessionFrames:
    """The base frame of every session.

    Attributes:
        labels: session labels.
        bases: ``(S, 4, 4)`` the robot's root in each session's measurement frame W_s.
        tools: ``(S, T)`` every session's marker parameters (the layout's ``tool`` group: 3 per marker for
            points, m; 6 for frames, m and rad), or ``None``: the markers are shared by all sessions.
        tool_se: ``(S, T)`` standard errors of ``tools[s] - tools[0]`` (zeros for the first), or ``None``.
    """

    labels: tuple[str, ...]
    bases: np.ndarray
    tools: np.ndarray | None = None
    tool_se: np.ndarray | None = None

    def relative(self, s: int) -> np.ndarray:
        """``T_s = B_1 B_s^-1`` (4x4): a point of session ``s``'s frame expressed in the first session's frame."""
        return self.bases[0] @ np.linalg.inv(self.bases[s])

    def to_dict(self) -> dict[str, dict[str, object]]:
        """JSON-ready: every session's base (translation m, rotation vector rad) and its move from the first."""
        out: dict[str, dict[str, object]] = {}
        for s, label in enumerate(self.labels):
            B, T = self.bases[s], self.relative(s)
            w = np.array(pin.log3(T[:3, :3]))
            out[label] = {
                "base_translation_m": B[:3, 3].tolist(),
                "base_rotation_vector_rad": np.array(pin.log3(B[:3, :3])).tolist(),
                "move_from_first_m": float(np.linalg.norm(T[:3, 3])),
                "move_from_first_rad": float(np.linalg.norm(w)),
            }
        return out


def to_first_frame(campaign: Campaign, sessions: Sessions, frames: SessionFrames) -> Campaign:
    """The campaign with every session's points (and frames) expressed in the first session's frame."""
    assert campaign.points is not None
    points = campaign.points.copy()
    quats = None if campaign.quats is None else campaign.quats.copy()
    for s in range(1, sessions.n):
        rows, T = sessions.rows(s), frames.relative(s)
        points[rows] = points[rows] @ T[:3, :3].T + T[:3, 3]
        if quats is not None:
            quats[rows] = matrix_to_quat(T[:3, :3] @ quat_to_matrix(quats[rows]))
    return replace(campaign, points=points, quats=quats)


def session_x(layout: ParameterLayout, x: np.ndarray, chain: Chain, frames: SessionFrames, s: int) -> np.ndarray:
    """The full parameter vector (SI) of session ``s``: ``x`` with its base and (per-session markers) its markers.

    Args:
        layout: the layout of ``x``.
        x: the first session's parameters (the calibration).
        chain: the nominal chain.
        frames: every session's frames.
        s: the session.
    """
    out = x.copy()
    out[layout.base_slice] = base_vector(chain, frames.bases[s])
    if frames.tools is not None:
        out[layout.tool_slice] = x[layout.tool_slice] + frames.tools[s] - frames.tools[0]
    return out


def in_first_frame(
    chain: Chain, layout: ParameterLayout, x: np.ndarray, campaign: Campaign, sessions: Sessions, frames: SessionFrames
) -> Campaign:
    """The campaign in the first session's frame and, with per-session markers, on the first session's markers.

    Args:
        chain: the nominal chain.
        layout: the layout of ``x`` (the campaign's measurement type).
        x: the first session's parameters (SI) the marker correction is predicted with.
        campaign: the measurements, each session in its own frame (as read).
        sessions: the session of every observation.
        frames: every session's base and (optionally) marker parameters.

    Returns:
        The campaign whose residuals at ``x`` are those of every session at its own frames (module docstring).
    """
    first = to_first_frame(campaign, sessions, frames)
    if frames.tools is None or sessions.n == 1:
        return first
    assert first.points is not None and first.config is not None
    points = first.points.copy()
    quats = None if first.quats is None else first.quats.copy()
    mk = marker_rows(chain, first)
    one = chain.predict(x, first.Q, layout, jacobian=False)
    x1 = x.copy()
    for s in range(1, sessions.n):
        rows = sessions.rows(s)
        x1[layout.tool_slice] = x[layout.tool_slice] + frames.tools[s] - frames.tools[0]
        own = chain.predict(x1, first.Q, layout, jacobian=False)
        c, m = first.config[rows], mk[rows]
        points[rows] += one.p[c, m] - own.p[c, m]
        if quats is not None:
            R = quat_to_matrix(quats[rows]) @ np.swapaxes(own.R[c, m], 1, 2) @ one.R[c, m]
            quats[rows] = matrix_to_quat(R)
    return replace(first, points=points, quats=quats)


def base_vector(chain: Chain, B: np.ndarray) -> np.ndarray:
    """The 6 base parameters (m, rad) of a root placement ``B`` (4x4): ``B = B0 exp6(d)``."""
    return np.array(pin.log6(pin.SE3(np.linalg.inv(chain.base_nominal) @ B)).vector)


def _frames_only(chain: Chain, part: Campaign, noise: Noise, label: str) -> np.ndarray:
    """Session ``label``'s parameters (SI) with the nominal joints: its base and its own marker points fitted."""
    options = FitOptions(groups=("base", "tool"), raise_on_failure=False, refit_inliers=False)
    try:
        fit = identify(chain, part, noise, options)
    except BushingPinError as exc:
        raise DegenerateInput(f"session {label!r}: its frame cannot be registered: {exc}") from exc
    return fit.x


def register_sessions(
    chain: Chain, campaign: Campaign, sessions: Sessions, noise: Noise, markers: bool = False
) -> tuple[Campaign, SessionFrames]:
    """A first estimate of every session's frame, and the campaign in the first session's frame.

    Each session's frame is fitted alone with the nominal joints (frames and marker points), the joint
    errors are then fitted to all sessions at once (full model, the frames held), and the frames
    refined jointly with them (:func:`refine_sessions`): the start of the fit of the chosen model.

    Args:
        chain: the nominal chain.
        campaign: the measurements, each session in its own frame (as read).
        sessions: the session of every observation.
        noise: the measurement noise.
        markers: every session also gets its own marker parameters (``--session-frames base+markers``).

    Returns:
        The campaign in the first session's frame (:func:`in_first_frame`) and every session's frames.
    """
    check_sessions(campaign, sessions)
    layout = chain.layout(campaign.measurement)
    parts = [campaign.subset(sessions.rows(s)) for s in range(sessions.n)]
    xs = np.array([_frames_only(chain, p, noise, label) for p, label in zip(parts, sessions.labels)])
    bases = np.array([chain.base_nominal @ se3_exp(x[layout.base_slice]) for x in xs])
    frames = SessionFrames(sessions.labels, bases, xs[:, layout.tool_slice] if markers else None)
    first = in_first_frame(chain, layout, xs[0], campaign, sessions, frames)  # nominal joints, session 1's frames
    full = identify(chain, first, noise, FitOptions(raise_on_failure=False, refit_inliers=False, allow_unexcited=True))
    refined, frames = refine_sessions(chain, campaign, sessions, full, frames)
    return in_first_frame(chain, layout, refined.x, campaign, sessions, frames), frames


def _fitted(result: CalibrationResult, n: int, loss: str) -> np.ndarray:
    """Observations the solve minimised over (a robust fit refits its inliers, as ``identify`` does)."""
    keep = np.ones(n, dtype=bool)
    if loss != "linear" and 0 < len(result.outliers) <= n // 2:
        keep[np.array(result.outliers, dtype=int)] = False
    return keep


def refine_sessions(
    chain: Chain,
    campaign: Campaign,
    sessions: Sessions,
    result: CalibrationResult,
    frames: SessionFrames,
    loss: str = "linear",
) -> tuple[CalibrationResult, SessionFrames]:
    """Joint least squares of ``result``'s estimated parameters and the frames of sessions 2..S.

    Args:
        chain: the nominal chain.
        campaign: the measurements, each session in its own frame (as read).
        sessions: the session of every observation.
        result: a fit of the campaign in the first session's frame (its estimated set and start).
        frames: the start of every session's base (and, when ``frames.tools`` is given, of its markers:
            each session then gets its own marker parameters, the offsets from the first's are estimated).
        loss: the loss ``result`` was fitted with (a robust fit's flagged outliers are left out).

    Returns:
        The result with the shared parameters and the first session's frames re-estimated, its covariance
        (the other sessions' frames marginalised), variance factor and RMS; and every session's frames
        (with the standard errors of the marker offsets from the first session's).

    Raises:
        DegenerateInput: these data do not determine every session's marker offsets.
    """
    t0 = time.perf_counter()
    layout, noise = result.layout, result.noise
    est = result.base_indices
    per = np.arange(layout.base_slice.start, layout.base_slice.stop)
    tool = np.arange(layout.tool_slice.start, layout.tool_slice.stop)
    own_markers = frames.tools is not None
    if own_markers:
        per = np.concatenate([per, tool])
    # the first session's frame components that the base set keeps (the others are absorbed by joint
    # parameters, an exact symmetry); every other session's frames are its own: a full rigid motion (6) each,
    # and its full marker parameters (their offsets from the first session's are determined by the shared joints)
    in_per = np.isin(est, per)
    ne, npp, S = est.size, per.size, sessions.n
    keep = _fitted(result, campaign.n_measurements, loss)
    parts = [campaign.subset(np.flatnonzero(keep & (sessions.index == s))) for s in range(S)]
    starts = [session_x(layout, result.x, chain, frames, s)[per] for s in range(S)]

    def x_of(theta: np.ndarray, s: int) -> np.ndarray:
        x = result.x.copy()
        x[est] = theta[:ne]
        if s > 0:
            x[per] = theta[ne + (s - 1) * npp : ne + s * npp]
        return x

    def fun(theta: np.ndarray) -> np.ndarray:
        return np.concatenate(
            [residuals(chain, layout, x_of(theta, s), p, noise, jacobian=False)[0] for s, p in enumerate(parts)]
        )

    def jac(theta: np.ndarray) -> np.ndarray:
        blocks = []
        for s, p in enumerate(parts):
            J = residuals(chain, layout, x_of(theta, s), p, noise)[1]
            out = np.zeros((J.shape[0], ne + (S - 1) * npp))
            out[:, :ne] = J[:, est]
            if s > 0:
                out[:, np.flatnonzero(in_per)] = 0.0
                out[:, ne + (s - 1) * npp : ne + s * npp] = J[:, per]
            blocks.append(out)
        return np.vstack(blocks)

    theta0 = np.concatenate([result.x[est], *(starts[s] for s in range(1, S))])
    res = least_squares(fun, theta0, jac=jac, method="lm", x_scale="jac", ftol=1e-12, xtol=1e-12, gtol=1e-12)
    J, r = jac(res.x), res.fun
    rows = rows_per_measurement(campaign.measurement)
    inlier = np.repeat(np.abs(r).reshape(-1, rows).max(axis=1) <= 5.0, rows)
    info = J[inlier].T @ J[inlier]
    full_cov = np.linalg.pinv(info)
    if own_markers and np.linalg.matrix_rank(info, tol=1e-10 * max(float(np.abs(info).max()), 1e-300)) < res.x.size:
        raise DegenerateInput(
            "these data do not determine every session's marker offset (--session-frames base+markers): "
            "measure more configurations per session, or fit the base frames only"
        )
    cov = full_cov[:ne, :ne]
    dof = max(int(inlier.sum()) - res.x.size, 1)
    pos = r.reshape(-1, rows)[:, :3] * noise.sigma
    c = result.convergence
    conv = Convergence(
        success=bool(c.success and res.status > 0),
        status=int(res.status),
        message=f"{c.message}; sessions refined jointly: {res.message}",
        nfev=c.nfev + int(res.nfev),
        njev=c.njev + int(res.njev or 0),
        cost_initial=c.cost_initial,
        cost_final=float(0.5 * r @ r),
        optimality=float(res.optimality),
        seconds=c.seconds + time.perf_counter() - t0,
    )
    refined = replace(
        result,
        x=x_of(res.x, 0),
        std_errors=np.sqrt(np.diag(cov)),
        covariance=cov,
        variance_factor=float(r[inlier] @ r[inlier] / dof),
        rms_after=float(np.sqrt(np.mean(np.sum(pos**2, axis=1)))),
        convergence=conv,
    )
    xs = [x_of(res.x, s) for s in range(S)]
    bases = np.array([chain.base_nominal @ se3_exp(x[layout.base_slice]) for x in xs])
    if not own_markers:
        return refined, SessionFrames(sessions.labels, bases)
    return refined, SessionFrames(
        sessions.labels,
        bases,
        np.array([x[layout.tool_slice] for x in xs]),
        _offset_se(full_cov, est, tool, ne, npp - tool.size, npp, S),
    )


def _offset_se(cov: np.ndarray, est: np.ndarray, tool: np.ndarray, ne: int, nb: int, npp: int, S: int) -> np.ndarray:
    """``(S, T)`` standard errors of every session's marker parameters minus the first session's (zeros first)."""
    out = np.zeros((S, tool.size))
    first = {int(i): k for k, i in enumerate(est)}  # the first session's estimated marker parameters
    for s in range(1, S):
        A = np.zeros((tool.size, cov.shape[0]))
        A[:, ne + (s - 1) * npp + nb : ne + s * npp] = np.eye(tool.size)
        for t, i in enumerate(tool):
            if int(i) in first:
                A[t, first[int(i)]] -= 1.0
        out[s] = np.sqrt(np.clip(np.diag(A @ cov @ A.T), 0.0, None))
    return out


def settle_in_first_frame(
    chain: Chain,
    result: CalibrationResult,
    campaign: Campaign,
    sessions: Sessions,
    frames: SessionFrames,
    loss: str = "linear",
) -> tuple[CalibrationResult, Campaign]:
    """The joint fit and its campaign in the first session's frame (:func:`in_first_frame`), consistent.

    With shared markers the campaign is a rigid change of frame: its least-squares minimum is the joint
    fit's. With per-session markers the correction ``p_1(q) - p_s(q)`` is held fixed in the returned
    campaign, so its gradient differs from the joint fit's by that correction's derivative (1 mm of
    marker offset: a relative gradient about 1e-5); a few Gauss-Newton steps of the estimated parameters
    on the held campaign, re-corrected after each, settle both (a change far below the standard errors,
    which are the joint fit's).
    """
    layout = result.layout
    first = in_first_frame(chain, layout, result.x, campaign, sessions, frames)
    if frames.tools is None or sessions.n == 1:
        return result, first
    est = result.base_indices
    rows = np.repeat(_fitted(result, campaign.n_measurements, loss), rows_per_measurement(campaign.measurement))
    x = result.x.copy()
    for _ in range(4):
        r, J = residuals(chain, layout, x, first, result.noise)
        step = np.linalg.lstsq(J[rows][:, est], -r[rows], rcond=None)[0]
        x[est] += step
        first = in_first_frame(chain, layout, x, campaign, sessions, frames)
        if np.all(np.abs(step) <= 1e-9 * np.maximum(result.std_errors, 1e-300)):
            break
    return replace(result, x=x), first
