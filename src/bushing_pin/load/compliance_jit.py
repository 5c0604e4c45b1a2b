"""Compiled virtual-joint geometry and compliance product of :mod:`bushing_pin.load.stiffness`.

:func:`segment_springs` builds the four boom segments' spring Jacobians from one Pinocchio pass (the luffing
and boom-translation joints' placements and both hooks' positions): the segments run
``luffing -> head0 -> head -> upper hook -> lower hook`` (``head0 = oMl * head_offset``, the luffing boom's tip
at ``theta6 = 0``; ``head`` the boom-translation joint's origin). The two boom segments lie along the boom axis
``a = R_b a_local`` (length ``span . a``), the others along their span (length ``|span|``). Each segment's
frame has columns ``a``, ``u = z - (a . z) a`` normalised (``z`` the boom joint's z axis) and ``w = a x u``;
its spring Jacobian for hook ``k`` at ``x_k`` (when the segment carries it) is
``[[A, -hat(x_k - tip) A], [0, A]]`` with ``A = [a u w]``.

:func:`compliance_times` applies ``J C J^T`` to the stacked wrench ``w`` (12,) without forming it:
``J_q (c * (J_q^T w))`` for the joint springs plus ``G_s C_s (G_s^T w)`` per segment, ``C_s`` the tip compliance
of :func:`bushing_pin.load.stiffness._tip_matrices` (10 non-zero entries from the length ``l`` and the six
flexibilities: ``l``, ``l^2 / 2``, ``l^3 / 3``).

The same operations as the NumPy reference, the small matrix products as scalar sums in index order: the
results agree to rounding (about 1e-16 relative).
"""

from __future__ import annotations

import math

import numpy as np

from bushing_pin.jit import kernel


@kernel
def segment_springs(
    oMl: np.ndarray,
    oMb: np.ndarray,
    low_hook: np.ndarray,
    up_hook: np.ndarray,
    head_offset: np.ndarray,
    boom_axis: np.ndarray,
    loads: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, float]:
    """The four segments' spring Jacobians, lengths, frames and tips.

    Args:
        oMl: ``(4, 4)`` the luffing joint's placement (m).
        oMb: ``(4, 4)`` the boom-translation joint's placement (m).
        low_hook: ``(3,)`` ``hook_tcp``'s origin (m).
        up_hook: ``(3,)`` ``upper_hook``'s origin (m).
        head_offset: ``(3,)`` the boom-translation joint's origin in the luffing joint's frame (m).
        boom_axis: ``(3,)`` the boom-translation joint's unit axis in its own frame.
        loads: ``(4, 2)`` 1.0 where segment ``s`` carries hook ``k`` (``hook_tcp``, ``upper_hook``), else 0.0.

    Returns:
        ``(G, lengths, axes, tips, bad, bad_length)``: ``(4, 12, 6)`` Jacobians, ``(4,)`` lengths (m), ``(4, 3, 3)``
        frames (columns ``a, u, w``), ``(4, 3)`` tips (m); ``bad`` the first segment of negative (boom) or zero
        (cross arm, hook boom) length, -1 when none, and that length (m).
    """
    roots = np.empty((4, 3))
    tips = np.empty((4, 3))
    for i in range(3):
        head0 = oMl[i, 0] * head_offset[0] + oMl[i, 1] * head_offset[1] + oMl[i, 2] * head_offset[2] + oMl[i, 3]
        roots[0, i], roots[1, i], roots[2, i], roots[3, i] = oMl[i, 3], head0, oMb[i, 3], up_hook[i]
        tips[0, i], tips[1, i], tips[2, i], tips[3, i] = head0, oMb[i, 3], up_hook[i], low_hook[i]
    ax = np.empty(3)
    z = np.empty(3)
    for i in range(3):
        ax[i] = oMb[i, 0] * boom_axis[0] + oMb[i, 1] * boom_axis[1] + oMb[i, 2] * boom_axis[2]
        z[i] = oMb[i, 2]
    a = np.empty((4, 3))
    lengths = np.empty(4)
    along = np.empty(2)
    free = np.empty(2)
    for s in range(4):
        s0, s1, s2 = tips[s, 0] - roots[s, 0], tips[s, 1] - roots[s, 1], tips[s, 2] - roots[s, 2]
        if s < 2:
            along[s] = s0 * ax[0] + s1 * ax[1] + s2 * ax[2]
            lengths[s] = max(along[s], 0.0)
            a[s, 0], a[s, 1], a[s, 2] = ax[0], ax[1], ax[2]
        else:
            n = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
            free[s - 2] = n
            lengths[s] = n
            a[s, 0], a[s, 1], a[s, 2] = s0 / n, s1 / n, s2 / n
    bad, bad_length = -1, 0.0
    if min(along[0], along[1]) < -1e-9:
        bad = 0 if along[0] <= along[1] else 1
        bad_length = along[bad]
    elif min(free[0], free[1]) < 1e-9:
        bad = 2 if free[0] <= free[1] else 3
        bad_length = free[bad - 2]
    axes = np.empty((4, 3, 3))
    G = np.zeros((4, 12, 6))
    for s in range(4):
        az = a[s, 0] * z[0] + a[s, 1] * z[1] + a[s, 2] * z[2]
        u0, u1, u2 = z[0] - az * a[s, 0], z[1] - az * a[s, 1], z[2] - az * a[s, 2]
        un = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        u0, u1, u2 = u0 / un, u1 / un, u2 / un
        a0, a1, a2 = a[s, 0], a[s, 1], a[s, 2]
        axes[s, 0, 0], axes[s, 1, 0], axes[s, 2, 0] = a0, a1, a2
        axes[s, 0, 1], axes[s, 1, 1], axes[s, 2, 1] = u0, u1, u2
        axes[s, 0, 2], axes[s, 1, 2], axes[s, 2, 2] = a1 * u2 - a2 * u1, a2 * u0 - a0 * u2, a0 * u1 - a1 * u0
        for k in range(2):
            load = loads[s, k]
            if k == 0:
                r0, r1, r2 = low_hook[0] - tips[s, 0], low_hook[1] - tips[s, 1], low_hook[2] - tips[s, 2]
            else:
                r0, r1, r2 = up_hook[0] - tips[s, 0], up_hook[1] - tips[s, 1], up_hook[2] - tips[s, 2]
            for c in range(3):
                A0, A1, A2 = axes[s, 0, c], axes[s, 1, c], axes[s, 2, c]
                for i in range(3):
                    G[s, 6 * k + i, c] = axes[s, i, c] * load
                    G[s, 6 * k + 3 + i, 3 + c] = axes[s, i, c] * load
                # -hat(r) A: minus the cross product r x A[:, c]
                G[s, 6 * k + 0, 3 + c] = -(-r2 * A1 + r1 * A2) * load
                G[s, 6 * k + 1, 3 + c] = -(r2 * A0 - r0 * A2) * load
                G[s, 6 * k + 2, 3 + c] = -(-r1 * A0 + r0 * A1) * load
    return G, lengths, axes, tips, bad, bad_length


