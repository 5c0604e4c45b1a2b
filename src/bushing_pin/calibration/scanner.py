"""Profiler hand-eye calibration: the scanner's placement on its link from scans of a reference artefact.

The bushing axis is computed through the model's scanner placement (``lower_scanner`` or
``upper_scanner``): a 1 mrad mounting error moves the fitted axis by about 0.5 mm at the
scanning distance. A reflector on the scanner (a position campaign) gives its origin but not
its orientation, so the placement ``jMs`` of the scanner frame on its parent joint is estimated
from profiles of an artefact that the laser tracker measured (:mod:`~bushing_pin.calibration.artefact`:
a sphere on a stand, or a plane), taken from several arm configurations (:mod:`.scanner_stations`).

Model. At profile ``k`` (configuration ``q_k``) the model believes the scanner is at
``oMs_k(psi) = oMs0_k exp6(psi)``, ``oMs0_k`` its current placement (the calibrated URDF's) and
``psi = [v; w]`` (m, rad) the correction in the scanner frame. Ray ``i`` leaves the scanner's origin
along the known fan direction ``u_i`` (scanner frame); the profiler measures its range ``r_i``. The
unknowns are ``psi`` (6) and the artefact's parameters ``a`` (3), with the tracker's measurement as a
Gaussian prior; the residuals are

    (r_i - t(oMs_k(psi), u_i; a)) / sigma      and      L^-1 (a - a_tracker),   cov(a_tracker) = L L^T,

``t`` the exact ray-artefact range (the maximum-likelihood residual for range noise). Their Jacobian
is analytic (:func:`~bushing_pin.calibration.artefact.range_derivatives` composed with the scanner
twist and ``Jexp6``; tested against central differences). Solver: Levenberg-Marquardt (:func:`_solve`);
returns whose whitened residual exceeds ``outlier_threshold`` are dropped and the fit repeated once.
Rays that graze the artefact (``|cos i| < min_cos`` at the start) are left out: their range is
ill-conditioned and a small placement change makes them miss.

Covariance ``(J^T J)^-1`` (ranges and prior); it is the Cramer-Rao floor of this problem at the
estimate (:func:`hand_eye_floor` evaluates it at the truth of a simulation). Identifiability
(:mod:`.scanner_observability`): the information of ``psi`` with the artefact marginalised, its rank
and each parameter's standard error against the expected mounting error; a parameter the artefact
and the poses do not determine is kept at the model's value and named (one station of a sphere
leaves the rotation about the sweep axis through it free).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from bushing_pin.calibration._blas import single_blas_thread
from bushing_pin.calibration.artefact import ArtefactPrior, Plane, Sphere
from bushing_pin.calibration.scanner_model import (
    ArtefactScan,
    RangeModel,
    scanner_placements,
    simulate_artefact_scan,
)
from bushing_pin.calibration.scanner_observability import (
    EXPECTED_MOUNT_ERROR,
    PSI_NAMES,
    HandEyeIdentifiability,
    determined,
    identifiability,
    marginal_information,
)
from bushing_pin.errors import ConvergenceError, DegenerateInput, InvalidParameter
from bushing_pin.model import Manipulator


def _cholesky_inverse(C: np.ndarray) -> np.ndarray:
    return np.linalg.inv(np.linalg.cholesky(C))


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
    """

    sigma: float = 2e-4
    min_cos: float = 0.4
    outlier_threshold: float = 5.0
    expected: tuple[float, float] = EXPECTED_MOUNT_ERROR
    max_nfev: int = 200
    tol: float = 1e-12

    def __post_init__(self) -> None:
        if not (np.isfinite(self.sigma) and self.sigma > 0):
            raise InvalidParameter(f"range sigma = {self.sigma!r} m must be > 0")
        if not 0.0 <= self.min_cos < 1.0:
            raise InvalidParameter(f"min_cos = {self.min_cos!r} must be in [0, 1)")
        if not self.outlier_threshold > 2:
            raise InvalidParameter(f"outlier_threshold = {self.outlier_threshold!r} must be > 2 (sigmas)")


