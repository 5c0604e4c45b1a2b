"""Nonlinear least-squares identification on the base parameters.

Only the base (identifiable) parameters of :func:`~bushing_pin.calibration.identification.regressor.identifiability`
are estimated; the others stay at zero. Because the redundancies of the error
model are exact symmetries (an offset and a placement increment along the
same axis, a base rotation and the first joints' placements, ...), the base
set reproduces the true robot's measurements exactly, so unknown base and tool
frames never make the solver drop identifiable parameters.

With ``FitOptions.prior_scale`` the estimate is instead the maximum a
posteriori (Tikhonov) one of every estimated parameter, with a zero-mean
Gaussian prior on the joint errors: weakly excited
directions stay near nominal instead of being dropped or amplified.

The base set is chosen at the start (registered base frame and marker points)
and recomputed at the estimate; when it is larger there (a nominal marker on a
joint axis that the data move off it) the fit is repeated from the estimate
with the larger set.

Solver (:mod:`~bushing_pin.calibration.identification.solver`): Levenberg-Marquardt with the analytic
Jacobian for the plain loss (in normal-equation form, MINPACK's when it does not converge or inside
:func:`bushing_pin.fastpath.reference`), :func:`scipy.optimize.least_squares`' trust-region reflective for a
robust loss on the whitened residuals (e.g. ``huber`` with ``f_scale = 3`` sigma).
For position and pose data an initial base frame comes from a rigid (Kabsch)
registration of the nominal predictions to the measurements, so a measurement
frame far from the nominal one is fine.
"""

from __future__ import annotations

import pickle
import time
import weakref
from dataclasses import replace

import numpy as np
import pinocchio as pin

from bushing_pin import fastpath
from bushing_pin.blas import single_blas_thread
from bushing_pin.calibration.identification.campaign import Campaign
from bushing_pin.calibration.identification.chain import Chain, se3_exp
from bushing_pin.calibration.identification.params import ParameterLayout
from bushing_pin.calibration.identification.regressor import identifiability, regressor_rank
from bushing_pin.calibration.identification.residuals import Noise, marker_rows, residuals, rows_per_measurement
from bushing_pin.calibration.identification.result import LOSSES, CalibrationResult, Convergence, FitOptions
from bushing_pin.calibration.identification.solver import Evaluations, solve_subset
from bushing_pin.decisions import argbest
from bushing_pin.errors import ConvergenceError, DegenerateInput

UNDETERMINED = 10.0  #: a base parameter whose standard error exceeds this times its expected size is dropped

__all__ = ["LOSSES", "CalibrationResult", "Convergence", "FitOptions", "identify", "kabsch"]


