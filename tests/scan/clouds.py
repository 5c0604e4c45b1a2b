"""Synthetic partial-arc clouds as a line profiler sees a cylinder: profiles, noise, outliers.

One generator for the cylinder tests that sweep the well-posed space (issue 20): random axis,
radius, arc, noise, outlier fraction, profile count, length and view direction. Seeded by the caller.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Cloud:
    """A synthetic cloud and its truth (m)."""

    points: np.ndarray
    point: np.ndarray
    direction: np.ndarray
    radius: float
    outliers: np.ndarray


def random_unit(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random unit vector."""
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def profiler_cloud(
    rng: np.random.Generator,
    *,
    radius: float = 0.18,
    arc_deg: float = 110.0,
    noise: float = 0.0005,
    outliers: float = 0.02,
    profiles: int = 15,
    length: float = 2.0,
    per_profile: int = 200,
    tilt_deg: float = 0.0,
    direction: np.ndarray | None = None,
    centre: np.ndarray | None = None,
) -> Cloud:
    """Profiles of a cylinder seen from one side, with normal noise and gross outliers.

    Each of ``profiles`` profiles (evenly over ``length`` along the axis) covers ``arc_deg`` of the
    circumference around a random view azimuth; its plane is tilted by ``tilt_deg`` from the
    cross-section (the view direction not normal to the axis). Noise: normal, ``noise`` (m) along
    the surface normal. Outliers: a fraction ``outliers`` of the points, half uniform in the
    bounding box padded by 0.1 m, half spikes 5-40 mm off the surface (either side).
    """
    d = random_unit(rng) if direction is None else np.asarray(direction, float) / np.linalg.norm(direction)
    e1 = np.cross(d, [1.0, 0.0, 0.0] if abs(d[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    p = rng.normal(size=3) if centre is None else np.asarray(centre, float)
    phi0 = rng.uniform(-np.pi, np.pi)
    half = 0.5 * np.radians(arc_deg)
    n = profiles * per_profile
    phi = phi0 + rng.uniform(-half, half, n)
    s = np.repeat(np.linspace(-0.5 * length, 0.5 * length, profiles), per_profile)
    s = s + np.tan(np.radians(tilt_deg)) * radius * np.cos(phi - phi0)
    normals = np.outer(np.cos(phi), e1) + np.outer(np.sin(phi), e2)
    pts = p + np.outer(s, d) + (radius + noise * rng.standard_normal(n))[:, None] * normals
    k = round(outliers * n)
    mask = np.zeros(n, dtype=bool)
    if k:
        idx = rng.choice(n, size=k, replace=False)
        mask[idx] = True
        box, spikes = idx[: k // 2], idx[k // 2 :]
        lo, hi = pts.min(axis=0) - 0.1, pts.max(axis=0) + 0.1
        pts[box] = rng.uniform(lo, hi, size=(len(box), 3))
        off = rng.uniform(0.005, 0.040, len(spikes)) * rng.choice([-1.0, 1.0], len(spikes))
        pts[spikes] += off[:, None] * normals[spikes]
    return Cloud(pts, p, d, radius, mask)


def errors_in_se(fit, cloud: Cloud) -> tuple[float, float, float]:
    """(axis angle, axis offset at the fit's point, radius error), each in the fit's own standard errors."""
    d = cloud.direction
    cosang = min(abs(float(fit.direction @ d)), 1.0)
    angle = float(np.arccos(cosang))
    y = fit.point - cloud.point
    offset = float(np.linalg.norm(y - (y @ d) * d))
    return (
        angle / max(fit.direction_se, 1e-300),
        offset / max(fit.point_se, 1e-300),
        abs(fit.radius - cloud.radius) / max(fit.radius_se, 1e-300),
    )