@dataclass(frozen=True)
class HandEyeResult:
    """The identified scanner placement and its uncertainty (SI).

    Attributes:
        scanner: the scanner frame.
        psi: ``(6,)`` correction ``[t (m); r (rad)]`` in the scanner frame, applied on the right of the
            model's placement.
        placement: ``(4, 4)`` the new placement ``jMs`` of the scanner frame on its parent joint.
        artefact: the artefact as estimated (W).
        covariance: ``(9, 9)`` covariance of ``[psi; da]`` (ranges and the tracker's prior).
        identifiability: what the scans and the tracker's prior determine (at the estimate).
        rms_range: RMS range residual of the kept returns (m).
        variance_factor: reduced chi-square of the kept range residuals (about 1 if ``sigma`` is right).
        n_returns: returns kept.
        kept: ``(n_returns,)`` their indices among the scan's returns.
        n_grazing: returns left out as grazing.
        n_outliers: returns dropped as outliers.
        nfev: solver function evaluations.
    """

    scanner: str
    psi: np.ndarray
    placement: np.ndarray
    artefact: Sphere | Plane
    covariance: np.ndarray
    identifiability: HandEyeIdentifiability
    rms_range: float
    variance_factor: float
    n_returns: int
    kept: np.ndarray
    n_grazing: int
    n_outliers: int
    nfev: int
    options: HandEyeOptions = field(default_factory=HandEyeOptions)

    @property
    def psi_covariance(self) -> np.ndarray:
        """``(6, 6)`` covariance of ``psi`` (m^2, rad^2)."""
        return self.covariance[:6, :6]

    @property
    def std_errors(self) -> np.ndarray:
        """``(6,)`` standard errors of ``psi`` (m, rad)."""
        return np.sqrt(np.diag(self.psi_covariance))

    @property
    def translation_se(self) -> float:
        """RMS standard error of the placement's translation (m): ``sqrt(tr C_tt)``."""
        return float(np.sqrt(np.trace(self.covariance[:3, :3])))

    @property
    def rotation_se(self) -> float:
        """RMS standard error of the placement's rotation (rad): ``sqrt(tr C_rr)``."""
        return float(np.sqrt(np.trace(self.covariance[3:6, 3:6])))

    def to_dict(self) -> dict[str, object]:
        """JSON-ready report (SI)."""
        return {
            "scanner": self.scanner,
            "correction": dict(zip(PSI_NAMES, self.psi.tolist())),
            "std_errors": dict(zip(PSI_NAMES, self.std_errors.tolist())),
            "translation_se_m": self.translation_se,
            "rotation_se_rad": self.rotation_se,
            "placement_on_parent_joint": self.placement.tolist(),
            "artefact": self.artefact.to_dict(),
            "identifiability": self.identifiability.to_dict(),
            "rms_range_m": self.rms_range,
            "variance_factor": self.variance_factor,
            "returns": self.n_returns,
            "grazing_dropped": self.n_grazing,
            "outliers_dropped": self.n_outliers,
            "nfev": self.nfev,
            "sigma_m": self.options.sigma,
        }


@dataclass(frozen=True)
class _Solution:
    """What :func:`_solve` stopped at: residuals, function evaluations, whether a stopping rule held, why."""

    fun: np.ndarray
    nfev: int
    converged: bool
    message: str


def _solve(
    ranges: RangeModel,
    measured: np.ndarray,
    prior: ArtefactPrior,
    x0: np.ndarray,
    free: np.ndarray,
    options: HandEyeOptions,
) -> tuple[_Solution, np.ndarray, np.ndarray]:
    """Levenberg-Marquardt over ``x[free]`` on the whitened range residuals and the prior rows.

    Marquardt's scaling (the normal matrix's diagonal), the damping divided by 3 after a step that lowers
    the cost and multiplied by 4 until one does; stopping rule (MINPACK's, at ``options.tol``): the step
    below ``tol`` of the parameters' scale and the relative cost change below ``tol``, or the relative
    gradient below ``tol``. A 9-parameter problem with a start within millimetres converges in 3-5
    Gauss-Newton-like steps; each needs one Jacobian.

    Returns ``(solution, x, J)``: the full ``(9,)`` solution and the ``(n + 3, 9)`` Jacobian there.
    """
    Linv = _cholesky_inverse(prior.covariance)
    sigma = options.sigma
    Jp = np.zeros((3, 9))
    Jp[:, 6:] = Linv
    scale = np.concatenate([[1e-3] * 3, [1e-3] * 3, np.sqrt(np.diag(prior.covariance))])

    def residual(x: np.ndarray) -> np.ndarray:
        return np.concatenate([(measured - ranges.ranges(x)) / sigma, Linv @ x[6:]])

    def jacobian(x: np.ndarray) -> np.ndarray:
        return np.vstack([-ranges.jacobian(x) / sigma, Jp])

    x = x0.copy()
    r = residual(x)
    cost = float(r @ r)
    nfev, lam = 1, 1e-3
    message, converged = f"no convergence within {options.max_nfev} evaluations", False
    J = jacobian(x)
    while nfev < options.max_nfev:
        Jf = J[:, free]
        A, g = Jf.T @ Jf, Jf.T @ r
        d = np.maximum(np.diag(A), 1e-300)
        if np.max(np.abs(g) / np.sqrt(d * max(cost, 1e-300))) <= options.tol:
            message, converged = "relative gradient below tol", True
            break
        while nfev < options.max_nfev:
            step = -np.linalg.solve(A + lam * np.diag(d), g)
            trial = x.copy()
            trial[free] += step
            r2 = residual(trial)
            nfev += 1
            cost2 = float(r2 @ r2)
            if cost2 <= cost:
                break
            lam *= 4.0
        else:
            break
        small = np.all(np.abs(step) <= options.tol * scale[free] + 1e-15)
        flat = cost - cost2 <= options.tol * cost
        x, r, cost = trial, r2, cost2
        lam = max(lam / 3.0, 1e-12)
        J = jacobian(x)
        if small or (flat and lam <= 1e-3):
            message, converged = "step and cost change below tol", True
            break
    return _Solution(r, nfev, converged, message), x, J


