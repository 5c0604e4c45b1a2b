"""Compiled loops of the hand-eye's sphere model: ranges, incidences and per-profile normal equations.

The arithmetic of :class:`~bushing_pin.calibration.hand_eye.kernel.SphereKernel` (its module docstring), one
pass over the returns each, without temporaries:

* :func:`sphere_ranges` moves the sphere's centre into each profile's *corrected* scanner frame once,
  ``m'_k = E_R^T (E_t - R_k^T (c - p_k))`` (``E = exp6(psi)``), then for a return on ray ``u`` of profile
  ``k``: ``b = u . m'_k``, ``disc = b^2 - (|m'_k|^2 - r^2)``, ``t = -b - sqrt(disc)`` where ``disc >= 0``
  and ``t > 0`` (a hit, ``rho = r``), else the closest approach ``t = -b`` (``rho = |m'_k + t u|``); the
  signed incidence is ``cos = (b + t |u|^2) / rho``;
* :func:`sphere_normal` sums each profile's ``J_k^T J_k`` and ``J_k^T f_k`` without forming a row: a return's
  row is ``T_k z`` with ``z = [a, t a u]``, ``a = 1 / (rho nu)`` (``nu`` the incidence bounded away from zero
  at ``min_cos``, its sign kept), so the profile needs only the ``(4, 4)`` Gram matrix ``V_k = sum z z^T`` and
  ``v_k = sum z f``; then ``J_k^T J_k = T_k V_k T_k^T`` and ``J_k^T f_k = T_k v_k`` with
  ``T_k = [[-A m'_k, B [m'_k]x - A], [M_k m'_k, M_k]]`` (``Jexp6^T = [A, B]``, ``M_k = R_k E_R``);
* :func:`sphere_jacobian_t` writes the rows themselves, transposed ``(9, K)``: ``w = q / (rho nu)`` with
  ``q = m'_k + t u``, ``dt/dpsi = -Jexp6^T [w; u x (t w)]``, ``dt/dc = M_k w``.

``exp6`` and ``Jexp6`` of the ``(6,)`` twist are computed by the caller (pinocchio) and passed in. Every
operation happens in the order written (no ``fastmath``): the answers do not depend on the CPU.
"""

from __future__ import annotations

import math

import numpy as np

from bushing_pin.jit import kernel


