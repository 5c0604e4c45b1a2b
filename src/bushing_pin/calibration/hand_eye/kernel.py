"""The hand-eye's sphere ranges and their Jacobian from per-ray component arrays (the fast path).

The same quantities as :class:`~bushing_pin.calibration.hand_eye.measurement.RangeModel`'s reference arithmetic
(module docstring there), reordered so that a return costs only a few contiguous ``(K,)`` operations:

* the sphere's centre is moved into each profile's *corrected* scanner frame once per profile,
  ``m'_k = E_R^T (E_t - R_k^T (c - p_k))`` (``E = exp6(psi)``), so the ray ``u_i`` needs no rotation:
  ``b = u . m'``, ``t = -b - sqrt(b^2 - |m'|^2 + r^2)`` (a miss: ``t = -b``, the closest approach);
* the surface point relative to the centre ``q = m' + t u`` (corrected frame) gives the normal ``q / r``
  and the incidence ``n . v = (b + t |u|^2) / r``;
* the Jacobian is built transposed, ``(9, K)``: ``dt/dpsi = -[w, t (u x w)] Jexp6`` with ``w = q / (r nu)``
  (``nu`` the incidence bounded at :data:`~bushing_pin.calibration.hand_eye.artefact.MIN_COS`), and
  ``dt/dc = R_k E_R w``, one ``(3, 3) @ (3, K_k)`` product per profile when the returns are sorted by
  profile (as scanned), else from the rotations gathered per return once;
* the solver needs the Jacobian only through its normal equations: :meth:`SphereKernel.normal` gives each
  profile's ``J_k^T J_k`` and ``J_k^T f_k`` without forming the rows. A return's row is ``T_k v_i`` with
  ``v_i = [a, b u_i]`` (``a = 1 / (r nu)``, ``b = t a``: ``w = a m'_k + b u``, ``t (u x w) = b (u x m'_k)``)
  and ``T_k`` ``(9, 4)`` per profile, so the sums are ``T_k V_k T_k^T``, ``V_k`` the Gram matrix of
  ``[v_i; f_i]`` over the profile's block (each product of two rows summed over every block at once,
  :func:`numpy.add.reduceat`; a fan in the scanner's x-z plane has ``u_y = 0`` and one row less);
* the per-profile values reach the returns by :func:`numpy.repeat` of the profiles' counts (sorted) or a
  gather. A subset slices the per-return arrays (contiguous copies), it does not rebuild them.
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin

from bushing_pin.calibration.hand_eye.artefact import MIN_COS, SphereArtefact


@functools.cache
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The upper triangle's ``(rows, columns)`` of an ``(n, n)`` matrix (:func:`numpy.triu_indices`, kept)."""
    return np.triu_indices(n)