def fit_scanner(
    model: Manipulator,
    scan: ArtefactScan,
    prior: ArtefactPrior,
    options: HandEyeOptions | None = None,
    *,
    returns: np.ndarray | None = None,
) -> HandEyeResult:
    """Identify the scanner's placement on its link from artefact profiles (module docstring).

    Args:
        model: the belief's robot (calibrated), rooted at the tracker frame W.
        scan: the artefact profiles and their commanded configurations.
        prior: the artefact as the tracker measured it (W).
        options: noise and solver options.
        returns: indices of the returns to fit, as they are (no grazing or outlier selection; e.g. a
            previous fit's ``kept``, to compare two fits on the same data); default: selected here.

    Raises:
        DegenerateInput: too few returns, or the scans do not determine all six parameters (the message
            names what is not excited).
        ConvergenceError: the solver stopped without converging.
    """
    options = options or HandEyeOptions()
    with single_blas_thread():
        every = RangeModel.of(model, scan, np.arange(len(scan.ranges)), prior)
        x0 = np.zeros(9)
        t, _, u, n = every.evaluate(x0)
        cos = np.abs(np.einsum("ij,ij->i", n, u))
        seen = np.isfinite(t) & (cos >= options.min_cos)
        if returns is not None:
            seen = np.zeros(len(t), dtype=bool)
            seen[np.asarray(returns, dtype=int)] = True
        rows = np.flatnonzero(seen)
        n_grazing = len(t) - len(rows)
        if len(rows) < 20:
            raise DegenerateInput(
                f"only {len(rows)} of {len(t)} returns see the artefact at |cos i| >= {options.min_cos}; "
                "check the artefact's measured position and the configurations"
            )
        ranges = every.subset(rows)
        fixed, _ = determined(ranges.jacobian(x0) / options.sigma, prior.covariance, options.expected)
        free = np.concatenate([~fixed, np.ones(3, dtype=bool)])
        res, x, J = _solve(ranges, scan.ranges[rows], prior, x0, free, options)
        bad = np.abs(res.fun[: len(rows)]) > options.outlier_threshold
        n_out = int(bad.sum()) if bad.sum() < len(rows) // 2 and returns is None else 0
        if n_out:
            rows, ranges = rows[~bad], ranges.subset(~bad)
            res, x, J = _solve(ranges, scan.ranges[rows], prior, x, free, options)
    if not res.converged:
        raise ConvergenceError(f"hand-eye fit did not converge after {res.nfev} evaluations: {res.message}")
    n_data = len(rows)
    cov = np.zeros((9, 9))
    Jf = J[:, free]
    cov[np.ix_(free, free)] = np.linalg.inv(Jf.T @ Jf)
    scale = np.array([options.expected[0]] * 3 + [options.expected[1]] * 3)
    for i in np.flatnonzero(~free):  # not estimated: the expected mounting error is all that is known
        cov[i, i] = scale[i] ** 2
    r = res.fun[:n_data]
    jMs = np.array(model.model.frames[model.frame_id(scan.scanner)].placement.homogeneous) @ np.array(
        pin.exp6(pin.Motion(x[:6])).homogeneous
    )
    return HandEyeResult(
        scanner=scan.scanner,
        psi=x[:6].copy(),
        placement=jMs,
        artefact=prior.artefact.moved(x[6:]),
        covariance=cov,
        identifiability=identifiability(J[:n_data], prior.covariance, options.expected, fixed),
        rms_range=float(np.sqrt(np.mean((r * options.sigma) ** 2))),
        variance_factor=float(r @ r / max(n_data - 9, 1)),
        n_returns=n_data,
        kept=rows,
        n_grazing=n_grazing,
        n_outliers=n_out,
        nfev=int(res.nfev),
        options=options,
    )


def hand_eye_floor(
    truth: Manipulator,
    artefact: Sphere | Plane,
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
    "identifiability",
    "marginal_information",
    "placement_error",
    "scanner_placements",
    "simulate_artefact_scan",
]
