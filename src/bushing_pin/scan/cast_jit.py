"""Compiled ray casting of the profiler's fans against the bushing (cylinder body + cap sphere), and its returns.

Two passes over every ray of every profile of :func:`bushing_pin.scan.profiler.take_profiles` (and of a sweep,
:func:`bushing_pin.scan.sweep_cast.cast_at_once`); the random draws (noise, dropout) stay with the caller,
between them.

:func:`cast_fans` (the geometry). Each profile ``q`` (scanner rotation ``R``, origin ``o``) brings the bushing
into its scanner frame first: the axis ``d``, the offset ``y_perp`` of the origin from the axis (normal to it,
``y = o - point``, ``y_perp = y - (y . d) d``) and its offset ``m = o - tip`` from the cap's centre, each as
``R^T v``; ray ``k`` (fan direction ``f_k``, unit) then needs three dot products:

* cylinder: ``ud = d . f``, ``b = y_perp . f``, ``a = 1 - ud^2`` (``|u_perp|^2`` of a unit ray),
  ``disc = b^2 - a c`` with ``c = |y_perp|^2 - R^2``; the entry ``t = (-b - sqrt(disc)) / a`` counts when
  ``disc >= 0``, ``a > 1e-15``, ``t > 0`` and the hit's axial coordinate ``yd + t ud`` lies on the body;
* cap: ``um = m . f``, ``disc_s = um^2 - (|m|^2 - r_cap^2)``, ``t = -um - sqrt(disc_s)`` when ``disc_s >= 0``
  and ``t > 0``;
* the first hit (the cylinder's on a tie), kept when its true range lies in the measuring window; its
  incidence cosine ``sqrt(disc) / R`` (cylinder) or ``sqrt(disc_s) / r_cap`` (cap), the hit being on the surface.

:func:`gather_returns` (the returns). The rays kept, profile after profile (a profile with fewer than
``min_hits`` returns is dropped whole), each with its range ``t + noise sigma max(|cos i|, c_min)^-k``
(:func:`bushing_pin.scan.noise.range_sigma_factor`), its ray ``u = R f`` (the fan lies in the scanner's x-z
plane: ``u = f_x R[:, 0] + f_z R[:, 2]``), its point ``o + range u`` and its true point ``o + t u``, all through
a placement ``(R, o)``: the scanner's (a perfect model) or the model's belief of it (a sweep measured by the
true robot and built through the model: the ranges along the scanner's rays, placed where the model says the
scanner is).

The same operations as the NumPy reference, the dot products as scalar sums: ranges agree to rounding.
"""

from __future__ import annotations

import math

import numpy as np

from bushing_pin.jit import kernel


