"""The hand-eye's sphere ranges, incidences and their derivatives through compiled loops (the fast path).

The same quantities as :class:`~bushing_pin.calibration.hand_eye.measurement.RangeModel`'s reference arithmetic
(module docstring there), reordered so that a return costs a few scalar operations in one pass
(:mod:`~bushing_pin.calibration.hand_eye.kernel_jit`):

* the sphere's centre is moved into each profile's *corrected* scanner frame once per profile,
  ``m'_k = E_R^T (E_t - R_k^T (c - p_k))`` (``E = exp6(psi)``), so the ray ``u_i`` needs no rotation:
  ``b = u . m'``, ``t = -b - sqrt(b^2 - |m'|^2 + r^2)`` (a miss: ``t = -b``, the closest approach);
* the surface point relative to the centre ``q = m' + t u`` (corrected frame) gives the normal ``q / r``
  and the incidence ``n . v = (b + t |u|^2) / r``;
* the Jacobian's row of a return is ``dt/dpsi = -Jexp6^T [w; t (u x w)]`` with ``w = q / (r nu)`` (``nu`` the
  incidence bounded at :data:`~bushing_pin.calibration.hand_eye.artefact.MIN_COS`) and ``dt/dc = R_k E_R w``;
* the solver needs the Jacobian only through its normal equations: :meth:`SphereKernel.normal` gives each
  profile's ``J_k^T J_k`` and ``J_k^T f_k`` from a ``(4, 4)`` Gram matrix of ``[a, t a u]`` per profile
  (``a = 1 / (r nu)``), never forming the rows.

``exp6`` and ``Jexp6`` of the twist come from pinocchio, once per ``psi`` (:func:`twist`, shared with the
scanner origin's prior rows). A subset takes rows of the per-return arrays, and of the evaluation at its
parent's last ``x`` (the selection refits from the solution it judged the returns at: the same numbers, return
by return); the evaluation at the last ``x`` is cached (the solver asks for the ranges, then the normal
equations, at the same ``x``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from bushing_pin.calibration.hand_eye import kernel_jit
from bushing_pin.calibration.hand_eye.artefact import MIN_COS, SphereArtefact

_TWIST: tuple = (None, ())


def twist(psi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(E_R (3, 3), E_t (3,), Jexp6 (6, 6), Jexp6^T (6, 6))`` of ``E = exp6(psi)`` (contiguous; the last kept).

    Args:
        psi: ``(6,)`` the twist ``[v; w]`` (m, rad).
    """
    global _TWIST
    psi = np.ascontiguousarray(psi, dtype=np.float64)
    key = psi.tobytes()
    last = _TWIST
    if last[0] == key:
        return last[1]
    m = pin.Motion(psi)
    E = pin.exp6(m)
    J = np.array(pin.Jexp6(m))
    value = (np.ascontiguousarray(E.rotation), np.ascontiguousarray(E.translation), J, np.ascontiguousarray(J.T))
    _TWIST = (key, value)
    return value


_NONE = np.zeros(0)