@kernel
def sphere_ranges(
    R: np.ndarray,
    p: np.ndarray,
    centre: np.ndarray,
    radius: float,
    ER: np.ndarray,
    Et: np.ndarray,
    u: np.ndarray,
    profile: np.ndarray,
    measured: np.ndarray,
    sigma: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Ranges and signed incidences of rays on a sphere (module docstring), and the whitened residuals.

    Args:
        R: ``(P, 3, 3)`` the model's scanner rotation at every profile (before ``psi``).
        p: ``(P, 3)`` the scanner's origin at every profile (m).
        centre: ``(3,)`` the sphere's centre (m, world).
        radius: its radius (m).
        ER: ``(3, 3)`` the rotation of ``exp6(psi)``.
        Et: ``(3,)`` the translation of ``exp6(psi)`` (m).
        u: ``(K, 3)`` ray directions in the scanner frame.
        profile: ``(K,)`` int64 profile of every return.
        measured: ``(K,)`` the measured ranges (m), or ``(0,)``: no residuals.
        sigma: the range noise the residuals are whitened by (m).

    Returns:
        ``(t (K,), cos (K,), rho (K,), mp (P, 3), f)``: the ranges (m; a miss: its closest approach), the signed
        incidence ``n . u``, the normal's length (``radius`` at a hit, m), ``m'_k`` (m), and
        ``f = (measured - t) / sigma`` ``(K,)`` (``(0,)`` without ``measured``).
    """
    P, K = R.shape[0], u.shape[0]
    mp = np.empty((P, 3))
    mm = np.empty(P)
    for k in range(P):
        d0, d1, d2 = centre[0] - p[k, 0], centre[1] - p[k, 1], centre[2] - p[k, 2]
        e0 = Et[0] - (R[k, 0, 0] * d0 + R[k, 1, 0] * d1 + R[k, 2, 0] * d2)
        e1 = Et[1] - (R[k, 0, 1] * d0 + R[k, 1, 1] * d1 + R[k, 2, 1] * d2)
        e2 = Et[2] - (R[k, 0, 2] * d0 + R[k, 1, 2] * d1 + R[k, 2, 2] * d2)
        for j in range(3):
            mp[k, j] = e0 * ER[0, j] + e1 * ER[1, j] + e2 * ER[2, j]
        mm[k] = mp[k, 0] * mp[k, 0] + mp[k, 1] * mp[k, 1] + mp[k, 2] * mp[k, 2] - radius * radius
    t = np.empty(K)
    cos = np.empty(K)
    rho = np.empty(K)
    for i in range(K):
        k = profile[i]
        u0, u1, u2 = u[i, 0], u[i, 1], u[i, 2]
        m0, m1, m2 = mp[k, 0], mp[k, 1], mp[k, 2]
        b = u0 * m0 + u1 * m1 + u2 * m2
        disc = b * b - mm[k]
        ti = -b
        hit = False
        if disc >= 0.0:
            ti = -b - math.sqrt(disc)
            hit = ti > 0.0
            if not hit:
                ti = -b
        if hit:
            ri = radius
        else:
            q0, q1, q2 = m0 + ti * u0, m1 + ti * u1, m2 + ti * u2
            ri = max(math.sqrt(q0 * q0 + q1 * q1 + q2 * q2), 1e-300)
        t[i] = ti
        rho[i] = ri
        cos[i] = (b + ti * (u0 * u0 + u1 * u1 + u2 * u2)) / ri
    f = np.empty(K if len(measured) == K else 0)
    for i in range(len(f)):
        f[i] = (measured[i] - t[i]) / sigma
    return t, cos, rho, mp, f


@kernel
def sphere_normal(
    t: np.ndarray,
    cos: np.ndarray,
    rho: np.ndarray,
    u: np.ndarray,
    profile: np.ndarray,
    f: np.ndarray,
    mp: np.ndarray,
    R: np.ndarray,
    ER: np.ndarray,
    JeT: np.ndarray,
    min_cos: float,
    planar: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Each profile's ``J_k^T J_k`` and ``J_k^T f_k`` of the range rows, in one pass over the returns; their sums.

    Args:
        t: ``(K,)`` ranges (m), from :func:`sphere_ranges`.
        cos: ``(K,)`` signed incidences, from :func:`sphere_ranges`.
        rho: ``(K,)`` the normals' lengths (m), from :func:`sphere_ranges`.
        u: ``(K, 3)`` ray directions in the scanner frame.
        profile: ``(K,)`` int64 profile of every return (any order).
        f: ``(K,)`` weights of the returns (the solver's residuals).
        mp: ``(P, 3)`` ``m'_k`` from :func:`sphere_ranges` (m).
        R: ``(P, 3, 3)`` the model's scanner rotations.
        ER: ``(3, 3)`` the rotation of ``exp6(psi)``.
        JeT: ``(6, 6)`` ``Jexp6(psi)^T``.
        min_cos: the incidence's bound (the Jacobian's, not a selection).
        planar: every ray has ``u_y = 0`` (a fan in the scanner's x-z plane): the sums of ``z_2`` are zero.

    Returns:
        ``(profiles (m,) int64, H (m, 9, 9), g (m, 9), H_sum (9, 9), g_sum (9,))`` over the profiles with
        returns, ascending (the rows are derivatives of the ranges: m per m or rad); the sums over the
        profiles in that order (as ``H.sum(axis=0)``).
    """
    P, K = mp.shape[0], t.shape[0]
    V = np.zeros((P, 4, 4))
    v = np.zeros((P, 4))
    counts = np.zeros(P, dtype=np.int64)
    i = 0
    while i < K:  # a run of returns of one profile (the whole profile when sorted), summed in scalars
        k = profile[i]
        s00 = s01 = s02 = s03 = s11 = s12 = s13 = s22 = s23 = s33 = 0.0
        g0 = g1 = g2 = g3 = 0.0
        start = i
        while planar and i < K and profile[i] == k:  # u_y = 0: the sums with z2 are zeros, left out
            c = cos[i]
            nu = min(c, -min_cos) if c < 0.0 else max(c, min_cos)
            z0 = 1.0 / (rho[i] * nu)
            ta = t[i] * z0
            z1, z3 = ta * u[i, 0], ta * u[i, 2]
            fi = f[i]
            s00 += z0 * z0
            s01 += z0 * z1
            s03 += z0 * z3
            s11 += z1 * z1
            s13 += z1 * z3
            s33 += z3 * z3
            g0 += z0 * fi
            g1 += z1 * fi
            g3 += z3 * fi
            i += 1
        while not planar and i < K and profile[i] == k:
            c = cos[i]
            nu = min(c, -min_cos) if c < 0.0 else max(c, min_cos)  # bounded away from zero, the sign kept
            z0 = 1.0 / (rho[i] * nu)
            ta = t[i] * z0
            z1, z2, z3 = ta * u[i, 0], ta * u[i, 1], ta * u[i, 2]
            fi = f[i]
            s00 += z0 * z0
            s01 += z0 * z1
            s02 += z0 * z2
            s03 += z0 * z3
            s11 += z1 * z1
            s12 += z1 * z2
            s13 += z1 * z3
            s22 += z2 * z2
            s23 += z2 * z3
            s33 += z3 * z3
            g0 += z0 * fi
            g1 += z1 * fi
            g2 += z2 * fi
            g3 += z3 * fi
            i += 1
        counts[k] += i - start
        V[k, 0, 0] += s00
        V[k, 0, 1] += s01
        V[k, 0, 2] += s02
        V[k, 0, 3] += s03
        V[k, 1, 1] += s11
        V[k, 1, 2] += s12
        V[k, 1, 3] += s13
        V[k, 2, 2] += s22
        V[k, 2, 3] += s23
        V[k, 3, 3] += s33
        v[k, 0] += g0
        v[k, 1] += g1
        v[k, 2] += g2
        v[k, 3] += g3
    present = np.flatnonzero(counts > 0)
    H = np.empty((len(present), 9, 9))
    g = np.empty((len(present), 9))
    T = np.empty((9, 4))
    TV = np.empty((9, 4))
    for n in range(len(present)):
        k = present[n]
        m0, m1, m2 = mp[k, 0], mp[k, 1], mp[k, 2]
        for r in range(6):  # -Jexp6^T [[m', I], [0, -[m']x]]
            a0, a1, a2 = JeT[r, 0], JeT[r, 1], JeT[r, 2]
            b0, b1, b2 = JeT[r, 3], JeT[r, 4], JeT[r, 5]
            T[r, 0] = -(a0 * m0 + a1 * m1 + a2 * m2)
            T[r, 1] = b1 * m2 - b2 * m1 - a0
            T[r, 2] = b2 * m0 - b0 * m2 - a1
            T[r, 3] = b0 * m1 - b1 * m0 - a2
        for r in range(3):  # M_k [m', I], M_k = R_k E_R
            for j in range(3):
                T[6 + r, 1 + j] = R[k, r, 0] * ER[0, j] + R[k, r, 1] * ER[1, j] + R[k, r, 2] * ER[2, j]
            T[6 + r, 0] = T[6 + r, 1] * m0 + T[6 + r, 2] * m1 + T[6 + r, 3] * m2
        for r in range(4):
            for s in range(r):
                V[k, r, s] = V[k, s, r]
        for r in range(9):
            for s in range(4):
                acc = 0.0
                for j in range(4):
                    acc += T[r, j] * V[k, j, s]
                TV[r, s] = acc
            acc = 0.0
            for j in range(4):
                acc += T[r, j] * v[k, j]
            g[n, r] = acc
        for r in range(9):
            for s in range(r, 9):
                acc = 0.0
                for j in range(4):
                    acc += TV[r, j] * T[s, j]
                H[n, r, s] = acc
                H[n, s, r] = acc
    Hs = np.zeros((9, 9))
    gs = np.zeros(9)
    for n in range(len(present)):
        for r in range(9):
            gs[r] += g[n, r]
            for s in range(9):
                Hs[r, s] += H[n, r, s]
    return present, H, g, Hs, gs


@kernel
def sphere_jacobian_t(
    t: np.ndarray,
    cos: np.ndarray,
    rho: np.ndarray,
    u: np.ndarray,
    profile: np.ndarray,
    mp: np.ndarray,
    R: np.ndarray,
    ER: np.ndarray,
    JeT: np.ndarray,
    min_cos: float,
) -> np.ndarray:
    """``(9, K)`` the ranges' derivative w.r.t. ``x = [psi; dc]``, transposed (m per m or rad).

    Args: as :func:`sphere_normal` (without ``f``).
    """
    P, K = R.shape[0], t.shape[0]
    M = np.empty((P, 3, 3))  # R_k E_R
    for k in range(P):
        for r in range(3):
            for j in range(3):
                M[k, r, j] = R[k, r, 0] * ER[0, j] + R[k, r, 1] * ER[1, j] + R[k, r, 2] * ER[2, j]
    JT = np.empty((9, K))
    G = np.empty(6)
    for i in range(K):
        k = profile[i]
        ti = t[i]
        c = cos[i]
        a = 1.0 / (rho[i] * (min(c, -min_cos) if c < 0.0 else max(c, min_cos)))
        u0, u1, u2 = u[i, 0], u[i, 1], u[i, 2]
        w0, w1, w2 = (mp[k, 0] + ti * u0) * a, (mp[k, 1] + ti * u1) * a, (mp[k, 2] + ti * u2) * a
        G[0] = w0
        G[1] = w1
        G[2] = w2
        G[3] = ti * (u1 * w2 - u2 * w1)
        G[4] = ti * (u2 * w0 - u0 * w2)
        G[5] = ti * (u0 * w1 - u1 * w0)
        for r in range(6):
            acc = 0.0
            for j in range(6):
                acc += JeT[r, j] * G[j]
            JT[r, i] = -acc
        for r in range(3):
            JT[6 + r, i] = M[k, r, 0] * w0 + M[k, r, 1] * w1 + M[k, r, 2] * w2
    return JT