@kernel
def cast_fans(
    rotations: np.ndarray,
    origins: np.ndarray,
    rays: np.ndarray,
    axis: np.ndarray,
    point: np.ndarray,
    tip: np.ndarray,
    radius: float,
    cap_radius: float,
    s_tip: float,
    s_flange: float,
    min_range: float,
    max_range: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """First hits of every ray of every profile.

    Args:
        rotations: ``(P, 3, 3)`` scanner rotations in the base frame.
        origins: ``(P, 3)`` scanner origins in the base frame (m).
        rays: ``(n, 3)`` unit fan directions in the scanner frame.
        axis: ``(3,)`` the bushing's unit axis ``d``.
        point: ``(3,)`` the bushing's reference point on the axis (m).
        tip: ``(3,)`` the cap sphere's centre (m).
        radius: the body's radius ``R`` (m).
        cap_radius: the cap sphere's radius (m).
        s_tip: the body's axial start from ``point`` (m).
        s_flange: its axial end (m).
        min_range: near end of the measuring window (m).
        max_range: far end (m).

    Returns:
        ``(t, on_cylinder, cos, keep)``, each ``(P, n)``: the first hit's range (m, ``inf`` for a miss), whether
        it is on the body (else the cap), its incidence cosine (``nan`` for a miss) and whether it returns
        (a hit inside the window).
    """
    P, n = rotations.shape[0], rays.shape[0]
    t = np.empty((P, n))
    cos = np.empty((P, n))
    on_cylinder = np.empty((P, n), dtype=np.bool_)
    keep = np.empty((P, n), dtype=np.bool_)
    v = np.empty((3, 3))  # rows d, y_perp, m in the base frame
    local = np.empty((3, 3))  # the same in the scanner frame
    for q in range(P):
        y0, y1, y2 = origins[q, 0] - point[0], origins[q, 1] - point[1], origins[q, 2] - point[2]
        yd = y0 * axis[0] + y1 * axis[1] + y2 * axis[2]
        for i in range(3):
            v[0, i] = axis[i]
            v[2, i] = origins[q, i] - tip[i]
        v[1, 0], v[1, 1], v[1, 2] = y0 - yd * axis[0], y1 - yd * axis[1], y2 - yd * axis[2]
        for r in range(3):
            for i in range(3):
                local[r, i] = rotations[q, 0, i] * v[r, 0] + rotations[q, 1, i] * v[r, 1] + rotations[q, 2, i] * v[r, 2]
        c_cyl = (v[1, 0] * v[1, 0] + v[1, 1] * v[1, 1] + v[1, 2] * v[1, 2]) - radius**2
        c_sph = (v[2, 0] * v[2, 0] + v[2, 1] * v[2, 1] + v[2, 2] * v[2, 2]) - cap_radius**2
        for k in range(n):
            f0, f1, f2 = rays[k, 0], rays[k, 1], rays[k, 2]
            ud = local[0, 0] * f0 + local[0, 1] * f1 + local[0, 2] * f2
            b = local[1, 0] * f0 + local[1, 1] * f1 + local[1, 2] * f2
            um = local[2, 0] * f0 + local[2, 1] * f1 + local[2, 2] * f2
            a = 1.0 - ud * ud
            disc = b * b - a * c_cyl
            t_cyl, cos_cyl = math.inf, math.nan
            if disc >= 0.0 and a > 1e-15:
                root = math.sqrt(disc)
                tc = (-b - root) / a
                s_hit = yd + tc * ud
                if tc > 0.0 and s_hit >= s_tip and s_hit <= s_flange:
                    t_cyl, cos_cyl = tc, root / radius
            disc_s = um * um - c_sph
            t_sph, cos_sph = math.inf, math.nan
            if disc_s >= 0.0:
                root_s = math.sqrt(disc_s)
                ts = -um - root_s
                if ts > 0.0:
                    t_sph, cos_sph = ts, root_s / cap_radius
            cyl = t_cyl <= t_sph
            tt = t_cyl if cyl else t_sph
            t[q, k] = tt
            on_cylinder[q, k] = cyl
            cos[q, k] = cos_cyl if cyl else cos_sph
            keep[q, k] = tt < math.inf and tt >= min_range and tt <= max_range
    return t, on_cylinder, cos, keep


@kernel
def gather_returns(
    keep: np.ndarray,
    t: np.ndarray,
    on_cylinder: np.ndarray,
    cos: np.ndarray,
    noise: np.ndarray,
    sigma: float,
    exponent: float,
    min_cos: float,
    min_hits: float,
    rays: np.ndarray,
    rotations: np.ndarray,
    origins: np.ndarray,
) -> tuple[np.ndarray, ...]:
    """The returns of the profiles with at least ``min_hits`` of them, profile after profile.

    Args:
        keep: ``(P, n)`` the rays that return (window and dropout applied).
        t: ``(P, n)`` their true ranges (m).
        on_cylinder: ``(P, n)`` hit on the body (else the cap).
        cos: ``(P, n)`` incidence cosines.
        noise: ``(P, n)`` standard normal draws of the range noise.
        sigma: range noise at normal incidence (m).
        exponent: the incidence exponent ``k`` (0: constant noise).
        min_cos: the noise model's floor on ``|cos i|``.
        min_hits: a profile with fewer returns is dropped (0 keeps all).
        rays: ``(n, 3)`` unit fan directions in the scanner frame (``y`` components zero).
        rotations: ``(P, 3, 3)`` the rotations the rays are placed by (base or model world).
        origins: ``(P, 3)`` the origins the points are placed from (m).

    Returns:
        ``(profile, ray, ranges, true_ranges, points, true_points, directions, surface, cos_incidence, hits)``:
        ``(k,)`` int profile and ray indices, ``(k,)`` measured and true ranges (m), ``(k, 3)`` points with and
        without the noise (m) and unit rays,
        ``(k,)`` int surface labels (0 body, 1 cap), ``(k,)`` cosines, and ``(P,)`` int returns of every profile.
    """
    P, n = keep.shape
    hits = np.zeros(P, dtype=np.int64)
    for q in range(P):
        for k in range(n):
            if keep[q, k]:
                hits[q] += 1
    total = 0
    for q in range(P):
        if hits[q] >= min_hits:
            total += hits[q]
    profile = np.empty(total, dtype=np.int64)
    ray = np.empty(total, dtype=np.int64)
    ranges = np.empty(total)
    true_ranges = np.empty(total)
    points = np.empty((total, 3))
    true_points = np.empty((total, 3))
    directions = np.empty((total, 3))
    surface = np.empty(total, dtype=np.int64)
    cos_incidence = np.empty(total)
    j = 0
    for q in range(P):
        if hits[q] < min_hits:
            continue
        for k in range(n):
            if not keep[q, k]:
                continue
            c = cos[q, k]
            factor = 1.0 if exponent == 0.0 else max(abs(c), min_cos) ** -exponent
            tk = t[q, k]
            rk = tk + noise[q, k] * (sigma * factor)
            f0, f2 = rays[k, 0], rays[k, 2]
            profile[j], ray[j], ranges[j], true_ranges[j], cos_incidence[j] = q, k, rk, tk, c
            surface[j] = 0 if on_cylinder[q, k] else 1
            for i in range(3):
                u = rotations[q, i, 0] * f0 + rotations[q, i, 2] * f2
                directions[j, i] = u
                points[j, i] = origins[q, i] + rk * u
                true_points[j, i] = origins[q, i] + tk * u
            j += 1
    return profile, ray, ranges, true_ranges, points, true_points, directions, surface, cos_incidence, hits