class SphereKernel:
    """Ranges, incidences and the normal equations of returns on a sphere (module docstring).

    Args:
        R: ``(P, 3, 3)`` the model's scanner rotation at every profile (before ``psi``).
        p: ``(P, 3)`` the scanner's origin at every profile (m).
        rays: ``(K, 3)`` ray directions in the scanner frame (unit).
        profile: ``(K,)`` profile index of every return.
        sphere: the artefact as measured (``x[6:]`` moves its centre).

    Attributes:
        sorted: whether the returns are in profile order (as scanned); the loops do not need it.
        planar: every ray has ``u_y = 0`` (a fan in the scanner's x-z plane: every profiler here).
    """

    def __init__(
        self,
        R: np.ndarray,
        p: np.ndarray,
        rays: np.ndarray,
        profile: np.ndarray,
        sphere: SphereArtefact,
        *,
        _sorted: bool | None = None,
        _planar: bool | None = None,
    ) -> None:
        self.R = np.ascontiguousarray(R, dtype=np.float64)
        self.p = np.ascontiguousarray(p, dtype=np.float64)
        self.u = np.ascontiguousarray(rays, dtype=np.float64)  # (K, 3)
        self.profile = np.ascontiguousarray(profile, dtype=np.int64)
        self.sphere = sphere
        self._centre = np.ascontiguousarray(sphere.centre, dtype=np.float64)
        if _sorted is None:
            _sorted = bool(len(self.profile) < 2 or np.all(self.profile[1:] >= self.profile[:-1]))
        self.sorted = _sorted
        self.planar = bool(not np.any(self.u[:, 1])) if _planar is None else _planar
        self._xc: bytes | None = None
        self._state: tuple = ()
        self._xn: bytes | None = None
        self._fn: bytes | None = None
        self._normal: tuple = ()

    def subset(self, keep: np.ndarray, *, ascending: bool = False) -> SphereKernel:
        """The kernel of some of its returns (``keep``: mask or indices; ``ascending``: indices known ascending).

        The evaluation at the last ``x`` is taken along (its rows): the subset's own, number for number.
        """
        mask = np.asarray(keep).dtype == bool
        rows = np.flatnonzero(keep) if mask else np.asarray(keep, dtype=np.int64)
        in_order = self.sorted and (mask or ascending or len(rows) < 2 or bool(np.all(rows[1:] > rows[:-1])))
        u = np.take(self.u, rows, axis=0)  # several times quicker than u[rows] on (K, 3)
        profile = np.take(self.profile, rows)
        out = SphereKernel(self.R, self.p, u, profile, self.sphere, _sorted=in_order, _planar=self.planar or None)
        out._centre = self._centre
        if self._xc is not None:
            t, cos, rho, mp, ER, Et = self._state
            out._xc, out._state = self._xc, (np.take(t, rows), np.take(cos, rows), np.take(rho, rows), mp, ER, Et)
        return out

    def _at(self, x: np.ndarray) -> tuple:
        """``(t (K,), cos (K,), rho (K,), m'_k (P, 3), E_R (3, 3), E_t (3,))`` at ``x`` (cached for the last ``x``).

        ``rho`` is the radius at a hit and ``|q|`` at a miss (the normal is ``q / rho``), ``cos`` the signed
        incidence ``n . u``.
        """
        x = np.asarray(x, dtype=np.float64)
        key = x.tobytes()
        if key == self._xc:
            return self._state
        self.residuals(x, _NONE, 1.0)
        return self._state

    def residuals(self, x: np.ndarray, measured: np.ndarray, sigma: float) -> np.ndarray:
        """``(K,)`` ``(measured - t) / sigma`` at ``x`` (``measured`` ``(K,)`` m, or ``(0,)``; cached)."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        if len(measured) and x.tobytes() == self._xc:  # evaluated here (or by the parent, at its last x)
            f = np.subtract(measured, self._state[0])
            f /= sigma
            return f
        ER, Et, _, _ = twist(x[:6])
        t, cos, rho, mp, f = kernel_jit.sphere_ranges(
            self.R, self.p, self._centre + x[6:], float(self.sphere.radius), ER, Et, self.u, self.profile,
            np.ascontiguousarray(measured, dtype=np.float64), float(sigma),
        )  # fmt: skip
        self._xc, self._state = x.tobytes(), (t, cos, rho, mp, ER, Et)
        return f

    def ranges(self, x: np.ndarray) -> np.ndarray:
        """``(K,)`` predicted ranges at ``x`` (m)."""
        return self._at(x)[0]

    def cosines(self, x: np.ndarray) -> np.ndarray:
        """``(K,)`` ``|n . u|`` at ``x``."""
        return np.abs(self._at(x)[1])

    @staticmethod
    def _jexp6_t(x: np.ndarray) -> np.ndarray:
        """``(6, 6)`` ``Jexp6(psi)^T`` (contiguous)."""
        return twist(np.asarray(x[:6], dtype=np.float64))[3]

    def jacobian_t(self, x: np.ndarray) -> np.ndarray:
        """``(9, K)`` the derivative of the ranges w.r.t. ``x = [psi; dc]``, transposed (m per m or rad)."""
        t, cos, rho, mp, ER, _ = self._at(x)
        return kernel_jit.sphere_jacobian_t(
            t, cos, rho, self.u, self.profile, mp, self.R, ER, self._jexp6_t(x), MIN_COS
        )

    def normal(self, x: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(profiles (m,), H (m, 9, 9), g (m, 9))``: ``J_k^T J_k`` and ``J_k^T f_k`` of each profile with returns.

        ``J`` is :meth:`jacobian_t` transposed (the ranges' derivative, m per m or rad), ``f`` ``(K,)`` any
        weights of the returns (the solver's residuals); the rows are never formed
        (:func:`~bushing_pin.calibration.hand_eye.kernel_jit.sphere_normal`). Cached for the last ``(x, f)``.
        """
        return self.normal_sums(x, f)[:3]

    def normal_sums(self, x: np.ndarray, f: np.ndarray) -> tuple:
        """:meth:`normal` and the sums over the profiles: ``(profiles, H, g, H_sum (9, 9), g_sum (9,))``."""
        f = np.ascontiguousarray(f, dtype=np.float64)
        key, fkey = np.asarray(x, dtype=np.float64).tobytes(), f.tobytes()
        if key == self._xn and fkey == self._fn:
            return self._normal
        t, cos, rho, mp, ER, _ = self._at(x)
        self._normal = kernel_jit.sphere_normal(
            t, cos, rho, self.u, self.profile, f, mp, self.R, ER, self._jexp6_t(x), MIN_COS, self.planar
        )
        self._xn, self._fn = key, fkey
        return self._normal