class SphereKernel:
    """Ranges, incidences and the transposed Jacobian of returns on a sphere (module docstring).

    Args:
        R: ``(P, 3, 3)`` the model's scanner rotation at every profile (before ``psi``).
        p: ``(P, 3)`` the scanner's origin at every profile (m).
        rays: ``(K, 3)`` ray directions in the scanner frame (unit).
        profile: ``(K,)`` profile index of every return.
        sphere: the artefact as measured (``x[6:]`` moves its centre).
    """

    def __init__(
        self,
        R: np.ndarray,
        p: np.ndarray,
        rays: np.ndarray | None,
        profile: np.ndarray,
        sphere: SphereArtefact,
        *,
        _gathered: tuple | None = None,
    ) -> None:
        self.R, self.p, self.profile, self.sphere = R, p, profile, sphere
        if _gathered is None:
            u = np.ascontiguousarray(np.asarray(rays, dtype=float).T)  # (3, K)
            self.uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
            # returns sorted by profile (as scanned): per-profile blocks instead of per-return gathers
            self.sorted = bool(len(profile) == 0 or np.all(np.diff(profile) >= 0))
        else:
            u, self.uu, self.sorted = _gathered[0], _gathered[2], _gathered[3]
        self.u = u
        # a fan in the scanner's x-z plane (every profiler here): the y components are zero, one row less to sum
        self._cols = [0, 1, 3] if len(u[1]) and not np.any(u[1]) else [0, 1, 2, 3]
        counts = np.bincount(profile, minlength=len(R))
        self.counts = counts if self.sorted else None
        self.bounds = np.concatenate([[0], np.cumsum(counts)]) if self.sorted else None
        # the returns in profile order, and where each profile's block starts (the normal equations' sums)
        self._order = None if self.sorted else np.argsort(profile, kind="stable")
        self._blocks = np.concatenate([[0], np.cumsum(counts)])
        self._present = np.flatnonzero(counts > 0)
        self.Rg: np.ndarray | None = None
        if not self.sorted:
            self.Rg = (
                _gathered[1]
                if _gathered is not None and _gathered[1] is not None
                else np.ascontiguousarray(R.reshape(len(R), 9).T[:, profile])  # (9, K): R_k row-major per return
            )
        self._x: np.ndarray | None = None
        self._state: tuple = ()
        self._xc: bytes | None = None
        self._core_state: tuple = ()
        self._incidence: tuple | None = None
        self._xn: bytes | None = None
        self._fn: bytes | None = None
        self._normal: tuple = ()

    def subset(self, keep: np.ndarray) -> SphereKernel:
        """The kernel of some of its returns (``keep``: mask or indices; the gathered arrays sliced, not rebuilt)."""
        mask = np.asarray(keep).dtype == bool
        rows = np.flatnonzero(keep) if mask else np.asarray(keep, dtype=int)
        out = SphereKernel(
            self.R,
            self.p,
            None,
            self.profile[rows],
            self.sphere,
            _gathered=(
                np.take(self.u, rows, axis=1),
                None if self.Rg is None else np.take(self.Rg, rows, axis=1),
                self.uu[rows],
                bool(self.sorted and (mask or len(rows) == 0 or np.all(np.diff(rows) > 0))),  # a mask keeps the order
            ),
        )
        if self._xc is not None:  # the ranges at the last x, sliced: what the subset would compute, element by element
            t, b, hit, ER, mp = self._core_state
            sub = None if hit is None else hit[rows]
            sub = None if sub is None or sub.all() else sub
            out._xc, out._core_state = self._xc, (t[rows], b[rows], sub, ER, mp)
            if self._incidence is not None:
                cos, rho = self._incidence
                out._incidence = (cos[rows], self.sphere.radius if sub is None or isinstance(rho, float) else rho[rows])
        return out

    def _core(self, x: np.ndarray) -> tuple:
        """``(t (K,), b (K,), hit (K,) or None: all hit, E_R (3, 3), m'_k (P, 3))`` at ``x`` (cached).

        Only what a range needs (the residual of a trial step); the incidence and the Jacobian's terms follow
        from it (:meth:`state`, :meth:`normal`).
        """
        key = np.asarray(x, dtype=float).tobytes()
        if key == self._xc:
            return self._core_state
        E = np.array(pin.exp6(pin.Motion(x[:6])).homogeneous)
        ER, Et = E[:3, :3], E[:3, 3]
        centre = self.sphere.centre + np.asarray(x[6:], dtype=float)
        cs = np.einsum("pji,pj->pi", self.R, centre - self.p)  # the centre in each profile's scanner frame
        mp = (Et - cs) @ ER  # (P, 3): E_R^T (E_t - cs_k), the ray origin relative to the centre, corrected frame
        b = self._along(mp)
        radius = self.sphere.radius
        t = b * b
        t -= self._per_return(np.einsum("pi,pi->p", mp, mp) - radius**2)  # the discriminant
        with np.errstate(invalid="ignore"):
            np.sqrt(t, out=t)
            t += b
            np.negative(t, out=t)  # -b - sqrt(disc); NaN where the discriminant is negative
            every = bool(len(t) == 0 or t.min() > 0)  # (NaN is not)
            hit = None if every else t > 0
        if hit is not None:
            t = np.where(hit, t, -b)  # a miss: the closest approach
        self._xc, self._core_state = key, (t, b, hit, ER, mp)
        self._incidence = None
        return self._core_state

    def _cos(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray | float]:
        """``(cos (K,), rho (K,) or the radius)`` at ``x``: the signed incidence and the normal's length."""
        t, b, hit, _, mp = self._core(x)
        if self._incidence is not None:
            return self._incidence
        radius = self.sphere.radius
        rho: np.ndarray | float = radius
        if hit is not None:
            q = self._per_return(np.ascontiguousarray(mp.T)) + t * self.u
            rho = np.where(hit, radius, np.maximum(np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]), 1e-300))
        cos = t * self.uu
        cos += b
        cos /= rho
        self._incidence = (cos, rho)
        return self._incidence

    def state(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(t (K,), q (3, K), rho (K,), cos (K,), E_R (3, 3))`` at ``x`` (module docstring; cached per ``x``).

        ``rho`` is the radius at a hit and ``|q|`` at a miss (the normal is ``q / rho``), ``cos`` the signed
        incidence ``n . v``.
        """
        if self._x is not None and np.array_equal(x, self._x):
            return self._state
        t, _, _, ER, mp = self._core(x)
        cos, rho = self._cos(x)
        q = self._per_return(np.ascontiguousarray(mp.T)) + t * self.u
        self._x, self._state = x.copy(), (t, q, np.broadcast_to(rho, t.shape), cos, ER)
        return self._state

    def _along(self, mp: np.ndarray) -> np.ndarray:
        """``(K,)`` ``b = u_i . m'_k``: each ray along its profile's ``m'_k`` (``mp`` ``(P, 3)``).

        A planar fan's ``u_y = 0`` term is left out (it adds zeros); the ``(3, K)`` ``m'`` is not formed.
        """
        rows = (0, 2) if len(self._cols) == 3 else (0, 1, 2)
        b = self.u[rows[0]] * self._per_return(mp[:, rows[0]])
        for i in rows[1:]:
            b += self.u[i] * self._per_return(mp[:, i])
        return b

    def _per_return(self, a: np.ndarray) -> np.ndarray:
        """``(..., K)`` the per-profile values ``a`` ``(..., P)`` at every return."""
        if self.counts is not None:
            return np.repeat(a, self.counts, axis=-1)
        return a[..., self.profile]

    def ranges(self, x: np.ndarray) -> np.ndarray:
        """``(K,)`` predicted ranges at ``x`` (m)."""
        return self._core(x)[0]

    def cosines(self, x: np.ndarray) -> np.ndarray:
        """``(K,)`` ``|n . u|`` at ``x``."""
        return np.abs(self._cos(x)[0])

    def jacobian_t(self, x: np.ndarray) -> np.ndarray:
        """``(9, K)`` the derivative of the ranges w.r.t. ``x = [psi; dc]``, transposed (m per m or rad)."""
        t, q, rho, cos, ER = self.state(x)
        nu = np.where(cos < 0, np.minimum(cos, -MIN_COS), np.maximum(cos, MIN_COS))
        w = q / (rho * nu)  # E_R^T n / nu, (3, K)
        u = self.u
        G = np.empty((6, len(t)))
        G[:3] = w
        tw = w * t
        G[3] = u[1] * tw[2] - u[2] * tw[1]
        G[4] = u[2] * tw[0] - u[0] * tw[2]
        G[5] = u[0] * tw[1] - u[1] * tw[0]
        JT = np.empty((9, len(t)))
        JT[:6] = -(np.array(pin.Jexp6(pin.Motion(x[:6]))).T @ G)
        if self.bounds is not None and self.counts is not None:  # R_k E_R w per profile block
            M = self.R @ ER
            b = self.bounds
            for k in np.flatnonzero(self.counts):
                np.matmul(M[k], w[:, b[k] : b[k + 1]], out=JT[6:, b[k] : b[k + 1]])
            return JT
        Ew = ER @ w  # n / nu in the uncorrected scanner frame
        Rg = self.Rg
        assert Rg is not None
        for i in range(3):
            JT[6 + i] = Rg[3 * i] * Ew[0] + Rg[3 * i + 1] * Ew[1] + Rg[3 * i + 2] * Ew[2]
        return JT

    def normal(self, x: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(profiles (m,), H (m, 9, 9), g (m, 9))``: ``J_k^T J_k`` and ``J_k^T f_k`` of each profile with returns.

        ``J`` is :meth:`jacobian_t` transposed (the ranges' derivative, m per m or rad), ``f`` ``(K,)`` any
        weights of the returns (the solver's residuals). The rows are never formed: a return's row is
        ``T_k v_i``, ``v_i = [a, b u_i]`` (``a = 1 / (rho nu)``, ``b = t a``; module docstring: ``w = a m'_k + b u``,
        ``t (u x w) = b (u x m'_k)``) and ``T_k`` ``(9, 4)`` per profile, so the sums are ``T_k V_k T_k^T`` and
        ``T_k (V_k f_k)`` with ``V_k`` the ``(4, 4)`` Gram matrix of the ``v_i`` over the profile (``(3, 3)`` for
        a fan in the scanner's x-z plane, ``u_y = 0``: every profiler here). Cached per ``(x, f)``.
        """
        key, fkey = np.asarray(x, dtype=float).tobytes(), np.asarray(f, dtype=float).tobytes()
        if key == self._xn and fkey == self._fn:
            return self._normal
        t, _, _, ER, mp = self._core(x)
        cos, rho = self._cos(x)
        nu = np.abs(cos)  # the incidence bounded at MIN_COS, its sign kept
        np.maximum(nu, MIN_COS, out=nu)
        np.copysign(nu, cos, out=nu)
        cols = self._cols
        m = len(cols)
        Z = np.empty((m, len(t)))
        if isinstance(rho, float):
            np.divide(1.0 / rho, nu, out=Z[0])  # a = 1 / (rho nu)
        else:
            np.multiply(nu, rho, out=Z[0])
            np.divide(1.0, Z[0], out=Z[0])
        if m == 4:
            np.multiply(self.u, t * Z[0], out=Z[1:4])  # b u = t a u
        else:
            np.multiply(self.u[0::2], t * Z[0], out=Z[1:3])
        if self._order is not None:
            Z, f = Z[:, self._order], np.asarray(f)[self._order]
        present = self._present
        V, v = self._gram(Z, f)
        T = self._transform(x, ER, mp[present], self.R[present])[:, :, cols]
        H = (T @ V) @ T.transpose(0, 2, 1)
        g = (T @ v[:, :, None])[:, :, 0]
        self._xn, self._fn, self._normal = key, fkey, (present, H, g)
        return self._normal

    def _gram(self, Z: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(Z_k Z_k^T (m, n, n), Z_k f_k (m, n))`` over each present profile's block (returns in profile order).

        ``Z`` ``(n, K)``, ``f`` ``(K,)``. The ``n (n + 1) / 2 + n`` distinct products of rows, each summed over
        the blocks at once (:func:`numpy.add.reduceat`): a few passes over ``K`` instead of a small product per
        profile.
        """
        n, P = len(Z), len(self._present)
        V, v = np.empty((P, n, n)), np.empty((P, n))
        if not P:
            return V, v
        iu, ju = _pairs(n)
        prod = np.empty((len(iu) + n, Z.shape[1]))
        for c, (i, j) in enumerate(zip(iu, ju, strict=True)):
            np.multiply(Z[i], Z[j], out=prod[c])
        np.multiply(Z, f, out=prod[len(iu) :])
        sums = np.add.reduceat(prod, self._blocks[self._present], axis=1).T  # blocks of absent profiles are empty
        V[:, iu, ju] = sums[:, : len(iu)]
        V[:, ju, iu] = sums[:, : len(iu)]
        v[:] = sums[:, len(iu) :]
        return V, v

    @staticmethod
    def _transform(x: np.ndarray, ER: np.ndarray, mp: np.ndarray, R: np.ndarray) -> np.ndarray:
        """``(m, 9, 4)`` ``T_k``: a return's Jacobian row from ``[a, b u]`` (:meth:`normal`) at profiles ``m'_k``.

        ``[w; u x (t w)] = L_k [a; b u]`` with ``L_k = [[m'_k, I], [0, -[m'_k]x]]`` (``w = a m' + b u``,
        ``b u x m' = -[m']x (b u)``); the scanner rows are ``-Jexp6^T L_k = [-A m'_k, B [m'_k]x - A]`` with
        ``Jexp6^T = [A, B]`` (a row ``b_i`` of ``B`` gives ``b_i^T [m']x = (b_i x m')^T``), the centre's rows
        ``R_k E_R [m'_k, I]`` (``dt/dc = R_k E_R w``).
        """
        JT = np.array(pin.Jexp6(pin.Motion(x[:6]))).T
        A, B = JT[:, :3], JT[:, 3:]
        m0, m1, m2 = mp[:, 0, None], mp[:, 1, None], mp[:, 2, None]  # (m, 1): against the rows of B
        T = np.empty((len(mp), 9, 4))
        T[:, :6, 0] = -(mp @ A.T)
        T[:, :6, 1] = B[:, 1] * m2 - B[:, 2] * m1 - A[:, 0]
        T[:, :6, 2] = B[:, 2] * m0 - B[:, 0] * m2 - A[:, 1]
        T[:, :6, 3] = B[:, 0] * m1 - B[:, 1] * m0 - A[:, 2]
        M = R @ ER
        T[:, 6:, 0] = np.einsum("pij,pj->pi", M, mp)
        T[:, 6:, 1:] = M
        return T
