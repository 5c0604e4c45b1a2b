"""The hand-eye's measurement model: artefact profiles, their simulation, and the ray ranges with their Jacobian.

At profile ``k`` (configuration ``q_k``) the model believes the scanner is at ``oMs_k(psi) = oMs0_k exp6(psi)``
(``psi = [v; w]`` in the scanner frame, m and rad); ray ``i`` leaves its origin along the fan direction
``u_i`` (scanner frame) and meets the artefact (:mod:`~bushing_pin.calibration.hand_eye.artefact`, moved by its
parameters ``da``) at the range ``t``. :class:`RangeModel` gives ``t`` and ``dt / d[psi; da]``
(:func:`~bushing_pin.calibration.hand_eye.artefact.range_derivatives` through the scanner's twist and ``Jexp6``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from bushing_pin import fastpath
from bushing_pin.calibration.hand_eye import measurement_jit
from bushing_pin.calibration.hand_eye.artefact import (
    MIN_COS,
    ArtefactPrior,
    Plane,
    SphereArtefact,
    range_derivatives,
)
from bushing_pin.calibration.hand_eye.kernel import SphereKernel
from bushing_pin.calibration.hand_eye.solve import Solution as Solution  # re-exported
from bushing_pin.calibration.hand_eye.solve import solve_ranges as solve_ranges  # re-exported
from bushing_pin.errors import InvalidParameter
from bushing_pin.model import Manipulator
from bushing_pin.scan.profiler import ProfilerSettings


@dataclass(frozen=True)
class ArtefactScan:
    """Profiles of an artefact: what the profiler measured at which commanded configuration.

    Attributes:
        scanner: the scanner frame (``lower_scanner`` or ``upper_scanner``).
        Q: ``(P, nq)`` configuration of every profile (m, rad).
        station: ``(P,)`` station index of every profile.
        profile: ``(K,)`` profile (row of ``Q``) of every return.
        rays: ``(K, 3)`` unit ray direction of every return in the scanner frame.
        ranges: ``(K,)`` measured range along the ray (m).
        true_ranges: ``(K,)`` the exact ranges (simulation truth), or ``None``.
    """

    scanner: str
    Q: np.ndarray
    station: np.ndarray
    profile: np.ndarray
    rays: np.ndarray
    ranges: np.ndarray
    true_ranges: np.ndarray | None = None

    def __post_init__(self) -> None:
        Q = np.atleast_2d(np.asarray(self.Q, dtype=float))
        prof = np.asarray(self.profile, dtype=int)
        rays = np.asarray(self.rays, dtype=float)
        rng = np.asarray(self.ranges, dtype=float)
        if rays.shape != (len(prof), 3) or rng.shape != (len(prof),):
            raise InvalidParameter(
                f"an artefact scan needs (K,) profiles, (K, 3) rays and (K,) ranges, got {prof.shape}, "
                f"{rays.shape}, {rng.shape}"
            )
        prof = np.ascontiguousarray(prof, dtype=np.int64)
        rays, rng = np.ascontiguousarray(rays), np.ascontiguousarray(rng)
        lo, hi, finite, shortest, length, unit = measurement_jit.scan_summary(prof, rays, rng)  # one pass
        if len(prof) and (lo < 0 or hi >= len(Q)):
            raise InvalidParameter(f"profile indices must be in [0, {len(Q) - 1}], got {lo}..{hi}")
        if not finite:
            raise InvalidParameter("ranges must be finite and > 0 (m), rays finite")
        if length < 1e-12:
            raise InvalidParameter(f"ray {shortest} is zero; rays must be directions")
        object.__setattr__(self, "Q", Q)
        object.__setattr__(self, "profile", prof)
        # unit rays (a simulated fan's, mostly) are kept as they are: dividing by 1.0 changes nothing
        if not unit:
            rays = rays / np.sqrt(np.einsum("ij,ij->i", rays, rays))[:, None]
        object.__setattr__(self, "rays", rays)
        object.__setattr__(self, "ranges", rng)
        object.__setattr__(self, "station", np.asarray(self.station, dtype=int).reshape(len(Q)))

    @property
    def n_profiles(self) -> int:
        """Profiles taken."""
        return len(self.Q)

    @property
    def n_stations(self) -> int:
        """Stations (viewing configurations)."""
        return len(np.unique(self.station))

    def points(self) -> np.ndarray:
        """``(K, 3)`` the returns as points in the scanner frame (m): ``range * ray``."""
        return self.ranges[:, None] * self.rays

    def summary(self) -> dict[str, object]:
        """JSON-ready counts."""
        return {
            "scanner": self.scanner,
            "stations": self.n_stations,
            "profiles": self.n_profiles,
            "returns": len(self.ranges),
        }


def simulate_artefact_scan(
    truth: Manipulator,
    artefact: SphereArtefact | Plane,
    scanner: str,
    Q: np.ndarray,
    station: np.ndarray,
    settings: ProfilerSettings,
    rng: np.random.Generator | int | None = 0,
) -> ArtefactScan:
    """The true robot takes a profile at every configuration of ``Q``; the profiler measures the true artefact.

    Args:
        truth: the true robot (rooted at the tracker frame W).
        artefact: the true artefact (W).
        scanner: the scanner frame.
        Q: ``(P, nq)`` commanded configurations.
        station: ``(P,)`` station index of every profile.
        settings: the profiler (fan, measuring window, range noise along the ray, dropout).
        rng: generator or seed.
    """
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    rays_s = settings.ray_directions()
    Q = np.atleast_2d(Q)
    if not fastpath.fast():
        return _simulate_loop(truth, artefact, scanner, Q, station, settings, gen, rays_s)
    n = len(rays_s)
    R, p = scanner_placements(truth, Q, scanner)
    kept = np.zeros(0, dtype=bool)
    if settings.dropout > 0:
        z, kept = np.empty(len(Q) * n), np.empty(len(Q) * n, dtype=bool)
        for k in range(len(Q)):  # the generator's draws in the loop's order: noise, then dropout, per profile
            z[k * n : (k + 1) * n] = gen.standard_normal(n)
            kept[k * n : (k + 1) * n] = gen.random(n) >= settings.dropout
    else:  # the profiles' noise drawn one after the other: one call draws the same numbers
        z = gen.standard_normal(len(Q) * n)
    if isinstance(artefact, SphereArtefact):  # in each profile's scanner frame: the fan needs no rotation
        rays_c = np.ascontiguousarray(rays_s, dtype=np.float64)
        profile, ray, exact, measured = measurement_jit.fan_returns(
            R, p, rays_c, artefact.centre, float(artefact.radius), float(settings.min_range),
            float(settings.max_range), z, float(settings.sigma), kept,
        )  # fmt: skip
        rays = np.take(rays_c, ray, axis=0)  # several times quicker than rays_s[ray] on (K, 3), the same rows
        return ArtefactScan(scanner, Q, station, profile, rays, measured, exact)
    dirs = np.einsum("ij,pkj->pik", rays_s, R).reshape(-1, 3)  # every ray of every profile at once (W)
    t, _ = artefact.intersect(np.repeat(p, n, axis=0), dirs)
    keep = np.isfinite(t) & (t >= settings.min_range) & (t <= settings.max_range)
    if len(kept):
        keep &= kept
    idx = np.flatnonzero(keep)
    profile, ray = np.divmod(idx, n)
    exact = t[idx]
    rays = np.take(rays_s, ray, axis=0)
    return ArtefactScan(scanner, Q, station, profile, rays, exact + z[idx] * settings.sigma, exact)


def _simulate_loop(truth, artefact, scanner, Q, station, settings, gen, rays_s) -> ArtefactScan:
    """:func:`simulate_artefact_scan` one profile at a time (the reference arithmetic)."""
    out_p, out_r, out_t, out_u = [], [], [], []
    for k, q in enumerate(Q):
        oMs = truth.frame_placement(q, scanner)
        dirs = rays_s @ oMs.rotation.T
        t, _ = artefact.intersect(np.broadcast_to(oMs.translation, dirs.shape), dirs)
        keep = np.isfinite(t) & (t >= settings.min_range) & (t <= settings.max_range)
        noise = gen.standard_normal(len(t)) * settings.sigma
        if settings.dropout > 0:
            keep &= gen.random(len(t)) >= settings.dropout
        idx = np.flatnonzero(keep)
        out_p.append(np.full(len(idx), k))
        out_t.append(t[idx])
        out_r.append(t[idx] + noise[idx])
        out_u.append(rays_s[idx])
    return ArtefactScan(
        scanner,
        Q,
        station,
        np.concatenate(out_p) if out_p else np.zeros(0, int),
        np.concatenate(out_u) if out_u else np.zeros((0, 3)),
        np.concatenate(out_r) if out_r else np.zeros(0),
        np.concatenate(out_t) if out_t else np.zeros(0),
    )


# ---------------------------------------------------------------- the measurement model
def scanner_placements(model: Manipulator, Q: np.ndarray, scanner: str) -> tuple[np.ndarray, np.ndarray]:
    """``(R (P, 3, 3), p (P, 3))``: the model's scanner placement at every configuration of ``Q``."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    fid = model.frame_id(scanner)
    if Q.shape[1:] != (model.nq,) or not np.all(np.isfinite(Q)):
        for q in Q:  # the configuration's own message
            model.check_configuration(q)
    kin = model.kinematics()  # one workspace, the configurations checked at once
    R, p = np.empty((len(Q), 3, 3)), np.empty((len(Q), 3))
    for k, q in enumerate(Q):
        M = kin.placement(q, fid)
        R[k], p[k] = M.rotation, M.translation
    return R, p


