"""Virtual line-laser profiler: a fan of rays against the bushing (cylinder + cap).

The profiler sits at a scanner frame (``lower_scanner`` or ``upper_scanner``):
its optical axis is the frame's +z, the laser fan lies in the frame's x-z plane
(across the boom), ray ``k`` leaves the origin along
``(sin phi_k, 0, cos phi_k)`` with ``phi_k`` evenly spaced over the field of view.

Each ray is intersected exactly with the bushing solid: the finite cylinder
``s_tip <= s <= s_flange`` (lateral surface, radius ``radius``) united with the
equalising cap (a sphere of ``cap_radius`` centred on the axis at ``s_tip``).
The first hit is kept if its range lies inside the measuring window
``[min_range, max_range]`` (tested on the true range, so the noise never changes
which rays return); Gaussian range noise along the ray, of standard deviation
``sigma / |cos i|^k`` at incidence ``i`` (:mod:`bushing_pin.scan.noise`: the
model, its sources and the choice of ``k``), and random dropout are then
applied. The flange end disc is not modelled (it sits inside the transformer
turret).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from bushing_pin.errors import InvalidParameter
from bushing_pin.scan.cast_jit import cast_fans, gather_returns
from bushing_pin.scan.noise import MIN_COS, check_incidence_exponent, range_sigma_factor
from bushing_pin.scene import Bushing

#: Surface labels of a hit.
SURFACE_CYLINDER = 0
SURFACE_CAP = 1


@dataclass(frozen=True)
class ProfilerSettings:
    """Line-laser profiler parameters (SI units).

    Attributes:
        fov: full fan angle (rad), in (0, pi).
        n_points: rays per profile (>= 2).
        min_range: near end of the measuring window (m, >= 0).
        max_range: far end of the measuring window (m, > min_range).
        sigma: standard deviation of the range noise along the ray at normal incidence (m, >= 0).
        dropout: probability that a ray returns nothing although it hits (0 <= p < 1).
        incidence_exponent: ``k`` of the range noise ``sigma / |cos i|^k`` at incidence ``i``
            (:mod:`bushing_pin.scan.noise`), in [0, 4]. Default 0 (constant range noise): every
            figure quoted before the model existed is unchanged; 1 models a diffuse surface
            (return power ~ cos i) and is the realistic choice for studies of a real sensor.
    """

    fov: float = float(np.radians(34.1))
    n_points: int = 636
    min_range: float = 0.49
    max_range: float = 0.66
    sigma: float = 0.0002
    dropout: float = 0.0
    incidence_exponent: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 < self.fov < np.pi:
            raise InvalidParameter(f"profiler fov = {self.fov!r} rad must be in (0, pi)")
        if int(self.n_points) != self.n_points or self.n_points < 2:
            raise InvalidParameter(f"profiler n_points = {self.n_points!r} must be an integer >= 2")
        if not (np.isfinite(self.min_range) and self.min_range >= 0.0):
            raise InvalidParameter(f"profiler min_range = {self.min_range!r} m must be >= 0")
        if not (np.isfinite(self.max_range) and self.max_range > self.min_range):
            raise InvalidParameter(f"profiler max_range = {self.max_range!r} m must be > min_range = {self.min_range}")
        if not (np.isfinite(self.sigma) and self.sigma >= 0.0):
            raise InvalidParameter(f"profiler sigma = {self.sigma!r} m must be >= 0")
        if not 0.0 <= self.dropout < 1.0:
            raise InvalidParameter(f"profiler dropout = {self.dropout!r} must be in [0, 1)")
        check_incidence_exponent(self.incidence_exponent, "profiler incidence_exponent")

    @classmethod
    def paper(cls, sigma: float = 0.0, dropout: float = 0.0, incidence_exponent: float = 0.0) -> ProfilerSettings:
        """Settings that reproduce the paper's scan counts (see :mod:`bushing_pin.scan.sweep`).

        636 rays per profile (= 9540 points / 15 effective profiles), a 34.1 deg fan
        that spans about 120 deg of the bushing's arc at 0.5 m clearance, and a
        0.49-0.66 m measuring window (the equalising cap, nearer the scanner, falls
        outside it). Noise-free by default, as the paper's ROS simulation; the counts
        do not depend on ``sigma`` or ``incidence_exponent`` (the window is tested on
        the true range), only on ``dropout``.
        """
        return cls(sigma=sigma, dropout=dropout, incidence_exponent=incidence_exponent)

    def range_sigma(self, cos_incidence: np.ndarray) -> np.ndarray:
        """Standard deviation ``(N,)`` of the range noise (m) of rays at these incidence cosines."""
        return self.sigma * range_sigma_factor(cos_incidence, self.incidence_exponent)

    def ray_angles(self) -> np.ndarray:
        """Fan angles ``(n_points,)`` (rad) about the optical axis, in the scanner x-z plane."""
        return np.linspace(-0.5 * self.fov, 0.5 * self.fov, int(self.n_points))

    def ray_directions(self) -> np.ndarray:
        """Unit ray directions ``(n_points, 3)`` in the scanner frame."""
        return _fan(float(self.fov), int(self.n_points)).copy()

    def to_dict(self) -> dict[str, float | int]:
        """JSON-ready dict (SI units)."""
        return {
            "fov_rad": self.fov,
            "n_points": int(self.n_points),
            "min_range_m": self.min_range,
            "max_range_m": self.max_range,
            "sigma_m": self.sigma,
            "dropout": self.dropout,
            "incidence_exponent": self.incidence_exponent,
        }


@functools.lru_cache(maxsize=16)
def _fan(fov: float, n_points: int) -> np.ndarray:
    """The read-only ``(n_points, 3)`` unit rays of a fan (built once per fan)."""
    phi = np.linspace(-0.5 * fov, 0.5 * fov, n_points)
    rays = np.column_stack([np.sin(phi), np.zeros_like(phi), np.cos(phi)])
    rays.setflags(write=False)
    return rays


@dataclass(frozen=True)
class Profile:
    """One profile (base frame).

    Attributes:
        points: ``(k, 3)`` measured points (m).
        ray_index: ``(k,)`` index of the ray in the fan.
        ranges: ``(k,)`` measured ranges (m).
        true_ranges: ``(k,)`` exact ranges before noise (m).
        directions: ``(k, 3)`` unit ray directions (base frame).
        surface: ``(k,)`` :data:`SURFACE_CYLINDER` or :data:`SURFACE_CAP` (simulation truth).
        cos_incidence: ``(k,)`` cosine of the angle between the ray and the surface normal.
    """

    points: np.ndarray
    ray_index: np.ndarray
    ranges: np.ndarray
    true_ranges: np.ndarray
    directions: np.ndarray
    surface: np.ndarray
    cos_incidence: np.ndarray


def intersect_bushing(origin: np.ndarray, directions: np.ndarray, bushing: Bushing) -> tuple[np.ndarray, ...]:
    """First intersection of rays with the bushing solid (cylinder body + cap sphere).

    Args:
        origin: ``(3,)`` common ray origin (m, base frame), outside the bushing.
        directions: ``(n, 3)`` unit ray directions (base frame).
        bushing: the bushing.

    Returns:
        ``(t, surface, normal)``: ranges ``(n,)`` (m, ``inf`` for a miss), surface
        labels ``(n,)`` (-1 for a miss) and outward unit normals ``(n, 3)`` at the hits.
    """
    u = np.asarray(directions, dtype=float)
    o = np.asarray(origin, dtype=float)
    d = bushing.direction
    y = o - bushing.point
    yd = float(y @ d)
    ud = u @ d
    y_perp = y - yd * d
    u_perp = u - ud[:, None] * d
    a = np.einsum("ij,ij->i", u_perp, u_perp)
    b = u_perp @ y_perp
    c = float(y_perp @ y_perp) - bushing.radius**2
    disc = b * b - a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        t_cyl = (-b - np.sqrt(disc)) / a
        s_hit = yd + t_cyl * ud
        ok_cyl = (disc >= 0) & (a > 1e-15) & (t_cyl > 0) & (s_hit >= bushing.s_tip) & (s_hit <= bushing.s_flange)
    t_cyl = np.where(ok_cyl, t_cyl, np.inf)
    m = o - bushing.tip
    um = u @ m
    disc_s = um * um - (float(m @ m) - bushing.cap_radius**2)
    with np.errstate(invalid="ignore"):
        t_sph = -um - np.sqrt(disc_s)
    t_sph = np.where((disc_s >= 0) & (t_sph > 0), t_sph, np.inf)
    t = np.minimum(t_cyl, t_sph)
    surface = np.where(np.isinf(t), -1, np.where(t_cyl <= t_sph, SURFACE_CYLINDER, SURFACE_CAP))
    hit = o + np.where(np.isfinite(t), t, 0.0)[:, None] * u
    normal = np.zeros_like(u)
    cyl = surface == SURFACE_CYLINDER
    if cyl.any():
        r = hit[cyl] - bushing.point
        r = r - np.outer(r @ d, d)
        normal[cyl] = r / np.linalg.norm(r, axis=1, keepdims=True)
    cap = surface == SURFACE_CAP
    if cap.any():
        normal[cap] = (hit[cap] - bushing.tip) / bushing.cap_radius
    return t, surface, normal


def take_profile(
    oMs_rotation: np.ndarray,
    oMs_translation: np.ndarray,
    bushing: Bushing,
    settings: ProfilerSettings,
    rng: np.random.Generator,
) -> Profile:
    """Simulate one profile from a scanner placement.

    Args:
        oMs_rotation: ``(3, 3)`` scanner rotation in the base frame.
        oMs_translation: ``(3,)`` scanner origin in the base frame (m).
        bushing: the scanned bushing.
        settings: profiler parameters.
        rng: random generator for noise and dropout.
    """
    dirs = settings.ray_directions() @ np.asarray(oMs_rotation, dtype=float).T
    origin = np.asarray(oMs_translation, dtype=float)
    t, surface, normal = intersect_bushing(origin, dirs, bushing)
    keep = np.isfinite(t) & (t >= settings.min_range) & (t <= settings.max_range)
    noise = rng.standard_normal(len(t)) if settings.sigma > 0 else np.zeros(len(t))
    if settings.dropout > 0:
        keep &= rng.random(len(t)) >= settings.dropout
    idx = np.flatnonzero(keep)
    cos_inc = np.abs(np.einsum("ij,ij->i", dirs[idx], normal[idx]))
    ranges = t[idx] + noise[idx] * settings.range_sigma(cos_inc)
    pts = origin + ranges[:, None] * dirs[idx]
    return Profile(
        points=pts,
        ray_index=idx,
        ranges=ranges,
        true_ranges=t[idx],
        directions=dirs[idx],
        surface=surface[idx],
        cos_incidence=cos_inc,
    )


def take_profiles(
    rotations: np.ndarray,
    translations: np.ndarray,
    bushing: Bushing,
    settings: ProfilerSettings,
    rng: np.random.Generator,
    min_hits: float = 0.0,
) -> tuple[np.ndarray, Profile, np.ndarray]:
    """:func:`take_profile` at every scanner placement at once: ``(profile index (k,), the returns, hits)``.

    The same returns as calling :func:`take_profile` placement after placement with ``rng``: the
    generator's draws are taken in that order (noise, then dropout, per profile). The geometry of
    :func:`intersect_bushing` is cast for every ray of every profile in one compiled pass
    (:func:`cast_returns`). Ranges agree to rounding.

    Args:
        rotations: ``(P, 3, 3)`` scanner rotations in the base frame.
        translations: ``(P, 3)`` scanner origins in the base frame (m).
        bushing: the scanned bushing.
        settings: profiler parameters.
        rng: random generator for noise and dropout.
        min_hits: only the returns of profiles with at least this many are built (the others' are counted in
            ``hits`` and dropped: a sweep's ineffective profiles); 0 keeps every return.

    Returns:
        ``(profile, returns, hits)``: the ``(k,)`` profile index of every return kept, one :class:`Profile`
        holding them, profile after profile, and the ``(P,)`` returns of every profile.
    """
    profile, ray, ranges, true_ranges, points, _, u, surface, cos_inc, hits = cast_returns(
        rotations, translations, bushing, settings, rng, min_hits
    )
    returns = Profile(
        points=points,
        ray_index=ray,
        ranges=ranges,
        true_ranges=true_ranges,
        directions=u,
        surface=surface,
        cos_incidence=cos_inc,
    )
    return profile, returns, hits


def cast_returns(
    rotations: np.ndarray,
    translations: np.ndarray,
    bushing: Bushing,
    settings: ProfilerSettings,
    rng: np.random.Generator,
    min_hits: float = 0.0,
    placed: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, ...]:
    """The returns of :func:`take_profiles` as arrays, their rays and points optionally placed by other placements.

    The compiled geometry (:func:`~bushing_pin.scan.cast_jit.cast_fans`, each profile's axis, origin and cap
    centre brought into its scanner frame, a ray a few dot products with its fixed fan direction;
    ``|u_perp|^2 = 1 - (u . d)^2`` for a unit ray; the incidence cosines from the same roots,
    ``sqrt(disc) / radius``, the hit being on the surface), the generator's draws in :func:`take_profile`'s
    order, then the compiled gathering of the returns (:func:`~bushing_pin.scan.cast_jit.gather_returns`).

    Args:
        rotations: ``(P, 3, 3)`` scanner rotations in the base frame (where the rays are cast).
        translations: ``(P, 3)`` scanner origins in the base frame (m).
        bushing: the scanned bushing.
        settings: profiler parameters.
        rng: random generator for noise and dropout.
        min_hits: as in :func:`take_profiles`.
        placed: ``(rotations, origins)`` ``(P, 3, 3)``, ``(P, 3)`` (m) the rays and points are expressed
            through (each range along its scanner ray, from where ``placed`` puts the scanner); default the
            scanner placements themselves.

    Returns:
        ``(profile, ray_index, ranges, true_ranges, points, true_points, directions, surface, cos_incidence,
        hits)``: ``(k,)`` and ``(k, 3)`` arrays of the returns kept (m; int indices and labels) and the ``(P,)``
        returns of every profile.
    """
    R = np.ascontiguousarray(rotations, dtype=float)
    o = np.ascontiguousarray(translations, dtype=float)
    rays = _fan(float(settings.fov), int(settings.n_points))
    n, P = len(rays), len(R)
    t, on_cylinder, cos_all, keep = cast_fans(
        R,
        o,
        rays,
        np.ascontiguousarray(bushing.direction, dtype=float),
        np.ascontiguousarray(bushing.point, dtype=float),
        np.ascontiguousarray(bushing.tip, dtype=float),
        float(bushing.radius),
        float(bushing.cap_radius),
        float(bushing.s_tip),
        float(bushing.s_flange),
        float(settings.min_range),
        float(settings.max_range),
    )
    if settings.dropout > 0:
        noise = np.zeros((P, n))
        for k in range(P):  # the generator's draws in take_profile's order
            if settings.sigma > 0:
                noise[k] = rng.standard_normal(n)
            keep[k] &= rng.random(n) >= settings.dropout
    else:  # the noise of profile after profile: one draw of the same stream
        noise = rng.standard_normal((P, n)) if settings.sigma > 0 else np.zeros((P, n))
    R_out, o_out = (R, o) if placed is None else (np.ascontiguousarray(placed[0]), np.ascontiguousarray(placed[1]))
    return gather_returns(
        keep,
        t,
        on_cylinder,
        cos_all,
        noise,
        float(settings.sigma),
        float(settings.incidence_exponent),
        MIN_COS,
        float(min_hits),
        rays,
        R_out,
        o_out,
    )


def add_outliers(
    points: np.ndarray,
    directions: np.ndarray,
    fraction: float,
    rng: np.random.Generator,
    min_offset: float = 0.005,
    max_offset: float = 0.1,
) -> tuple[np.ndarray, np.ndarray]:
    """Replace a fraction of the points by spurious returns (multipath, spray, dust).

    A chosen point is moved along its ray by a random offset, uniform in
    ``[min_offset, max_offset]`` (m) with a random sign.

    Args:
        points: ``(N, 3)`` points (m).
        directions: ``(N, 3)`` unit ray directions.
        fraction: fraction of points to corrupt, in [0, 1).
        rng: random generator.
        min_offset: smallest displacement (m).
        max_offset: largest displacement (m).

    Returns:
        ``(points, is_outlier)``: a corrupted copy ``(N, 3)`` and the ``(N,)`` bool mask.
    """
    if not 0.0 <= fraction < 1.0:
        raise InvalidParameter(f"outlier fraction = {fraction!r} must be in [0, 1)")
    if not 0.0 <= min_offset <= max_offset:
        raise InvalidParameter(
            f"outlier offsets must satisfy 0 <= min_offset <= max_offset, got {min_offset}, {max_offset} m"
        )
    pts = np.array(points, dtype=float)
    n = len(pts)
    k = round(fraction * n)
    mask = np.zeros(n, dtype=bool)
    idx = rng.choice(n, size=k, replace=False)
    mask[idx] = True
    offset = rng.uniform(min_offset, max_offset, k) * rng.choice([-1.0, 1.0], k)
    pts[idx] += offset[:, None] * np.asarray(directions, dtype=float)[idx]
    return pts, mask
