"""Profiler hand-eye calibration: the scanner's placement on its link from scans of a reference artefact.

The bushing axis is computed through the model's scanner placement (``lower_scanner`` or
``upper_scanner``): a 1 mrad mounting error moves the fitted axis by about 0.5 mm at the
scanning distance. A reflector on the scanner (a position campaign) gives its origin but not
its orientation, so the placement ``jMs`` of the scanner frame on its parent joint is estimated
from profiles of an artefact that the laser tracker measured (:mod:`~bushing_pin.calibration.hand_eye.artefact`:
a sphere on a stand, or a plane), taken from several arm configurations
(:mod:`~bushing_pin.calibration.hand_eye.stations`).

Model. At profile ``k`` (configuration ``q_k``) the model believes the scanner is at
``oMs_k(psi) = oMs0_k exp6(psi)``, ``oMs0_k`` its current placement (the calibrated URDF's) and
``psi = [v; w]`` (m, rad) the correction in the scanner frame. Ray ``i`` leaves the scanner's origin
along the known fan direction ``u_i`` (scanner frame); the profiler measures its range ``r_i``. The
unknowns are ``psi`` (6) and the artefact's parameters ``a`` (3), with the tracker's measurement as a
Gaussian prior; the residuals are

    (r_i - t(oMs_k(psi), u_i; a)) / sigma      and      L^-1 (a - a_tracker),   cov(a_tracker) = L L^T,

``t`` the exact ray-artefact range (the maximum-likelihood residual for range noise). Their Jacobian
is analytic (:func:`~bushing_pin.calibration.hand_eye.artefact.range_derivatives` composed with the scanner
twist and ``Jexp6``; tested against central differences). Solver: Levenberg-Marquardt (:func:`_solve`);
returns whose whitened residual exceeds ``outlier_threshold`` are dropped and the fit repeated once.
Rays that graze the artefact (``|cos i| < min_cos`` at the start) are left out: their range is
ill-conditioned and a small placement change makes them miss.

Covariance ``(J^T J)^-1`` (ranges and prior); it is the Cramer-Rao floor of this problem at the
estimate (:func:`hand_eye_floor` evaluates it at the truth of a simulation). Identifiability
(:mod:`~bushing_pin.calibration.hand_eye.observability`): the information of ``psi`` with the artefact marginalised,
its rank
and each parameter's standard error against the expected mounting error; a parameter the artefact
and the poses do not determine is kept at the model's value and named (one station of a sphere
leaves the rotation about the sweep axis through it free).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from bushing_pin import fastpath, verdict
from bushing_pin.blas import single_blas_thread
from bushing_pin.calibration.hand_eye.artefact import ArtefactPrior, Plane, SphereArtefact
from bushing_pin.calibration.hand_eye.checks import (
    ESTIMATOR,
    ambiguity_check,
    jackknife_se,
    placement_checks,
    select_at_solution,
)
from bushing_pin.calibration.hand_eye.measurement import (
    ArtefactScan,
    RangeModel,
    scanner_placements,
    simulate_artefact_scan,
    solve_ranges,
)
from bushing_pin.calibration.hand_eye.observability import (
    EXPECTED_MOUNT_ERROR,
    PSI_NAMES,
    HandEyeIdentifiability,
    determined,
    determined_from_information,
    hand_eye_identifiability,
    identifiability_from_information,
    marginal_information,
)
from bushing_pin.calibration.hand_eye.origin import OriginPrior
from bushing_pin.calibration.hand_eye.result import HandEyeResult
from bushing_pin.calibration.hand_eye.solve import NormalEquations
from bushing_pin.calibration.hand_eye.start import sphere_start
from bushing_pin.errors import DegenerateInput, InvalidParameter
from bushing_pin.model import Manipulator

#: Standard error per axis (m) standing for "no information" on a sphere's centre that no tracker measured.
UNKNOWN_CENTRE = 1e3


@dataclass(frozen=True)
class HandEyeOptions:
    """Options of :func:`fit_scanner`.

    Attributes:
        sigma: range noise of the profiler, 1 sigma along the ray (m).
        min_cos: returns whose ray meets the artefact at ``|cos i|`` below this (at the start) are left out:
            0.4 keeps a margin of 8 mm to the silhouette of a 0.1 m sphere, more than a 3 mrad / 2 mm mounting
            error moves a ray at 0.6 m.
        outlier_threshold: whitened residual above which a return is dropped before the refit.
        expected: the mounting error a parameter is judged against (m, rad).
        max_nfev: solver budget (function evaluations).
        tol: ``ftol = xtol = gtol`` of the solver.
        pose_bias: the model's positioning error per profile that the residual-structure check tolerates (m).
        loo: compute the leave-one-profile-out standard errors.
    """

    sigma: float = 2e-4
    min_cos: float = 0.4
    outlier_threshold: float = 5.0
    expected: tuple[float, float] = EXPECTED_MOUNT_ERROR
    max_nfev: int = 200
    tol: float = 1e-12
    pose_bias: float = 2e-4
    loo: bool = True

    def __post_init__(self) -> None:
        if not (np.isfinite(self.sigma) and self.sigma > 0):
            raise InvalidParameter(f"range sigma = {self.sigma!r} m must be > 0")
        if not 0.0 <= self.min_cos < 1.0:
            raise InvalidParameter(f"min_cos = {self.min_cos!r} must be in [0, 1)")
        if not self.outlier_threshold > 2:
            raise InvalidParameter(f"outlier_threshold = {self.outlier_threshold!r} must be > 2 (sigmas)")


def _start(
    model: Manipulator, scan: ArtefactScan, prior: ArtefactPrior | None, radius: float | None
) -> tuple[ArtefactPrior, np.ndarray, list]:
    """``(prior, x0 (9,), candidates)``: the model's placement, or the global start when the centre is unknown.

    The global start (:func:`~bushing_pin.calibration.hand_eye.start.sphere_start`) takes the scanner's parent
    joint frame at every profile for the flange; the centre it finds is the sphere's, with no information
    (:data:`UNKNOWN_CENTRE` per axis) in place of a tracker's.
    """
    if prior is not None:
        return prior, np.zeros(9), []
    if radius is None or not (np.isfinite(radius) and radius > 0):
        raise InvalidParameter(f"a sphere whose centre is unknown needs its radius, got {radius!r} (m)")
    jMs = np.array(model.model.frames[model.frame_id(scan.scanner)].placement.homogeneous)
    R, p = scanner_placements(model, scan.Q, scan.scanner)
    oMs = np.tile(np.eye(4), (len(R), 1, 1))
    oMs[:, :3, :3], oMs[:, :3, 3] = R, p
    F = oMs @ np.linalg.inv(jMs)
    candidates = sphere_start(F, scan.points(), scan.profile, float(radius))
    X, c, _, _ = candidates[0]
    x0 = np.zeros(9)
    x0[:6] = pin.log6(pin.SE3(np.linalg.inv(jMs) @ X)).vector
    return (
        ArtefactPrior(SphereArtefact(c, float(radius)), np.eye(3) * UNKNOWN_CENTRE**2),
        x0,
        [(jMs, cand) for cand in candidates],
    )


def fit_scanner(
    model: Manipulator,
    scan: ArtefactScan,
    prior: ArtefactPrior | None,
    options: HandEyeOptions | None = None,
    *,
    returns: np.ndarray | None = None,
    radius: float | None = None,
    origin_prior: OriginPrior | None = None,
    accept_suspect: bool = False,
) -> HandEyeResult:
    """Identify the scanner's placement on its link from artefact profiles (module docstring).

    Args:
        model: the belief's robot (calibrated), rooted at the tracker frame W.
        scan: the artefact profiles and their commanded configurations.
        prior: the artefact as the tracker measured it (W), or ``None``: a sphere whose centre is unknown
            (``radius`` given; the global start finds it).
        options: noise and solver options.
        returns: indices of the returns to fit, as they are (no grazing or outlier selection; e.g. a
            previous fit's ``kept``, to compare two fits on the same data); default: selected here.
        radius: the sphere's radius when its centre is unknown (m).
        origin_prior: the position campaign's estimate of the scanner's origin
            (:mod:`~bushing_pin.calibration.hand_eye.origin`).
        accept_suspect: a failed self-check is a loud warning, not a refusal.

    Raises:
        DegenerateInput: too few returns, or the scans do not determine all six parameters (the message
            names what is not excited).
        Untrustworthy: a self-check failed (not converged, variance factor, standard errors, residual
            structure, returns kept, the mirrored placement; :mod:`~bushing_pin.calibration.hand_eye.checks`).
    """
    options = options or HandEyeOptions()
    sigma = options.sigma
    extra = None if origin_prior is None else origin_prior.rows
    with single_blas_thread():
        prior, x0, candidates = _start(model, scan, prior, radius)
        every = RangeModel.of(model, scan, np.arange(len(scan.ranges)), prior)

        kernel = every.kernel  # a sphere's fast path: the residuals in the ranges' pass

        def evaluate(state: tuple) -> tuple[np.ndarray, np.ndarray]:
            x = state[1]
            r = kernel.residuals(x, scan.ranges, sigma) if kernel else (scan.ranges - every.ranges(x)) / sigma
            return r, every.cosines(x)

        r0, cos0 = evaluate((None, x0))
        seen = np.isfinite(r0) & (cos0 >= options.min_cos)
        if returns is not None:
            seen = np.zeros(len(r0), dtype=bool)
            seen[np.asarray(returns, dtype=int)] = True
        if seen.sum() < 20:
            raise DegenerateInput(
                f"only {int(seen.sum())} of {len(r0)} returns see the artefact at |cos i| >= {options.min_cos}; "
                "check the artefact's measured position and the configurations"
            )
        subsets = _Subsets(every)
        fixed, _ = determined_from_information(
            _information(subsets.of(seen), x0, r0[seen], sigma, extra), prior.covariance, options.expected
        )
        free = np.concatenate([~fixed, np.ones(3, dtype=bool)])
        last = [x0]

        def solve(mask: np.ndarray) -> tuple:
            res, x, N = solve_ranges(subsets.of(mask), scan.ranges[mask], prior, last[0], free, options, extra)
            last[0] = x
            return res, x, N

        if returns is None:
            (res, x, N), seen, n_grazing, n_out, rounds = select_at_solution(
                solve, evaluate, seen, min_cos=options.min_cos, threshold=options.outlier_threshold
            )
        else:
            (res, x, N), n_grazing, n_out, rounds = solve(seen), int((~seen).sum()), 0, 1
        rows = np.flatnonzero(seen)
        ambiguity = np.inf
        if candidates:
            (res, x, N), ambiguity = _other_side(
                candidates, (res, x, N), subsets.of(seen), scan.ranges[rows], prior, free, options, extra
            )
    n_data = len(rows)
    Af = N.information[np.ix_(free, free)]
    cov = np.zeros((9, 9))
    cov[np.ix_(free, free)] = np.linalg.inv(Af)
    scale = np.array([options.expected[0]] * 3 + [options.expected[1]] * 3)
    for i in np.flatnonzero(fixed):  # not estimated: the expected mounting error is all that is known
        cov[i, i] = scale[i] ** 2
    r = res.fun[:n_data]
    dof = max(n_data - int(free.sum()), 1)
    jMs0 = np.array(model.model.frames[model.frame_id(scan.scanner)].placement.homogeneous)
    jMs = jMs0 @ np.array(pin.exp6(pin.Motion(x[:6])).homogeneous)
    loo, loo_rot, loo_t = _leave_one_out(N, free, n_data, scan.n_profiles) if options.loo else (
        np.full(9, np.nan), np.full(scan.n_profiles, np.nan), np.full(scan.n_profiles, np.nan))  # fmt: skip
    counts = np.bincount(scan.profile[rows], minlength=scan.n_profiles)
    with np.errstate(invalid="ignore", divide="ignore"):  # a profile without returns: NaN
        prms = np.sqrt(np.bincount(scan.profile[rows], weights=r**2, minlength=scan.n_profiles) / counts) * sigma
    prms[counts == 0] = np.nan
    result = HandEyeResult(
        scanner=scan.scanner, psi=x[:6].copy(), placement=jMs, artefact=prior.artefact.moved(x[6:]), covariance=cov,
        identifiability=identifiability_from_information(N.ranges + N.extra, prior.covariance, options.expected,
                                                         fixed),
        rms_range=float(np.sqrt(np.mean((r * sigma) ** 2))), variance_factor=float(r @ r / dof), n_returns=n_data,
        kept=rows, n_grazing=n_grazing, n_outliers=n_out, nfev=int(res.nfev), options=options, loo_std_errors=loo,
        loo_rotation=loo_rot, loo_translation=loo_t, profile_rms=prms, rounds=rounds, centre_known=not candidates,
        origin_prior=origin_prior,
    )  # fmt: skip
    checks = placement_checks(
        converged=res.converged,
        rel_grad=_relative_gradient(Af, N.gradient[free], res.fun),
        variance_factor=result.variance_factor,
        dof=dof,
        rotation_se=result.rotation_se,
        translation_se=result.translation_se,
        translation=float(np.linalg.norm(jMs[:3, 3])),
        residuals=r * sigma,
        groups=scan.profile[rows],
        sigma=sigma,
        pose_bias=options.pose_bias,
        kept_fraction=n_data / max(len(scan.ranges), 1),
    )
    if candidates:
        checks.append(ambiguity_check(ambiguity))
    v = verdict.judge(ESTIMATOR, checks, accept_suspect=accept_suspect)
    return dataclasses.replace(result, verdict=v)


def _leave_one_out(
    N: NormalEquations, free: np.ndarray, n: int, n_profiles: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(jackknife SE (9,), rotation (P,), translation (P,))`` of the leave-one-profile-out estimates.

    Each is one Gauss-Newton step from the solution without the profile's rows (the gradient is zero at the
    solution, so the step is ``(H - J_k^T J_k)^-1 J_k^T f_k``): first order in the profile's influence, and
    one ``(9, 9)`` solve per profile instead of a refit of every other return (``n`` returns in all).
    """
    every = bool(np.all(free))
    H = N.information if every else N.information[np.ix_(free, free)]
    Hk = N.profile_information if every else N.profile_information[:, free][:, :, free]
    gk = N.profile_gradient[:, free]
    rot, tr = np.full(n_profiles, np.nan), np.full(n_profiles, np.nan)
    try:  # every profile at once; one that alone determines a parameter is left out one at a time
        D = np.linalg.solve(H - Hk, gk[:, :, None])[:, :, 0]
        ok = np.ones(len(D), dtype=bool)
    except np.linalg.LinAlgError:
        D, ok = np.zeros(gk.shape), np.zeros(len(gk), dtype=bool)
        for i in range(len(gk)):
            try:
                D[i], ok[i] = np.linalg.solve(H - Hk[i], gk[i]), True
            except np.linalg.LinAlgError:
                continue
    dev = np.zeros((int(ok.sum()), 9))
    dev[:, free] = D[ok]
    rot[N.profiles[ok]] = np.linalg.norm(dev[:, 3:6], axis=1)
    tr[N.profiles[ok]] = np.linalg.norm(dev[:, :3], axis=1)
    if len(dev) < 4 or n < 20:
        return np.full(9, np.nan), rot, tr
    return jackknife_se(dev), rot, tr


def _relative_gradient(A: np.ndarray, g: np.ndarray, f: np.ndarray) -> float:
    """:func:`~bushing_pin.verdict.relative_gradient` of normal equations: ``|J_k| = sqrt(A_kk)``, ``g = J^T f``."""
    norms = np.maximum(np.sqrt(np.maximum(np.diag(A), 0.0)), 1e-300)
    return float(np.max(np.abs(g) / (norms * max(float(np.linalg.norm(f)), 1e-300)))) if g.size else 0.0


def _information(ranges: RangeModel, x: np.ndarray, f: np.ndarray, sigma: float, extra) -> np.ndarray:
    """``(9, 9)`` ``J^T J`` of the whitened range rows at ``x`` and the extra rows (``f``: the ranges' residuals)."""
    if fastpath.fast():
        H = ranges.normal(x, f)[1].sum(axis=0) / sigma**2
    else:  # the reference arithmetic: the rows stacked
        J = ranges.jacobian(x) / sigma
        J = J if extra is None else np.vstack([J, extra(x)[1]])
        return J.T @ J
    if extra is not None:
        Je = extra(x)[1]
        H = H + Je.T @ Je
    return H


class _Subsets:
    """The models of some returns of ``every``, the last one kept (the selection often asks for it again)."""

    def __init__(self, every: RangeModel) -> None:
        self.every = every
        self.mask: np.ndarray | None = None
        self.model: RangeModel | None = None

    def of(self, mask: np.ndarray) -> RangeModel:
        """The model of the returns ``mask`` (``(K,)`` bool)."""
        if self.model is None or self.mask is None or not np.array_equal(mask, self.mask):
            self.mask, self.model = mask.copy(), self.every.subset(mask)
        return self.model


def _other_side(candidates, state, ranges, measured, prior, free, options, extra):
    """``(state, chi-square gap)``: the fit from the best start on the other side of the laser plane, if better.

    The gap is the difference of the two whitened costs (``inf``: no distinct alternative); below
    :data:`~bushing_pin.calibration.hand_eye.checks.AMBIGUITY` the data do not tell the two apart.
    """
    res, x, _ = state
    jMs = candidates[0][0]
    X = jMs @ np.array(pin.exp6(pin.Motion(x[:6])).homogeneous)
    for _, (Xa, ca, _, _) in candidates[1:]:
        if np.linalg.norm(pin.log3(X[:3, :3].T @ Xa[:3, :3])) < 0.5:
            continue
        xa = np.zeros(9)
        xa[:6] = pin.log6(pin.SE3(np.linalg.inv(jMs) @ Xa)).vector
        xa[6:] = ca - prior.artefact.centre
        alt = solve_ranges(ranges, measured, prior, xa, free, options, extra)
        Xb = jMs @ np.array(pin.exp6(pin.Motion(alt[1][:6])).homogeneous)
        if np.linalg.norm(pin.log3(X[:3, :3].T @ Xb[:3, :3])) < 0.1:
            return state, np.inf  # it came back to the same placement
        ours, theirs = float(res.fun @ res.fun), float(alt[0].fun @ alt[0].fun)
        return (alt, ours - theirs) if theirs < ours else (state, theirs - ours)
    return state, np.inf


def hand_eye_floor(
    truth: Manipulator,
    artefact: SphereArtefact | Plane,
    scan: ArtefactScan,
    prior: ArtefactPrior,
    options: HandEyeOptions | None = None,
) -> np.ndarray:
    """Cramer-Rao floor ``(9, 9)`` of ``[psi; da]`` at the truth of a simulation (noise-free ranges).

    The Fisher information of the returns of ``scan`` (range noise ``options.sigma`` along the rays),
    evaluated with the true robot's scanner placement and the true artefact, plus the tracker's prior.
    """
    options = options or HandEyeOptions()
    true_prior = ArtefactPrior(artefact, prior.covariance)
    every = RangeModel.of(truth, scan, np.arange(len(scan.ranges)), true_prior)
    t, _, u, n = every.evaluate(np.zeros(9))
    keep = np.isfinite(t) & (np.abs(np.einsum("ij,ij->i", n, u)) >= options.min_cos)
    J = every.subset(keep).jacobian(np.zeros(9))
    info = J.T @ J / options.sigma**2
    info[6:, 6:] += np.linalg.inv(prior.covariance)
    return np.linalg.inv(info)


def placement_error(truth: Manipulator, model: Manipulator, q: np.ndarray, scanner: str) -> np.ndarray:
    """``(6,)`` the model's scanner placement error at ``q``: ``log6(oMs_true^-1 oMs_model)`` (m, rad; scanner axes)."""
    return np.array(pin.log6(truth.frame_placement(q, scanner).inverse() * model.frame_placement(q, scanner)).vector)


__all__ = [
    "EXPECTED_MOUNT_ERROR",
    "PSI_NAMES",
    "ArtefactScan",
    "HandEyeIdentifiability",
    "HandEyeOptions",
    "HandEyeResult",
    "RangeModel",
    "determined",
    "fit_scanner",
    "hand_eye_floor",
    "hand_eye_identifiability",
    "marginal_information",
    "placement_error",
    "scanner_placements",
    "simulate_artefact_scan",
]