@kernel
def compliance_times(
    Jq: np.ndarray, theta: np.ndarray, G: np.ndarray, lengths: np.ndarray, wrench: np.ndarray
) -> np.ndarray:
    """``(12,)`` ``J C J^T wrench``: the deflection twists ``[d (m); phi (rad)]`` of both hooks.

    Args:
        Jq: ``(12, nj)`` the joint springs' Jacobian (both hooks, rows ``[v; w]``).
        theta: ``(nj + 6 * 4,)`` joint compliances then each segment's six flexibilities.
        G: ``(4, 12, 6)`` the segments' spring Jacobians.
        lengths: ``(4,)`` the segments' lengths (m).
        wrench: ``(12,)`` the stacked hook wrenches ``[f; m]`` (N, N m), base axes.
    """
    rows, nj = Jq.shape
    out = np.zeros(rows)
    for j in range(nj):
        s = 0.0
        for i in range(rows):
            s += wrench[i] * Jq[i, j]
        s = theta[j] * s
        for i in range(rows):
            out[i] += Jq[i, j] * s
    load = np.empty(6)
    twist = np.empty(6)
    for g in range(G.shape[0]):
        for c in range(6):
            s = 0.0
            for i in range(rows):
                s += G[g, i, c] * wrench[i]
            load[c] = s
        f = theta[nj + 6 * g : nj + 6 * g + 6]
        lv = lengths[g]
        l2, l3 = lv**2 / 2.0, lv**3 / 3.0
        # the tip compliance C (rows/columns d_a, d_u, d_w, phi_a, phi_u, phi_w) times the load
        c15, c24 = f[2] * l2, -f[3] * l2
        twist[0] = f[0] * lv * load[0]
        twist[1] = (f[2] * l3 + f[4] * lv) * load[1] + c15 * load[5]
        twist[2] = (f[3] * l3 + f[5] * lv) * load[2] + c24 * load[4]
        twist[3] = f[1] * lv * load[3]
        twist[4] = c24 * load[2] + f[3] * lv * load[4]
        twist[5] = c15 * load[1] + f[2] * lv * load[5]
        for i in range(rows):
            s = 0.0
            for c in range(6):
                s += G[g, i, c] * twist[c]
            out[i] += s
    return out
