"""The chain's markers and identification Jacobian from rotations and translations, every joint at once.

The fast path of :meth:`~bushing_pin.calibration.identification.chain.Chain.predict` (the reference, inside
:func:`bushing_pin.fastpath.reference`, composes ``(N, 4, 4)`` homogeneous matrices joint by joint and forms
the ``(N, 6, 7 n + 6)`` world twists of every parameter before projecting them on each marker). Here the
frames are kept as rotations ``(N, 3, 3)`` and origins ``(N, 3)``, and a parameter's twist ``[v; w]`` (W, at
W's origin) of a frame ``F = (R, t)`` is never formed: it moves a point ``p`` by

    v + w x p = R a + (R b) x (p - t),     [a; b] = Jexp6(d) e   (placement, base and tool increments),

by ``(R_F s_w) x (p - t_F)`` for a revolute offset (``s_w`` its unit axis; the joint's motion leaves it and
the origin in place) and ``R_F s_v`` for a prismatic one; its rotation change is ``R b`` (``R_F s_w``, 0).
Same quantities, another order of floating-point operations: they agree with the reference to rounding.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from bushing_pin.calibration.identification.chain import Chain
    from bushing_pin.calibration.identification.params import ParameterLayout


def _exp_jexp(d: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """``exp6(d)`` (4x4) and, when asked, its right Jacobian ``Jexp6(d)`` (6x6) of a 6-vector ``[t; r]``."""
    m = pin.Motion(d)
    return pin.exp6(m).homogeneous, (pin.Jexp6(m) if jacobian else None)


def _hats(t: np.ndarray) -> np.ndarray:
    """``hat(t)`` of vectors ``(..., 3)``, shape ``(..., 3, 3)``."""
    H = np.zeros((*t.shape, 3))
    H[..., 0, 1], H[..., 0, 2], H[..., 1, 2] = -t[..., 2], t[..., 1], -t[..., 0]
    H[..., 1, 0], H[..., 2, 0], H[..., 2, 1] = t[..., 2], -t[..., 1], t[..., 0]
    return H


def _local_factors(chain: Chain, Mk: np.ndarray) -> np.ndarray:
    """``(n, 4, 12)``: the rows of ``[1, sin, 1 - cos, theta] @ K`` = each joint's ``M_k exp(S_k theta)`` (3x4).

    ``exp(S theta)`` is ``I + sin(theta) hat(w) + (1 - cos(theta)) hat(w)^2`` (revolute, ``v = 0``) or a
    translation ``theta v`` (prismatic, ``w = 0``); so the placed motion is linear in the four factors.
    """
    n = chain.n
    K = np.zeros((n, 4, 3, 4))
    R, t = Mk[:, :3, :3], Mk[:, :3, 3]
    K[:, 0, :, :3], K[:, 0, :, 3] = R, t
    K[:, 1, :, :3] = R @ chain._hat
    K[:, 2, :, :3] = R @ chain._hat2
    K[:, 3, :, 3] = np.einsum("kij,kj->ki", R, chain.axes[:, :3])
    return K.reshape(n, 4, 12)


def chain_markers(
    chain: Chain, x: np.ndarray, theta: np.ndarray, layout: ParameterLayout, jacobian: bool, rotations: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Every marker in W and, when asked, its Jacobians w.r.t. the full parameter vector.

    Args:
        chain: the chain (its placements, axes, parents and markers).
        x: ``(layout.size,)`` full parameter vector (SI), already checked against ``layout``.
        theta: ``(N, n)`` chain joint values with their offsets (m, rad).
        layout: the parameter layout (its tool part: 3 point offsets or 6 frame increments per marker).
        jacobian: also compute ``J_point`` and ``J_rot``.
        rotations: with ``jacobian``, also ``J_rot`` (``False``: ``J_rot`` is ``None``, ``J_point`` the same).

    Returns:
        ``(R, p, J_point, J_rot)``: ``(N, M, 3, 3)`` marker rotations in W, ``(N, M, 3)`` their points (m),
        ``(N, M, 3, size)`` d p / d x and rotation change in W per unit parameter (``None`` without
        ``jacobian``).
    """
    N, n, M = theta.shape[0], chain.n, len(chain.markers)
    B, Jb = _exp_jexp(x[layout.base_slice], jacobian)
    B = chain.base_nominal @ B
    Mk = np.empty((n, 4, 4))
    Jr = np.zeros((n, 4, 14))  # [Jexp_t; 0 | Jexp_r; 0 | s_w; 0 | s_v; 0]: placement and offset columns
    for k in range(n):
        E, J = _exp_jexp(x[6 * k : 6 * k + 6], jacobian)
        Mk[k] = chain.placements[k] @ E
        if J is not None:
            Jr[k, :3, :6], Jr[k, :3, 6:12] = J[:3], J[3:]
    Jr[:, :3, 12], Jr[:, :3, 13] = chain.axes[:, 3:], chain.axes[:, :3]
    th = theta.T
    factors = np.empty((n, N, 4))  # [1, sin, 1 - cos, theta] per joint and configuration
    factors[..., 0], factors[..., 1], factors[..., 2], factors[..., 3] = 1.0, np.sin(th), 1.0 - np.cos(th), th
    L = np.zeros((n, N, 4, 4))  # each joint's placed motion M_k exp6(d_k) exp(S_k theta)
    L[..., :3, :] = (factors @ _local_factors(chain, Mk)).reshape(n, N, 3, 4)
    L[..., 3, 3] = 1.0
    F = np.empty((n, N, 4, 4))  # joint frames before their motion, in W
    T = np.empty((n, N, 4, 4))  # after it
    for k in range(n):
        parent = chain.parents[k]
        if parent < 0:
            F[k] = B @ Mk[k]
            T[k] = B @ L[k]
        else:
            F[k] = (T[parent].reshape(4 * N, 4) @ Mk[k]).reshape(N, 4, 4)
            T[k] = T[parent] @ L[k]
    R = np.empty((N, M, 3, 3))
    p = np.empty((N, M, 3))
    last_R = np.empty((N, M, 3, 3))  # each marker's parent joint frame in W
    tool_J: list[np.ndarray] = []
    for m in range(M):
        k = chain.marker_joint[m]
        last = B if k < 0 else T[k]
        last_R[:, m] = last[..., :3, :3]
        dt = x[layout.marker_slice(m)]
        if layout.tool_size == 3:
            Tm = chain.marker_nominal[m].copy()
            Tm[:3, 3] += dt
        else:
            E, J = _exp_jexp(dt, jacobian)
            Tm = chain.marker_nominal[m] @ E
            if J is not None:
                tool_J.append(J)
        wMm = last @ Tm
        R[:, m], p[:, m] = wMm[..., :3, :3], wMm[..., :3, 3]
    if not jacobian or Jb is None:
        return R, p, None, None
    # world twists [v; w] of every joint parameter: w = R_F b, v = R_F a + t_F x w (offsets: a = s_v, b = s_w)
    common = 7 * n + 6
    G = F @ Jr[:, None]  # (n, N, 4, 14)
    Wk = G[:, :, :3, 6:13]  # (n, N, 3, 7): placement w, offset w
    Vk = _hats(F[:, :, :3, 3]) @ Wk
    Vk[..., :6] += G[:, :, :3, :6]
    Vk[..., 6] += G[:, :, :3, 13]
    tw_w = np.empty((N, 3, common))
    tw_v = np.empty((N, 3, common))
    tw_w[:, :, : 6 * n] = Wk[..., :6].transpose(1, 2, 0, 3).reshape(N, 3, 6 * n)
    tw_v[:, :, : 6 * n] = Vk[..., :6].transpose(1, 2, 0, 3).reshape(N, 3, 6 * n)
    tw_w[:, :, 6 * n : 7 * n] = Wk[..., 6].transpose(1, 2, 0)
    tw_v[:, :, 6 * n : 7 * n] = Vk[..., 6].transpose(1, 2, 0)
    RB, tB = B[:3, :3], B[:3, 3]
    bw = RB @ Jb[3:]
    tw_w[:, :, 7 * n :] = bw
    tw_v[:, :, 7 * n :] = RB @ Jb[:3] + _hats(tB) @ bw
    cols = np.ones((M, common))  # joints off a marker's path do not move it
    cols[:, : 6 * n] = np.repeat(chain.marker_support, 6, axis=1)
    cols[:, 6 * n : 7 * n] = chain.marker_support
    J_point = np.zeros((N, M, 3, layout.size))
    # point velocity v + w x p = v - hat(p) w; rotation velocity w
    J_point[..., :common] = (tw_v[:, None] - _hats(p) @ tw_w[:, None]) * cols[:, None]
    if not rotations:
        for m in range(M):
            if layout.tool_size == 3:
                J_point[:, m, :, layout.marker_slice(m)] = last_R[:, m]
            else:
                J_point[:, m, :, layout.marker_slice(m)] = R[:, m] @ tool_J[m][:3]
        return R, p, J_point, None
    J_rot = np.zeros((N, M, 3, layout.size))
    J_rot[..., :common] = tw_w[:, None] * cols[:, None]
    for m in range(M):
        sl = layout.marker_slice(m)
        if layout.tool_size == 3:
            J_point[:, m, :, sl] = last_R[:, m]
        else:
            J_point[:, m, :, sl] = R[:, m] @ tool_J[m][:3]
            J_rot[:, m, :, sl] = R[:, m] @ tool_J[m][3:]
    return R, p, J_point, J_rot
