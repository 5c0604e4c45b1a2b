"""Weighted residuals of a campaign and their analytic Jacobian.

Residuals are model minus measurement, divided by the measurement's standard
deviation (so they are unitless and mix metres and radians consistently):

* position: ``(p(q) - y) / sigma`` (3 per observation of a marker);
* pose: the position rows and ``log3(R(q) R_meas^T) / sigma_rot`` (3 more; the
  rotation error in W); its Jacobian is ``Jlog3(E) E^T w`` with ``E = R R_meas^T``;
* distance: ``(|p(q_j) - p(q_i)| - d_ij) / sigma`` with Jacobian
  ``u^T (dp_j - dp_i) / sigma``, ``u`` the unit vector from i to j (Eq. 39-41).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, overload

import numpy as np
import pinocchio as pin

from bushing_pin.calibration.identification.campaign import Campaign
from bushing_pin.calibration.identification.chain import Chain, JacobianPrediction
from bushing_pin.calibration.identification.params import ParameterLayout
from bushing_pin.errors import InvalidParameter


@dataclass(frozen=True)
class Noise:
    """Measurement standard deviations.

    Attributes:
        sigma: per-axis position noise, and the distance noise (m).
        sigma_rot: per-axis orientation noise of pose measurements (rad).
    """

    sigma: float = 5e-5
    sigma_rot: float = 1e-4

    def __post_init__(self) -> None:
        for name in ("sigma", "sigma_rot"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InvalidParameter(f"{name} must be > 0, got {value!r}")

    def to_dict(self) -> dict[str, float]:
        """JSON-ready (SI)."""
        return {"sigma_m": self.sigma, "sigma_rot_rad": self.sigma_rot}


def quat_to_matrix(quats: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions ``(N, 4)`` ``(qx, qy, qz, qw)``, shape ``(N, 3, 3)``."""
    x, y, z, w = (quats[:, i] for i in range(4))
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(N, 4)`` ``(qx, qy, qz, qw)`` with ``qw >= 0`` of rotations ``(N, 3, 3)``."""
    out = np.array([pin.Quaternion(np.asarray(r)).coeffs() for r in R]).reshape(-1, 4)
    out[out[:, 3] < 0] *= -1.0
    return out


def rows_per_measurement(measurement: str) -> int:
    """Residual rows per measurement: 3 (position), 6 (pose), 1 (distance)."""
    return {"position": 3, "pose": 6, "distance": 1}[measurement]


def marker_rows(chain: Chain, campaign: Campaign) -> np.ndarray:
    """``(K,)`` chain marker index of every observation of ``campaign``.

    Raises:
        InvalidParameter: the campaign measures markers the chain does not have, or misses some of them.
    """
    names = chain.marker_names
    if set(campaign.markers) != set(names):
        raise InvalidParameter(
            f"the campaign measures markers {', '.join(campaign.markers)}; the chain has "
            f"{', '.join(names)} (they must be the same)"
        )
    remap = np.array([names.index(m) for m in campaign.markers], dtype=int)
    return remap[campaign.marker]


@overload
def residuals(
    chain: Chain,
    layout: ParameterLayout,
    x: np.ndarray,
    campaign: Campaign,
    noise: Noise,
    jacobian: Literal[True] = True,
) -> tuple[np.ndarray, np.ndarray]: ...
@overload
def residuals(
    chain: Chain, layout: ParameterLayout, x: np.ndarray, campaign: Campaign, noise: Noise, jacobian: Literal[False]
) -> tuple[np.ndarray, None]: ...
def residuals(
    chain: Chain, layout: ParameterLayout, x: np.ndarray, campaign: Campaign, noise: Noise, jacobian: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    """Weighted residuals ``(M,)`` and Jacobian ``(M, size)`` w.r.t. the full parameter vector.

    Rows are grouped per observation (3, 6 or 1 rows each, see :func:`rows_per_measurement`), in the
    campaign's observation order.
    """
    mk = marker_rows(chain, campaign)
    if campaign.measurement != "pose":
        return _point_residuals(chain, layout, x, campaign, noise, mk, jacobian)
    pred = chain.predict(x, campaign.Q, layout, jacobian=jacobian)
    c = campaign.config
    assert c is not None and campaign.points is not None
    r_p = (pred.p[c, mk] - campaign.points) / noise.sigma
    assert campaign.quats is not None
    Rm = pred.R[c, mk]
    E = Rm @ np.swapaxes(quat_to_matrix(campaign.quats), 1, 2)
    e = np.array([pin.log3(Ek) for Ek in E]).reshape(-1, 3)
    r = np.concatenate([r_p, e / noise.sigma_rot], axis=1).reshape(-1)
    if not jacobian:
        return r, None
    assert isinstance(pred, JacobianPrediction)
    L = np.array([pin.Jlog3(Ek) for Ek in E]).reshape(-1, 3, 3) @ np.swapaxes(E, 1, 2)
    J = np.concatenate([pred.J_point[c, mk] / noise.sigma, L @ pred.J_rot[c, mk] / noise.sigma_rot], axis=1)
    return r, J.reshape(-1, layout.size)


def _in_order(config: np.ndarray, mk: np.ndarray, shape: tuple[int, ...]) -> bool:
    """Whether observation ``k`` is marker ``k % M`` at configuration ``k // M`` (``shape = (N, M)``)."""
    N, M = shape
    k = np.arange(config.size)
    return config.size == N * M and bool(np.all(config == k // M) and np.all(mk == k % M))


def _point_residuals(
    chain: Chain,
    layout: ParameterLayout,
    x: np.ndarray,
    campaign: Campaign,
    noise: Noise,
    mk: np.ndarray,
    jacobian: bool,
) -> tuple[np.ndarray, np.ndarray | None]:
    """:func:`residuals` of position and distance campaigns: the points and their Jacobian only."""
    if jacobian:
        p, J_point = chain.point_jacobian(x, campaign.Q, layout)
    else:
        p, J_point = chain.predict(x, campaign.Q, layout, jacobian=False).p, None
    if campaign.measurement == "distance":
        assert campaign.pairs is not None and campaign.distances is not None
        i, j = campaign.pairs[:, 0], campaign.pairs[:, 1]
        diff = p[j, mk] - p[i, mk]
        dist = np.linalg.norm(diff, axis=1)
        r = (dist - campaign.distances) / noise.sigma
        if not jacobian:
            return r, None
        assert J_point is not None
        u = diff / dist[:, None]
        J = np.einsum("ka,kam->km", u, J_point[j, mk] - J_point[i, mk]) / noise.sigma
        return r, J
    c = campaign.config
    assert c is not None and campaign.points is not None
    ordered = _in_order(c, mk, p.shape[:2])  # every marker at every configuration: views, not copies
    r_p = ((p.reshape(-1, 3) if ordered else p[c, mk]) - campaign.points) / noise.sigma
    if J_point is None:
        return r_p.reshape(-1), None
    J = J_point.reshape(-1, layout.size) if ordered else J_point[c, mk].reshape(-1, layout.size)
    return r_p.reshape(-1), J / noise.sigma