def kabsch(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Rigid transform (4x4) ``T`` minimising ``sum |T a_k - b_k|^2`` for point sets ``(N, 3)``."""
    ca, cb = A.mean(0), B.mean(0)
    U, _, Vt = np.linalg.svd((A - ca).T @ (B - cb))
    V = Vt.T
    (a, b, c), (d, e, f), (g, h, i) = (V @ U.T).tolist()  # orthogonal: det +-1, the closed form's sign is exact
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    T = np.eye(4)
    T[:3, :3] = (V * np.array([1.0, 1.0, 1.0 if det > 0 else -1.0])) @ U.T  # V diag(1, 1, sign det) U^T
    T[:3, 3] = cb - T[:3, :3] @ ca
    return T


def _initial(
    chain: Chain, layout: ParameterLayout, campaign: Campaign, register: bool, groups: tuple[str, ...]
) -> np.ndarray:
    """Start vector: the base frame by rigid registration, then the marker points by linear least squares.

    With the nominal joints, a marker's measured point is linear in its offset (for a fixed base), and
    the base is a rigid registration of all observed points (Kabsch): three alternations bring markers
    placed tens of centimetres away from their nominal point (a mocap marker glued on a wrist) close
    enough for Levenberg-Marquardt. Only the estimated groups are touched.
    """
    x0 = layout.zeros()
    if not register or campaign.measurement == "distance" or "base" not in groups:
        return x0
    if campaign.n_configurations < 3:
        raise DegenerateInput(f"registration needs >= 3 configurations, got {campaign.n_configurations}")
    c, mk = campaign.config, marker_rows(chain, campaign)
    assert c is not None and campaign.points is not None  # position or pose data
    if fastpath.fast():
        return _registered(chain, layout, campaign, x0, c, mk, "tool" in groups)
    B0 = chain.base_nominal
    for _ in range(3 if "tool" in groups else 1):
        pred = chain.predict(x0, campaign.Q, layout, jacobian=False)
        T = kabsch(pred.p[c, mk], campaign.points)
        B = T @ B0 @ se3_exp(x0[layout.base_slice])
        x0[layout.base_slice] = np.array(pin.log6(pin.SE3(np.linalg.inv(B0) @ B)).vector)
        if "tool" not in groups:
            break
        pred = chain.predict(x0, campaign.Q, layout, jacobian=False)
        step = 0.0
        for m in range(layout.n_markers):
            rows = np.flatnonzero(mk == m)
            sl = layout.marker_slice(m)
            # d p / d (point offset) is the parent joint's rotation (position layout) or the marker
            # frame's rotation (pose layout, the increment is applied in the marker frame)
            R = pred.R[c[rows], m]
            if layout.tool_size == 3:
                R = R @ chain.marker_nominal[m][:3, :3].T
            b = (campaign.points[rows] - pred.p[c[rows], m]).reshape(-1)
            d = np.linalg.lstsq(R.reshape(-1, 3), b, rcond=None)[0]
            x0[sl.start : sl.start + 3] += d
            step = max(step, float(np.abs(d).max()))
        if step < 1e-4:  # the markers barely moved: the registration is as good as it gets
            break
    return x0


def _registered(
    chain: Chain,
    layout: ParameterLayout,
    campaign: Campaign,
    x0: np.ndarray,
    c: np.ndarray,
    mk: np.ndarray,
    markers: bool,
) -> np.ndarray:
    """:func:`_initial`'s alternations with one prediction each (the same estimates, to rounding).

    The registration ``T`` moves every predicted frame rigidly, so the prediction after it is ``T`` applied
    to the one before (not a second forward kinematics); a marker's least squares ``min |R d - b|^2`` over
    its observations, ``R`` rotations, is the mean of ``R^T b``.
    """
    B0 = chain.base_nominal
    B0_inv = np.linalg.inv(B0)
    points = campaign.points
    assert points is not None
    counts = np.bincount(mk, minlength=layout.n_markers).astype(float)
    for _ in range(3 if markers else 1):
        pred = chain.predict(x0, campaign.Q, layout, jacobian=False)
        p = pred.p[c, mk]
        T = kabsch(p, points)
        B = T @ B0 @ se3_exp(x0[layout.base_slice])
        x0[layout.base_slice] = np.array(pin.log6(pin.SE3(B0_inv @ B)).vector)
        if not markers:
            break
        R = T[:3, :3] @ pred.R[c, mk]  # (K, 3, 3) and (K, 3): after the registration
        p = p @ T[:3, :3].T + T[:3, 3]
        if layout.tool_size == 3:
            R = R @ chain.marker_nominal[mk][:, :3, :3].transpose(0, 2, 1)
        rtb = np.einsum("kji,kj->ki", R, points - p)
        d = np.zeros((layout.n_markers, 3))
        np.add.at(d, mk, rtb)
        d /= counts[:, None]
        for m in range(layout.n_markers):
            sl = layout.marker_slice(m)
            x0[sl.start : sl.start + 3] += d[m]
        if float(np.abs(d).max()) < 1e-4:  # the markers barely moved: the registration is as good as it gets
            break
    return x0


def identify(
    chain: Chain,
    campaign: Campaign,
    noise: Noise | None = None,
    options: FitOptions | None = None,
    *,
    start: np.ndarray | None = None,
) -> CalibrationResult:
    """Identify the base error parameters from a campaign.

    Args:
        chain: the nominal chain (its frame must be the campaign's measured frame).
        campaign: the measurements.
        noise: measurement sigmas used to weight the residuals (default 0.05 mm, 0.1 mrad).
        options: :class:`FitOptions`.
        start: full parameter vector (SI) to start from instead of the registration (e.g. a robust
            fit's estimate, :mod:`~bushing_pin.calibration.identification.gross`); parameters not estimated keep its
            values.

    Raises:
        DegenerateInput: fewer residual rows than base parameters.
        ConvergenceError: the solver stopped without converging (if ``options.raise_on_failure``).
    """
    noise = noise or Noise()
    options = options or FitOptions()
    with single_blas_thread():
        return _identify_robust(chain, campaign, noise, options, start)


def _identify_robust(
    chain: Chain, campaign: Campaign, noise: Noise, options: FitOptions, start: np.ndarray | None = None
) -> CalibrationResult:
    first = _identify(chain, campaign, noise, options, start)
    if (
        options.loss == "linear"
        or not options.refit_inliers
        or not first.outliers
        or len(first.outliers) > campaign.n_measurements // 2
    ):  # a model that explains less than half: keep
        return first
    keep = np.setdiff1d(np.arange(campaign.n_measurements), first.outliers)
    second = _identify(chain, campaign.subset(keep), noise, replace(options, loss="linear"), start)
    outliers = tuple(int(k) for k in np.asarray(first.outliers))
    return replace(second, outliers=outliers, rms_before=first.rms_before)


def _identify(
    chain: Chain, campaign: Campaign, noise: Noise, options: FitOptions, start: np.ndarray | None = None
) -> CalibrationResult:
    marker_rows(chain, campaign)  # the campaign measures exactly the chain's markers
    layout = chain.layout(campaign.measurement)
    t0 = time.perf_counter()
    if start is None:
        x0 = _initial(chain, layout, campaign, options.register_base, options.groups)
    else:
        x0 = layout.check(np.array(start, dtype=float))
    evaluate = Evaluations(chain, layout, campaign, noise)
    r0, J0 = evaluate(x0)
    cand = options.candidates(layout)
    J_rich, rich_rank = _structural(chain, layout, noise, cand)
    ident = identifiability(J0, layout, candidates=cand, J_structural=J_rich)
    if ident.rank < rich_rank and not options.allow_unexcited:
        missing = [d.name for d in ident.dependencies if d.reason == "not excited by these poses"]
        raise DegenerateInput(
            f"these {campaign.n_measurements} measurements determine {ident.rank} of the "
            f"{rich_rank} identifiable parameter combinations; not excited: "
            f"{', '.join(missing[:8])}{' ...' if len(missing) > 8 else ''} (add poses that move "
            "these joints, or allow_unexcited)"
        )
    undetermined: tuple[str, ...] = ()
    if options.prior_scale is not None:  # MAP: every candidate that moves a measurement
        norms = np.linalg.norm(J0, axis=0)
        est = cand[norms[cand] > 1e-10 * norms.max()]
        prior_w = 1.0 / options.prior_sigma(layout)[est]
    else:
        ident, est, undetermined = _determined_base(J0, cand, layout, options, J_rich, ident)
        prior_w = None
    x, res = solve_subset(evaluate, options, x0, est, prior_w)
    settled = ident.rank == rich_rank == ident.theoretical and not undetermined  # nothing to revisit at x
    if options.prior_scale is None and options.refine_at_estimate and not settled:
        # what the data determine, judged again at the estimate: refit while the count changes
        for _ in range(3):
            J_x = evaluate(x)[1]
            at_x, est_x, undetermined_x = _determined_base(J_x, cand, layout, options, J_rich)
            if est_x.size == est.size:
                break
            # a parameter no longer estimated goes back to where it started (not where it drifted to: it
            # would stay in the written URDF, hidden, and other parameters would compensate it)
            x_start = x0.copy()
            x_start[est_x] = x[est_x]
            x_new, res_new = solve_subset(evaluate, options, x_start, est_x, None)
            if res_new.status <= 0 < res.status:
                break
            ident, est, x, res, undetermined = at_x, est_x, x_new, res_new, undetermined_x
    seconds = time.perf_counter() - t0
    conv = Convergence(
        success=bool(res.status > 0),
        status=int(res.status),
        message=str(res.message),
        nfev=int(res.nfev),
        njev=int(res.njev or 0),
        cost_initial=float(0.5 * r0 @ r0),
        cost_final=float(0.5 * res.fun @ res.fun),
        optimality=float(res.optimality),
        seconds=seconds,
    )
    if not conv.success and options.raise_on_failure:
        raise ConvergenceError(f"calibration did not converge after {res.nfev} evaluations: {res.message}")
    r, J = evaluate(x)
    rows = rows_per_measurement(campaign.measurement)
    per = np.abs(r).reshape(-1, rows).max(axis=1)
    outliers = tuple(int(k) for k in np.flatnonzero(per > options.outlier_threshold))
    inlier_rows = np.repeat(per <= options.outlier_threshold, rows)
    Jb = J[:, est]
    info = Jb[inlier_rows].T @ Jb[inlier_rows]
    if prior_w is not None:
        info = info + np.diag(prior_w**2)
    cov = np.linalg.pinv(info)
    dof = max(int(inlier_rows.sum()) - est.size, 1)
    variance_factor = float(r[inlier_rows] @ r[inlier_rows] / dof)
    return CalibrationResult(
        layout=layout,
        x=x,
        identifiability=ident,
        std_errors=np.sqrt(np.diag(cov)),
        covariance=cov,
        variance_factor=variance_factor,
        rms_before=_rms_m(r0, campaign.measurement, noise),
        rms_after=_rms_m(r, campaign.measurement, noise),
        outliers=outliers,
        convergence=conv,
        noise=noise,
        estimated=tuple(int(i) for i in est),
        prior_scale=options.prior_scale,
        undetermined=undetermined,
    )


def _determined_base(
    J: np.ndarray,
    cand: np.ndarray,
    layout: ParameterLayout,
    options: FitOptions,
    J_rich: np.ndarray,
    ident=None,
):
    """The base set of ``J`` among ``cand`` that these data determine: ``(identifiability, indices, dropped)``.

    A base parameter whose predicted standard error exceeds ``UNDETERMINED`` times its expected size
    (``options.prior``; frames 10 m / 10 rad) is linearly independent but not determined by these data
    (a marker microns off a joint axis, axes a fraction of a milliradian from parallel): it is dropped,
    worst first, and the base set is chosen again without it, so that a determined parameter can take
    its place. ``dropped`` names them with their standard errors.
    """
    groups = np.array(layout.groups)
    size = np.where(layout.is_angle, options.prior[1], options.prior[0])
    size[(groups == "base") | (groups == "tool")] = 10.0  # a frame may be anywhere: only absurd errors count
    limit = UNDETERMINED * size
    excluded: dict[int, float] = {}
    while True:
        if ident is None:
            allowed = np.array([i for i in cand if i not in excluded], dtype=int)
            ident = identifiability(J, layout, candidates=allowed, J_structural=J_rich)
        keep = list(ident.base_indices)
        Jb = J[:, keep]
        se = np.sqrt(np.abs(np.diag(np.linalg.pinv(Jb.T @ Jb)))) if keep else np.zeros(0)
        bad = np.flatnonzero(se > limit[keep])
        if bad.size == 0 or len(excluded) >= 12:  # (a dozen is a degenerate campaign: stop there)
            break
        worst = int(bad[argbest(se[bad] / limit[keep][bad])])
        excluded[keep[worst]] = float(se[worst])
        ident = None
    dropped = tuple(f"{layout.names[i]} (standard error {e:.3g})" for i, e in excluded.items())
    return ident, np.array(ident.base_indices, dtype=int), dropped


def _solve(
    chain: Chain,
    layout: ParameterLayout,
    campaign: Campaign,
    noise: Noise,
    options: FitOptions,
    x_start: np.ndarray,
    est: np.ndarray,
    prior_w: np.ndarray | None,
):
    """:func:`~bushing_pin.calibration.identification.solver.solve_subset` on a campaign's own evaluations."""
    return solve_subset(Evaluations(chain, layout, campaign, noise), options, x_start, est, prior_w)


#: ``{chain: {(layout, noise): (J_rich, {candidates: rank})}}``: what a chain's identifications share.
_STRUCTURAL: weakref.WeakKeyDictionary[Chain, dict[bytes, tuple[np.ndarray, dict[bytes, int]]]] = (
    weakref.WeakKeyDictionary()
)


def _structural(chain: Chain, layout: ParameterLayout, noise: Noise, cand: np.ndarray) -> tuple[np.ndarray, int]:
    """The rich reference regressor and its rank over ``cand``, computed once per chain, layout and noise.

    Both depend on nothing the campaign measured (seeded random configurations at the nominal model): a
    Monte Carlo that identifies thousands of campaigns on one chain builds them once. Read-only.
    """
    per_chain = _STRUCTURAL.setdefault(chain, {})
    key = pickle.dumps((layout, noise))
    if key not in per_chain:
        if len(per_chain) >= 8:
            per_chain.pop(next(iter(per_chain)))
        J = structural_regressor(chain, layout, noise)
        J.setflags(write=False)
        per_chain[key] = (J, {})
    J_rich, ranks = per_chain[key]
    ck = np.asarray(cand).tobytes()
    if ck not in ranks:
        ranks[ck] = regressor_rank(J_rich[:, cand])
    return J_rich, ranks[ck]


def structural_regressor(
    chain: Chain, layout: ParameterLayout, noise: Noise, x: np.ndarray | None = None, n: int = 200
) -> np.ndarray:
    """Weighted regressor at ``n`` random configurations within the joint limits (seed 0): the rich reference.

    Every marker is observed at every configuration; joints outside the chain sit at the neutral
    configuration (they move no marker). ``x``: the model to linearise at (default nominal).
    """
    x = layout.zeros() if x is None else x
    from bushing_pin.calibration.identification.residuals import matrix_to_quat
    from bushing_pin.calibration.identification.simulate import cycle_pairs

    rng = np.random.default_rng(0)
    Q = chain.random_configurations(rng, n)
    pred = chain.predict(x, Q, layout, jacobian=False)
    names = tuple(chain.model.names[1:])
    M = layout.n_markers
    config, mk = np.repeat(np.arange(n), M), np.tile(np.arange(M), n)
    if layout.measurement == "distance":
        pairs = np.repeat(cycle_pairs(n, rng), M, axis=0)
        camp = Campaign("distance", names, Q, pairs=pairs, distances=np.ones(n * M), markers=layout.markers, marker=mk)
    else:
        camp = Campaign(
            layout.measurement,
            names,
            Q,
            points=pred.p.reshape(-1, 3),
            quats=matrix_to_quat(pred.R.reshape(-1, 3, 3)) if layout.measurement == "pose" else None,
            markers=layout.markers,
            config=config,
            marker=mk,
        )
    return residuals(chain, layout, x, camp, noise)[1]


def _rms_m(r: np.ndarray, measurement: str, noise: Noise) -> float:
    """RMS of the position (or distance) residuals in metres: per-measurement 3-D norm for points."""
    if measurement == "distance":
        return float(np.sqrt(np.mean(r**2)) * noise.sigma)
    rows = rows_per_measurement(measurement)
    pos = r.reshape(-1, rows)[:, :3] * noise.sigma
    return float(np.sqrt(np.mean(np.sum(pos**2, axis=1))))


def base_transform(chain: Chain, result: CalibrationResult) -> np.ndarray:
    """Identified placement of the robot root in the measurement frame (4x4)."""
    return chain.base_nominal @ se3_exp(result.x[result.layout.base_slice])
