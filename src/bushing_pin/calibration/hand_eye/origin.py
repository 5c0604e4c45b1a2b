"""Fuse what is known: the scanner's origin as the position campaign measured it, a prior of the hand-eye.

A position campaign with a reflector on the scanner (marker ``lower_scanner``) identifies where the
scanner's origin is at every configuration to about the tracker's precision (0.02-0.03 mm); the hand-eye
alone knows it to about 0.2 mm. Rather than replace the first by the second, the hand-eye takes the
calibration's estimate (the calibrated model's scanner origin: a zero shift) and its covariance as a
prior on the placement's translation:

    L^-1 (t(psi) - shift),   t(psi) = exp6(psi)[:3, 3] (the origin's shift in the model's scanner frame),
    L L^T = C_o = mean_k R_k^T G_k C G_k^T R_k,

``C`` the calibration's covariance of its parameters, ``G_k`` the Jacobian of the marker's position at the
hand-eye's configuration ``q_k`` (world), ``R_k`` the scanner's rotation there. It is the mean of the
per-profile covariances, not the covariance of their mean: the part of the error that varies with the
configuration, which one constant correction cannot follow, is counted in. A tracker-measured artefact
keeps its own prior (:class:`~bushing_pin.calibration.hand_eye.artefact.ArtefactPrior`); nothing the tracker
measured is thrown away.

Two sources: :func:`from_calibration` (the identification in memory: the demo, the pipeline) and
:func:`from_report` (``calibrate fit --report``'s JSON, which carries the parameters' names and their
covariance, with the calibrated URDF: ``calibrate scanner fit --origin-prior``).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from bushing_pin import fastpath
from bushing_pin.calibration.hand_eye.kernel import twist
from bushing_pin.errors import InvalidParameter, MalformedFile
from bushing_pin.model import Manipulator

if TYPE_CHECKING:
    from bushing_pin.calibration.identification.chain import Chain
    from bushing_pin.calibration.identification.identify import CalibrationResult


@dataclass(frozen=True)
class OriginPrior:
    """What a position campaign knows of the scanner's origin, in the model's scanner frame (SI).

    Attributes:
        covariance: ``(3, 3)`` covariance of the origin's shift from the model's placement (m^2, scanner axes).
        shift: ``(3,)`` the expected shift (m; zero: the calibrated model's origin is the estimate).
        source: where it comes from (for reports).
    """

    covariance: np.ndarray
    shift: np.ndarray = field(default_factory=lambda: np.zeros(3))
    source: str = "calibration"

    def __post_init__(self) -> None:
        C = np.asarray(self.covariance, dtype=float)
        s = np.asarray(self.shift, dtype=float)
        if C.shape != (3, 3) or not np.all(np.isfinite(C)) or s.shape != (3,) or not np.all(np.isfinite(s)):
            raise InvalidParameter(f"origin prior: needs a finite (3, 3) covariance and (3,) shift, got {C.shape}")
        C = 0.5 * (C + C.T)
        if np.linalg.eigvalsh(C).min() <= 0:
            raise InvalidParameter("origin prior: the covariance must be positive definite (m^2)")
        object.__setattr__(self, "covariance", C)
        object.__setattr__(self, "shift", s)

    @property
    def se(self) -> float:
        """RMS standard error of the origin (m): ``sqrt(tr C)``."""
        return float(np.sqrt(np.trace(self.covariance)))

    @functools.cached_property
    def whitening(self) -> np.ndarray:
        """``(3, 3)`` ``L^-1`` of ``C_o = L L^T`` (1/m)."""
        return np.linalg.inv(np.linalg.cholesky(self.covariance))

    def rows(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(whitened residual (3,), its Jacobian (3, len(x)))`` at ``x = [psi; ...]`` (module docstring).

        The fast path takes ``exp6`` and ``Jexp6`` from the sphere kernel's
        :func:`~bushing_pin.calibration.hand_eye.kernel.twist` (the solver evaluates both at the same ``psi``).
        """
        L = self.whitening
        if fastpath.fast():
            ER, Et, Je, _ = twist(x[:6])
            J = np.zeros((3, len(x)))
            J[:, :6] = L @ ER @ Je[:3]
            return L @ (Et - self.shift), J
        E = np.array(pin.exp6(pin.Motion(x[:6])).homogeneous)
        J = np.zeros((3, len(x)))
        # exp6(psi + d) = exp6(psi) exp6(Jexp6 d): the translation moves by R(psi) (Jexp6 d)[:3]
        J[:, :6] = L @ E[:3, :3] @ np.array(pin.Jexp6(pin.Motion(x[:6])))[:3]
        return L @ (E[:3, 3] - self.shift), J

    def to_dict(self) -> dict[str, object]:
        """JSON-ready (SI)."""
        return {
            "source": self.source,
            "shift_m": self.shift.tolist(),
            "covariance_m2": self.covariance.tolist(),
            "se_m": self.se,
        }


def _in_scanner_frame(model: Manipulator, Q: np.ndarray, scanner: str, G: np.ndarray, C: np.ndarray) -> np.ndarray:
    """``mean_k R_k^T G_k C G_k^T R_k`` over the configurations ``Q`` (``G``: ``(P, 3, m)``, m per parameter).

    The rotations from one private workspace, the Jacobians turned into the scanner's axes first
    (``H_k = R_k^T G_k``), then one product with ``C`` and one contraction over the profiles and parameters:
    the sum of :func:`_in_scanner_frame_reference` in another order (equal to rounding).
    """
    if not fastpath.fast():
        return _in_scanner_frame_reference(model, Q, scanner, G, C)
    R = _frame_rotations(model, Q, scanner)
    H = np.matmul(R.transpose(0, 2, 1), G)  # (P, 3, m)
    HC = (H.reshape(-1, H.shape[2]) @ C).reshape(H.shape)
    return np.tensordot(HC, H, axes=([0, 2], [0, 2])) / len(H)


def _frame_rotations(model: Manipulator, Q: np.ndarray, frame: str) -> np.ndarray:
    """``(P, 3, 3)`` the rotation of ``frame`` at each configuration of ``Q`` ``(P, nq)`` (base axes).

    One private workspace (:meth:`~bushing_pin.model.Manipulator.kinematics`), one forward pass per row.

    Raises:
        InvalidParameter: ``Q`` is not ``(P, nq)`` or not finite.
    """
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    if Q.ndim != 2 or Q.shape[1] != model.nq or not np.all(np.isfinite(Q)):
        raise InvalidParameter(f"configurations must be a finite (P, {model.nq}) array, got shape {Q.shape}")
    fid = model.frame_id(frame)
    kin = model.kinematics()
    return np.array([kin.placement(q, fid).rotation for q in Q])


def _in_scanner_frame_reference(
    model: Manipulator, Q: np.ndarray, scanner: str, G: np.ndarray, C: np.ndarray
) -> np.ndarray:
    """:func:`_in_scanner_frame` profile by profile (the reference arithmetic)."""
    Cw = np.einsum("kam,mn,kbn->kab", G, C, G)
    R = np.array([model.frame_placement(q, scanner).rotation for q in np.atleast_2d(Q)])
    return np.mean(np.einsum("kia,kab,kbj->kij", R.transpose(0, 2, 1), Cw, R), axis=0)


def from_calibration(
    chain: Chain, result: CalibrationResult, model: Manipulator, Q: np.ndarray, scanner: str
) -> OriginPrior:
    """The prior from an identification in memory (the nominal chain and its result).

    Args:
        chain: the calibration's :class:`~bushing_pin.calibration.identification.chain.Chain` (its markers include
            ``scanner``).
        result: its :class:`~bushing_pin.calibration.identification.identify.CalibrationResult`.
        model: the calibrated model the hand-eye corrects (for the scanner's rotation at ``Q``).
        Q: ``(P, nq)`` the hand-eye's configurations (m, rad).
        scanner: the scanner frame (its reflector a marker of the campaign).

    Raises:
        InvalidParameter: the campaign did not measure the scanner's reflector.
    """
    from bushing_pin.calibration.identification.validate import held_out_jacobian

    if scanner not in chain.marker_names:
        raise InvalidParameter(
            f"the calibration did not measure a reflector on {scanner!r} (markers: {', '.join(chain.marker_names)})"
        )
    Q = np.atleast_2d(Q)
    m = chain.marker_index(scanner)
    G = held_out_jacobian(chain, result, Q, marker=np.full(len(Q), m), config=np.arange(len(Q)))
    return OriginPrior(_in_scanner_frame(model, Q, scanner, G, result.covariance), source="calibration")


def from_report(
    report: Mapping[str, object], model: Manipulator, Q: np.ndarray, scanner: str, where: str = ""
) -> OriginPrior:
    """The prior from ``calibrate fit --report``'s JSON and the calibrated model (its URDF).

    The report carries the estimated parameters' names and their covariance; their Jacobian is taken on the
    calibrated model itself at zero error (the same parameters to first order: every error is a small
    increment of a joint placement, offset, the base or a marker).

    Args:
        report: the calibration report (``markers``, ``parameters``, ``covariance``).
        model: the calibrated model (the hand-eye's ``--urdf``).
        Q: ``(P, nq)`` the hand-eye's configurations.
        scanner: the scanner frame.
        where: the report's file name (for messages).

    Raises:
        MalformedFile: the report lacks the parameters or their covariance, or they do not fit.
        InvalidParameter: the campaign did not measure the scanner's reflector.
    """
    from bushing_pin.calibration.identification.chain import Chain
    from bushing_pin.calibration.identification.validate import observation_jacobian

    label = where or "calibration report"
    markers, params, cov = report.get("markers"), report.get("parameters"), report.get("covariance")
    if not isinstance(markers, list) or not isinstance(params, list) or not isinstance(cov, list):
        raise MalformedFile(f"{label}: expected calibrate fit's report (markers, parameters, covariance)")
    if scanner not in markers:
        raise InvalidParameter(
            f"{label}: the calibration did not measure a reflector on {scanner!r} (markers: "
            f"{', '.join(str(m) for m in markers[:6])}); there is no origin to fuse"
        )
    names = [str(p.get("name")) if isinstance(p, dict) else "" for p in params]
    try:
        C = np.array(cov, dtype=float)
    except (TypeError, ValueError):
        raise MalformedFile(f"{label}: covariance is not a matrix of numbers") from None
    if C.shape != (len(names), len(names)) or not np.all(np.isfinite(C)):
        raise MalformedFile(f"{label}: covariance has shape {C.shape}, expected ({len(names)}, {len(names)})")
    chain = Chain.from_manipulator(model, [scanner])
    layout = chain.layout("position")
    index = {n: i for i, n in enumerate(layout.names)}
    cols = [i for i, n in enumerate(names) if n in index]  # parameters that do not move the scanner: no column
    Q = np.atleast_2d(Q)
    G = np.zeros((len(Q), 3, len(names)))
    G[:, :, cols] = observation_jacobian(
        chain, layout, layout.zeros(), np.array([index[names[i]] for i in cols], dtype=int), Q
    )
    return OriginPrior(_in_scanner_frame(model, Q, scanner, G, C), source=label)
