"""Is a campaign without a ``session`` column really one tracker frame? The check that says so.

A campaign measured from two tracker stations (the tracker moved by 0.85 m and 11 deg between
sessions) but read as one frame fits nothing: the solver spends the joint parameters on the move and
the fit is refused later on a standard error that says nothing of the cause. This check finds it
first: the nominal model's predictions are registered rigidly (Kabsch) to the measured points of the
whole campaign, and of the two blocks of configurations before and after every row (sessions are
measured one after the other). A campaign of one frame gains little from the split (the nominal joint
errors do not depend on where it is cut: 1.01-1.04 on twelve simulated robots); a moved tracker is
explained by it (about 40 for the move of the issue: 426 mm against 11 mm). Every split is evaluated at once from
prefix sums: O(K) for K observations.

A campaign with a ``session`` column fitted with the markers shared by every session
(``--session-frames base``) has its own check (:func:`shared_marker_check`): every session's base and marker
parameters are re-fitted on its own observations with the joints held at the estimate, and the drop of its
chi-square is an F statistic against the residual variance of those refits (``F(T, dof)``, ``T`` the marker
parameters, false alarm 1e-6 over all sessions). A probe whose mounting moved by 1 mm between sessions
(0.05 mm noise) gives F in the thousands; one mounting gives F about 1.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import f as f_dist

from bushing_pin import verdict
from bushing_pin.calibration.identification.campaign import Campaign
from bushing_pin.calibration.identification.chain import Chain
from bushing_pin.calibration.identification.fit_checks import ESTIMATOR
from bushing_pin.calibration.identification.params import ParameterLayout
from bushing_pin.calibration.identification.residuals import Noise, marker_rows, residuals
from bushing_pin.calibration.identification.result import CalibrationResult
from bushing_pin.calibration.identification.sessions import SessionFrames, Sessions, session_x

#: Largest ratio of the whole campaign's frames-only RMS to the best two-block split's before the campaign is
#: taken for two tracker sessions (one frame: 1.01-1.04 on simulated robots; the issue's move: about 40).
MAX_SPLIT_GAIN = 5.0
#: Configurations on each side of a split (a rigid registration needs three).
MIN_BLOCK = 3

verdict.document(
    [
        (
            ESTIMATOR,
            "one tracker frame (no session column)",
            f"nominal frames-only RMS of the whole campaign / of its best two-block split <= {MAX_SPLIT_GAIN:g}",
            "the campaign holds two tracker sessions (the tracker moved): add a session column",
        ),
        (
            ESTIMATOR,
            "one marker offset for all sessions (--session-frames base)",
            "F statistic of the best session's own marker refit <= its 1e-6 quantile",
            "the probe's mounting moved between sessions: --session-frames base+markers",
        ),
    ]
)
#: Name of the check of :func:`shared_marker_check`.
SHARED_MARKER_CHECK = "one marker offset for all sessions (--session-frames base)"


def _sums(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, ...]:
    """Prefix sums ``(n, sum a, sum b, sum a b^T, sum |a|^2 + |b|^2)`` over rows, with a leading zero row."""

    def cum(v: np.ndarray) -> np.ndarray:
        return np.concatenate([np.zeros((1, *v.shape[1:])), np.cumsum(v, axis=0)])

    return (
        np.arange(a.shape[0] + 1, dtype=float),
        cum(a),
        cum(b),
        cum(a[:, :, None] * b[:, None, :]),
        cum(np.sum(a**2, axis=1) + np.sum(b**2, axis=1)),
    )


def _rigid_ss(n: np.ndarray, sa: np.ndarray, sb: np.ndarray, sab: np.ndarray, sq: np.ndarray) -> np.ndarray:
    """Residual sum of squares of the best rigid registration of blocks with these sums (vectorised)."""
    ca, cb = sa / n[:, None], sb / n[:, None]
    H = sab - n[:, None, None] * ca[:, :, None] * cb[:, None, :]
    U, s, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(U @ Vt))
    spread = sq - n * (np.sum(ca**2, axis=1) + np.sum(cb**2, axis=1))
    return np.maximum(spread - 2.0 * (s[:, 0] + s[:, 1] + d * s[:, 2]), 0.0)


def single_frame_check(chain: Chain, campaign: Campaign, lines: tuple[int, ...] = ()) -> verdict.Check:
    """The check of the module docstring (passes with figure 1 for distances or too few configurations).

    Args:
        chain: the nominal chain.
        campaign: the campaign as read (position or pose data: their points are registered).
        lines: the file line of every observation (for the message), or ``()``.
    """
    name = "one tracker frame (no session column)"
    if campaign.measurement == "distance" or campaign.n_configurations < 2 * MIN_BLOCK:
        return verdict.Check(name, 1.0, MAX_SPLIT_GAIN, True, "distances do not depend on the tracker's frame")
    assert campaign.config is not None and campaign.points is not None
    layout = chain.layout("position")
    pred = chain.predict(layout.zeros(), campaign.Q, layout, jacobian=False)
    order = np.argsort(campaign.config, kind="stable")
    a = pred.p[campaign.config, marker_rows(chain, campaign)][order]
    b = campaign.points[order]
    n, sa, sb, sab, sq = _sums(a, b)
    K = a.shape[0]
    whole = float(_rigid_ss(n[-1:], sa[-1:], sb[-1:], sab[-1:], sq[-1:])[0])
    # cuts between configurations: k observations before, K - k after
    config = campaign.config[order]
    cuts = np.flatnonzero(np.diff(config) != 0) + 1
    before = np.searchsorted(np.unique(config), config[cuts])
    cuts = cuts[(before >= MIN_BLOCK) & (campaign.n_configurations - before >= MIN_BLOCK)]
    if cuts.size == 0:
        return verdict.Check(name, 1.0, MAX_SPLIT_GAIN, True, "too few configurations to split")
    left = _rigid_ss(n[cuts], sa[cuts], sb[cuts], sab[cuts], sq[cuts])
    right = _rigid_ss(n[-1] - n[cuts], sa[-1] - sa[cuts], sb[-1] - sb[cuts], sab[-1] - sab[cuts], sq[-1] - sq[cuts])
    best = int(np.argmin(left + right))
    split = float(left[best] + right[best])
    gain = float(np.sqrt(whole / max(split, 1e-300 * max(whole, 1.0))))
    k = int(cuts[best])
    where = (
        f"between lines {lines[order[k - 1]]} and {lines[order[k]]}"
        if lines
        else f"between observations {int(order[k - 1])} and {int(order[k])}"
    )
    why = (
        f"the campaign looks like two tracker sessions: registered as one frame the nominal RMS is "
        f"{np.sqrt(whole / K) * 1e3:.4g} mm, in two frames split {where} {np.sqrt(split / K) * 1e3:.4g} mm; "
        f"the tracker (or the probe) moved: add a 'session' column naming every row's session"
    )
    return verdict.Check(name, gain, MAX_SPLIT_GAIN, bool(np.isfinite(gain) and gain <= MAX_SPLIT_GAIN), why)


def refit_columns(
    chain: Chain,
    layout: ParameterLayout,
    noise: Noise,
    x: np.ndarray,
    part: Campaign,
    cols: np.ndarray,
    *,
    tol: float = 1e-12,
) -> tuple[np.ndarray, np.ndarray]:
    """Re-fit some parameters to a part of a campaign, the others held (Levenberg-Marquardt).

    Args:
        chain: the kinematic chain.
        layout: the parameter layout ``x`` is in.
        noise: the measurement noise that weights the residuals.
        x: ``(P,)`` parameter vector (SI: m, rad); the start and the held values.
        part: the observations fitted.
        cols: indices into ``x`` of the parameters fitted.
        tol: MINPACK's relative tolerances on cost, step and gradient.

    Returns:
        ``(weighted residuals, x)`` at the solution: ``(R,)`` dimensionless and ``(P,)``.
    """

    def full(v: np.ndarray) -> np.ndarray:
        out = x.copy()
        out[cols] = v
        return out

    def fun(v: np.ndarray) -> np.ndarray:
        return residuals(chain, layout, full(v), part, noise, jacobian=False)[0]

    def jac(v: np.ndarray) -> np.ndarray:
        return residuals(chain, layout, full(v), part, noise)[1][:, cols]

    res = least_squares(fun, x[cols], jac=jac, method="lm", x_scale="jac", ftol=tol, xtol=tol, gtol=tol)
    return res.fun, full(res.x)


def _refit(
    chain: Chain, result: CalibrationResult, x: np.ndarray, part: Campaign, cols: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(weighted residuals, x)`` of ``part`` with the columns ``cols`` of ``x`` re-fitted (the joints held)."""
    return refit_columns(chain, result.layout, result.noise, x, part, cols, tol=1e-10)


