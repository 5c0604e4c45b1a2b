"""Compiled loops of the hand-eye's simulated scan of a sphere and of a scan's validation.

:func:`fan_returns` is the simulation of :func:`~bushing_pin.calibration.hand_eye.measurement.simulate_artefact_scan`
for a sphere, every profile's fan in one pass: the centre is moved into the profile's scanner frame once,
``c_k = R_k^T (c - p_k)``; a ray ``u`` of the fan meets the sphere at ``t = -b - sqrt(b^2 - (|c_k|^2 - r^2))``
with ``b = -(c_k . u)`` where the discriminant is ``>= 0`` and ``t > 0`` (the first hit; else a miss); a hit
within the profiler's window ``[min_range, max_range]`` (and not dropped) is a return, measured at
``t + sigma z`` (``z`` the generator's standard normal draw of that ray, drawn by the caller in the loop's
order). :func:`scan_summary` gathers, in one pass, what
:class:`~bushing_pin.calibration.hand_eye.measurement.ArtefactScan` checks of its returns.

Every operation happens in the order written (no ``fastmath``): the answers do not depend on the CPU.
"""

from __future__ import annotations

import math

import numpy as np

from bushing_pin.jit import kernel


@kernel
def fan_returns(
    R: np.ndarray,
    p: np.ndarray,
    rays: np.ndarray,
    centre: np.ndarray,
    radius: float,
    min_range: float,
    max_range: float,
    z: np.ndarray,
    sigma: float,
    kept: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The returns of a fan of rays on a sphere from every profile's scanner placement (module docstring).

    Args:
        R: ``(P, 3, 3)`` the scanner's rotation at every profile.
        p: ``(P, 3)`` its origin (m).
        rays: ``(n, 3)`` the fan's unit rays in the scanner frame.
        centre: ``(3,)`` the sphere's centre (m).
        radius: its radius (m).
        min_range: the profiler's window, nearest range (m).
        max_range: farthest range (m).
        z: ``(P n,)`` standard normal draws, profile by profile, ray by ray.
        sigma: the range noise (m).
        kept: ``(P n,)`` bool, the rays not dropped, or ``(0,)``: none dropped.

    Returns:
        ``(profile (K,) int64, ray (K,) int64, exact (K,), measured (K,))`` of the returns in profile order
        (the ray's index in the fan; ranges in m).
    """
    P, n = R.shape[0], rays.shape[0]
    profile = np.empty(P * n, dtype=np.int64)
    ray = np.empty(P * n, dtype=np.int64)
    exact = np.empty(P * n)
    measured = np.empty(P * n)
    drop = len(kept) == P * n
    K = 0
    for k in range(P):
        d0, d1, d2 = centre[0] - p[k, 0], centre[1] - p[k, 1], centre[2] - p[k, 2]
        c0 = R[k, 0, 0] * d0 + R[k, 1, 0] * d1 + R[k, 2, 0] * d2
        c1 = R[k, 0, 1] * d0 + R[k, 1, 1] * d1 + R[k, 2, 1] * d2
        c2 = R[k, 0, 2] * d0 + R[k, 1, 2] * d1 + R[k, 2, 2] * d2
        cc = (c0 * c0 + c1 * c1 + c2 * c2) - radius * radius
        for j in range(n):
            b = -(c0 * rays[j, 0] + c1 * rays[j, 1] + c2 * rays[j, 2])
            disc = b * b - cc
            if not disc >= 0.0:
                continue
            t = -b - math.sqrt(disc)
            i = k * n + j
            if t > 0.0 and t >= min_range and t <= max_range and (not drop or kept[i]):
                profile[K] = k
                ray[K] = j
                exact[K] = t
                measured[K] = t + z[i] * sigma
                K += 1
    return profile[:K].copy(), ray[:K].copy(), exact[:K].copy(), measured[:K].copy()


@kernel
def scan_summary(profile: np.ndarray, rays: np.ndarray, ranges: np.ndarray) -> tuple[int, int, bool, int, float, bool]:
    """What a scan's validation needs of its returns, in one pass.

    Args:
        profile: ``(K,)`` int64 profile of every return.
        rays: ``(K, 3)`` ray directions.
        ranges: ``(K,)`` measured ranges (m).

    Returns:
        ``(smallest profile, largest profile, every range finite and > 0 and every ray finite, the shortest
        ray's index, its length, every ray of length exactly 1)``; ``(0, -1, True, -1, inf, True)`` without
        returns. A ray's length is ``sqrt(x^2 + y^2 + z^2)``.
    """
    K = len(profile)
    lo, hi = 0, -1
    if K:
        lo, hi = profile[0], profile[0]
    finite = True
    unit = True
    shortest, length = -1, np.inf
    for i in range(K):
        k = profile[i]
        lo = min(lo, k)
        hi = max(hi, k)
        x, y, z, r = rays[i, 0], rays[i, 1], rays[i, 2], ranges[i]
        if not (math.isfinite(r) and r > 0.0 and math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            finite = False
        norm = math.sqrt(x * x + y * y + z * z)
        if norm != 1.0:
            unit = False
        if norm < length:
            shortest, length = i, norm
    return lo, hi, finite, shortest, length, unit