class RangeModel:
    """Predicted ranges of returns and their Jacobian w.r.t. ``x = [psi (6); da (3)]`` (module docstring).

    A sphere is intersected in each profile's own scanner frame (before ``psi``): its centre is moved there once
    per profile, so a return costs no rotation of its own; the Jacobian's position rows need none either
    (``R0^T n`` is the normal in that frame). A plane is intersected in the world.

    Args:
        R0: ``(K, 3, 3)`` the model's scanner rotation at each return's profile (before ``psi``); with
            ``profile``, ``(P, 3, 3)`` one per profile.
        p0: ``(K, 3)`` the scanner's origin at each return's profile (m); with ``profile``, ``(P, 3)``.
        rays: ``(K, 3)`` unit ray directions in the scanner frame.
        prior: the artefact as measured (``da`` moves it).
        profile: ``(K,)`` optional profile index of each return into ``R0`` and ``p0``.
    """

    def __init__(
        self,
        R0: np.ndarray,
        p0: np.ndarray,
        rays: np.ndarray,
        prior: ArtefactPrior,
        profile: np.ndarray | None = None,
    ) -> None:
        self.profile = np.arange(len(rays)) if profile is None else np.asarray(profile, dtype=int)
        self.R, self.p, self.prior = np.asarray(R0), np.asarray(p0), prior
        self._rays: np.ndarray | None = rays
        self._rays_of: tuple[np.ndarray, np.ndarray] | None = None  # (parent's rays, rows): gathered when asked
        self._kernel: SphereKernel | None = None
        self._x: np.ndarray | None = None
        self._cache: tuple = ()
        self._xl: np.ndarray | None = None
        self._local: tuple = ()

    @functools.cached_property
    def R0(self) -> np.ndarray:
        """``(K, 3, 3)`` the scanner's rotation at each return's profile (gathered once)."""
        return self.R[self.profile]

    @property
    def p0(self) -> np.ndarray:
        """``(K, 3)`` the scanner's origin at each return's profile (m)."""
        return self.p[self.profile]

    @classmethod
    def of(
        cls,
        model: Manipulator,
        scan: ArtefactScan,
        rows: np.ndarray,
        prior: ArtefactPrior,
    ) -> RangeModel:
        """The model of the returns ``rows`` of ``scan`` seen through ``model``'s scanner."""
        R, p = scanner_placements(model, scan.Q, scan.scanner)
        return cls(R, p, np.take(scan.rays, rows, axis=0), prior, scan.profile[rows])  # take: quicker than [rows]

    @property
    def rays(self) -> np.ndarray:
        """``(K, 3)`` unit ray directions in the scanner frame."""
        if self._rays is None:
            assert self._rays_of is not None
            self._rays = self._rays_of[0][self._rays_of[1]]
        return self._rays

    def subset(self, keep: np.ndarray) -> RangeModel:
        """The model of some of its returns (``keep``: a ``(K,)`` mask or indices)."""
        mask = np.asarray(keep).dtype == bool
        rows = np.flatnonzero(keep) if mask else np.asarray(keep, dtype=int)
        if self._kernel is None:
            return RangeModel(self.R, self.p, self.rays[rows], self.prior, self.profile[rows])
        kernel = self._kernel.subset(rows, ascending=mask)
        out = RangeModel(self.R, self.p, None, self.prior, kernel.profile)  # type: ignore[arg-type]
        out._rays_of = (self.rays, rows)  # the fast path reads the kernel's arrays, the rays only when asked
        out._kernel = kernel
        return out

    @property
    def kernel(self) -> SphereKernel | None:
        """The fast path of a sphere (:mod:`~bushing_pin.calibration.hand_eye.kernel`).

        ``None`` for a plane or in the reference arithmetic.
        """
        art = self.prior.artefact
        if not (fastpath.fast() and isinstance(art, SphereArtefact)):
            return None
        if self._kernel is None:
            self._kernel = SphereKernel(self.R, self.p, self.rays, self.profile, art)
        return self._kernel

    def jacobian_t(self, x: np.ndarray) -> np.ndarray:
        """``(9, K)`` :meth:`jacobian` transposed (the fast path builds it so)."""
        kernel = self.kernel
        return kernel.jacobian_t(x) if kernel is not None else self.jacobian(x).T

    def normal(self, x: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(profiles (m,), J_k^T J_k (m, 9, 9), J_k^T f_k (m, 9))`` of each profile with returns (:meth:`jacobian`).

        ``f`` ``(K,)`` weights the returns (the solver's residuals). The fast path of a sphere never forms
        the rows (:meth:`~bushing_pin.calibration.hand_eye.kernel.SphereKernel.normal`).
        """
        kernel = self.kernel
        if kernel is not None:
            return kernel.normal(x, f)
        J = self.jacobian(x)
        profiles = np.unique(self.profile)
        rows = [self.profile == k for k in profiles]
        H = np.array([J[s].T @ J[s] for s in rows]).reshape(len(profiles), 9, 9)
        g = np.array([J[s].T @ f[s] for s in rows]).reshape(len(profiles), 9)
        return profiles, H, g

    def local(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """A sphere's ``(t, tE, v, n_s)`` at ``x`` in each profile's scanner frame (before ``psi``).

        ``t`` the ranges ``(K,)`` (m; a miss gets the range of its closest approach, continuous at tangency),
        ``tE`` ``(3,)`` the rays' origin, ``v`` ``(K, 3)`` their directions, ``n_s`` ``(K, 3)`` the normals there.
        """
        if self._xl is not None and np.array_equal(x, self._xl):
            return self._local
        art = self.prior.artefact
        assert isinstance(art, SphereArtefact)
        E = np.array(pin.exp6(pin.Motion(x[:6])).homogeneous)
        centre = art.centre + np.asarray(x[6:], dtype=float)
        cs = np.einsum("pji,pj->pi", self.R, centre - self.p)  # the centre in each profile's scanner frame
        v = self.rays @ E[:3, :3].T
        m = E[:3, 3] - cs[self.profile]
        b = np.einsum("ij,ij->i", v, m)
        disc = b * b - (np.einsum("ij,ij->i", m, m) - art.radius**2)
        with np.errstate(invalid="ignore"):
            t = -b - np.sqrt(disc)
        hit = (disc >= 0) & (t > 0)
        t = np.where(hit, t, -b)  # a miss: the closest approach
        r = m + t[:, None] * v
        n = r / art.radius
        if not hit.all():
            n[~hit] = r[~hit] / np.maximum(np.linalg.norm(r[~hit], axis=1, keepdims=True), 1e-300)
        self._xl, self._local = x.copy(), (t, E[:3, 3], v, n)
        return self._local

    def cosines(self, x: np.ndarray) -> np.ndarray:
        """``(K,)`` ``|n . u|`` of every return at ``x`` (the incidence; frame-free)."""
        if self.kernel is not None:
            return self.kernel.cosines(x)
        if isinstance(self.prior.artefact, SphereArtefact):
            _, _, v, n = self.local(x)
            return np.abs(np.einsum("ij,ij->i", n, v))
        _, _, u, n = self.evaluate(x)
        return np.abs(np.einsum("ij,ij->i", n, u))

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(t, origins, directions, normals)`` at ``x``.

        Ranges ``(K,)`` (m; a ray that misses a sphere gets the range of its closest approach, continuous at
        tangency), world origins, directions, normals ``(K, 3)``.
        """
        if self._x is not None and np.array_equal(x, self._x):
            return self._cache
        R0, p0 = self.R0, self.p0
        if isinstance(self.prior.artefact, SphereArtefact):
            t, tE, v, n_s = self.local(x)
            o = p0 + R0 @ tE
            u = np.einsum("kij,kj->ki", R0, v)
            n = np.einsum("kij,kj->ki", R0, n_s)
        else:
            E = np.array(pin.exp6(pin.Motion(x[:6])).homogeneous)
            art = self.prior.artefact.moved(x[6:])
            o = p0 + R0 @ E[:3, 3]
            u = np.einsum("kij,kj->ki", R0, self.rays @ E[:3, :3].T)
            t, n = art.intersect(o, u)
        self._x, self._cache = x.copy(), (t, o, u, n)
        return self._cache

    def ranges(self, x: np.ndarray) -> np.ndarray:
        """``(K,)`` predicted ranges at ``x`` (m)."""
        if self.kernel is not None:
            return self.kernel.ranges(x)
        if isinstance(self.prior.artefact, SphereArtefact):
            return self.local(x)[0]
        return self.evaluate(x)[0]

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """``(K, 9)`` derivative of the predicted ranges w.r.t. ``x`` (m per m or rad)."""
        if self.kernel is not None:
            return self.kernel.jacobian_t(x).T
        E = np.array(pin.exp6(pin.Motion(x[:6])).homogeneous)
        J = np.empty((len(self.rays), 9))
        if isinstance(self.prior.artefact, SphereArtefact):
            # range_derivatives in the scanner frame: dt/do = -n/(n.u) (the cosine bounded at MIN_COS), dt/du = t dt/do,
            # dt/da = n/(n.u) (the centre moves the surface; world axes)
            t, _, v, n_s = self.local(x)
            nu = np.einsum("ij,ij->i", n_s, v)[:, None]
            nu = np.where(nu < 0, np.minimum(nu, -MIN_COS), np.maximum(nu, MIN_COS))
            a = (-n_s / nu) @ E[:3, :3]
            b = a * t[:, None]
            J[:, 6:] = np.einsum("kij,kj->ki", self.R0, n_s / nu)
        else:
            t, o, u, n = self.evaluate(x)
            dt_do, dt_du, dt_da = range_derivatives(self.prior.artefact, o, u, t, n, x[6:])
            # per unit shift / turn of the scanner frame: R^T dt/do, and u_s x (R^T dt/du) (du = R (w x u_s))
            a = np.einsum("kji,kj->ki", self.R0, dt_do) @ E[:3, :3]
            b = np.einsum("kji,kj->ki", self.R0, dt_du) @ E[:3, :3]
            J[:, 6:] = dt_da
        u_s = self.rays  # u_s x b, written out (np.cross is several times slower on (K, 3))
        J6 = np.empty((len(u_s), 6))
        J6[:, :3] = a
        J6[:, 3] = u_s[:, 1] * b[:, 2] - u_s[:, 2] * b[:, 1]
        J6[:, 4] = u_s[:, 2] * b[:, 0] - u_s[:, 0] * b[:, 2]
        J6[:, 5] = u_s[:, 0] * b[:, 1] - u_s[:, 1] * b[:, 0]
        J[:, :6] = J6 @ np.array(pin.Jexp6(pin.Motion(x[:6])))
        return J