def shared_marker_check(
    chain: Chain, campaign: Campaign, sessions: Sessions, result: CalibrationResult, frames: SessionFrames
) -> verdict.Check:
    """Does one marker offset fit every session? The F test of the module docstring.

    Args:
        chain: the nominal chain.
        campaign: the measurements, each session in its own frame (as read; after the gross-error screen).
        sessions: the session of every observation.
        result: the joint fit (first session's parameters), its markers shared by every session.
        frames: every session's base.
    """
    layout = result.layout
    base = np.arange(layout.base_slice.start, layout.base_slice.stop)
    tool = np.arange(layout.tool_slice.start, layout.tool_slice.stop)
    cols = np.concatenate([base, tool])
    before, after, moved, n_rows = [], [], [], 0
    for s in range(sessions.n):
        part = campaign.subset(sessions.rows(s))
        x = session_x(layout, result.x, chain, frames, s)
        r0 = residuals(chain, layout, x, part, result.noise, jacobian=False)[0]
        r1, x1 = _refit(chain, result, x, part, cols)
        d = (x1 - x)[tool].reshape(layout.n_markers, layout.tool_size)[:, :3]
        before.append(float(r0 @ r0))
        after.append(float(r1 @ r1))
        moved.append(float(np.linalg.norm(d, axis=1).max()))
        n_rows += r0.size
    dof = max(n_rows - result.base_indices.size - sessions.n * cols.size, 1)
    scale = max(sum(after) / dof, 1e-300)
    F = np.array([max(b - a, 0.0) / tool.size / scale for b, a in zip(before, after)])
    limit = float(f_dist.isf(verdict.FALSE_ALARM / sessions.n, tool.size, dof))
    w = int(np.argmax(F))
    why = (
        f"session {sessions.labels[w]!r} fits its own marker offset {moved[w] * 1e3:.3g} mm away from the "
        f"shared one (its chi-square {before[w]:.4g} -> {after[w]:.4g}): the probe's mounting moved between "
        "sessions; --session-frames base+markers fits one marker offset per session"
    )
    return verdict.Check(SHARED_MARKER_CHECK, float(F[w]), limit, bool(F[w] <= limit), why)
