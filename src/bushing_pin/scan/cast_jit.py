"""Compiled ray casting of the profiler's fans against the bushing (cylinder body + cap sphere).

The geometry of :func:`bushing_pin.scan.profiler.take_profiles` for every ray of every profile in one pass.
Each profile ``q`` brings the bushing into its scanner frame first: the axis ``d``, the offset ``y_perp`` of the
scanner's origin from the axis (normal to it) and its offset ``m`` from the cap's centre, so that ray ``k``
(fan direction ``f_k``, unit) needs three dot products:

* cylinder: ``ud = d . f``, ``b = y_perp . f``, ``a = 1 - ud^2`` (``|u_perp|^2`` of a unit ray),
  ``disc = b^2 - a c`` with ``c = |y_perp|^2 - R^2``; the entry ``t = (-b - sqrt(disc)) / a`` counts when
  ``disc >= 0``, ``a > 1e-15``, ``t > 0`` and the hit's axial coordinate ``yd + t ud`` lies on the body;
* cap: ``um = m . f``, ``disc_s = um^2 - (|m|^2 - r_cap^2)``, ``t = -um - sqrt(disc_s)`` when ``disc_s >= 0``
  and ``t > 0``;
* the first hit (the cylinder's on a tie), kept when its true range lies in the measuring window; its
  incidence cosine ``sqrt(disc) / R`` (cylinder) or ``sqrt(disc_s) / r_cap`` (cap), the hit being on the surface.

The same operations as the NumPy reference, the dot products as scalar sums instead of one matrix product:
ranges agree to rounding; the random draws (noise, dropout) stay with the caller.
"""

from __future__ import annotations

import math

import numpy as np

from bushing_pin.jit import kernel


@kernel
def cast_fans(
    local: np.ndarray,
    rays: np.ndarray,
    yd: np.ndarray,
    c_cyl: np.ndarray,
    c_sph: np.ndarray,
    s_tip: float,
    s_flange: float,
    radius: float,
    cap_radius: float,
    min_range: float,
    max_range: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """First hits of every ray of every profile.

    Args:
        local: ``(P, 3, 3)`` per profile the rows ``d``, ``y_perp`` (m), ``m`` (m) in the scanner frame.
        rays: ``(n, 3)`` unit fan directions in the scanner frame.
        yd: ``(P,)`` the scanner origin's axial coordinate from the bushing's point (m).
        c_cyl: ``(P,)`` ``|y_perp|^2 - R^2`` (m^2).
        c_sph: ``(P,)`` ``|m|^2 - r_cap^2`` (m^2).
        s_tip: the body's axial start (m).
        s_flange: its axial end (m).
        radius: the body's radius ``R`` (m).
        cap_radius: the cap sphere's radius (m).
        min_range: near end of the measuring window (m).
        max_range: far end (m).

    Returns:
        ``(t, on_cylinder, cos, keep)``, each ``(P, n)``: the first hit's range (m, ``inf`` for a miss), whether
        it is on the body (else the cap), its incidence cosine (``nan`` for a miss) and whether it returns
        (a hit inside the window).
    """
    P, n = local.shape[0], rays.shape[0]
    t = np.empty((P, n))
    cos = np.empty((P, n))
    on_cylinder = np.empty((P, n), dtype=np.bool_)
    keep = np.empty((P, n), dtype=np.bool_)
    for q in range(P):
        for k in range(n):
            f0, f1, f2 = rays[k, 0], rays[k, 1], rays[k, 2]
            ud = local[q, 0, 0] * f0 + local[q, 0, 1] * f1 + local[q, 0, 2] * f2
            b = local[q, 1, 0] * f0 + local[q, 1, 1] * f1 + local[q, 1, 2] * f2
            um = local[q, 2, 0] * f0 + local[q, 2, 1] * f1 + local[q, 2, 2] * f2
            a = 1.0 - ud * ud
            disc = b * b - a * c_cyl[q]
            t_cyl, cos_cyl = math.inf, math.nan
            if disc >= 0.0 and a > 1e-15:
                root = math.sqrt(disc)
                tc = (-b - root) / a
                s_hit = yd[q] + tc * ud
                if tc > 0.0 and s_hit >= s_tip and s_hit <= s_flange:
                    t_cyl, cos_cyl = tc, root / radius
            disc_s = um * um - c_sph[q]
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
