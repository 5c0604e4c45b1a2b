"""The compiled chain: every marker and its identification Jacobian in one pass over the configurations.

The fast path of :func:`~bushing_pin.calibration.identification.chain_kernel.chain_markers`. Pinocchio computes
the few ``exp6`` / ``Jexp6`` of the parameter increments (one per joint placement, the base and each tool
frame, independent of the configuration); this kernel does the rest, one configuration at a time, keeping
frames as a rotation ``R`` (3x3) and an origin ``t`` (3,):

* joint ``k``'s frame before its motion ``F_k = T_parent M_k exp6(d_k)`` (``T_parent`` the base
  ``B = B0 exp6(d_b)`` at the root) and after it ``T_k = F_k exp(S_k theta_k)``, with
  ``exp(S theta) = (I + sin(theta) hat(w) + (1 - cos(theta)) hat(w)^2, theta v)`` for the unit twist
  ``S = [v; w]`` (revolute: ``v = 0``; prismatic: ``w = 0``);
* marker ``m`` at ``T_parent(m) tool_m``, ``tool_m`` its nominal placement with the point offset added (3 tool
  parameters) or times ``exp6(d_m)`` (6);
* the world twist ``[v; w]`` (W, at W's origin) of every parameter of a frame ``F = (R, t)`` whose increment
  enters as ``F exp6(d)``: column ``c`` of ``Jexp6(d) = [a; b]`` gives ``w = R b_c``, ``v = R a_c + t x w``;
  a joint offset gives ``w = R_F s_w``, ``v = R_F s_v + t_F x w`` (its motion leaves the axis and the origin
  in place); a twist moves a point ``p`` by ``v + w x p`` and a rotation by ``w``; a joint off a marker's
  path does not move it (zero columns);
* a tool's columns: ``R_parent`` (point offsets) or ``R_m a`` and ``R_m b`` with ``Jexp6(d_m) = [a; b]``.

The same quantities as the reference (homogeneous matrices and adjoints, :meth:`Chain.predict` inside
:func:`bushing_pin.fastpath.reference`) in another order of floating-point operations: they agree to
rounding. No ``fastmath``: the result does not depend on the CPU.
"""

from __future__ import annotations

import numpy as np

from bushing_pin.jit import kernel


@kernel
def _placed(j, BR, Bt, TR, Tt, MR, Mt, outR, outt):
    """``outR, outt`` = (the base if ``j < 0``, else joint ``j``'s frame after its motion) times ``(MR, Mt)``."""
    for a in range(3):
        pt = Bt[a] if j < 0 else Tt[j, a]
        r0 = BR[a, 0] if j < 0 else TR[j, a, 0]
        r1 = BR[a, 1] if j < 0 else TR[j, a, 1]
        r2 = BR[a, 2] if j < 0 else TR[j, a, 2]
        for b in range(3):
            outR[a, b] = r0 * MR[0, b] + r1 * MR[1, b] + r2 * MR[2, b]
        outt[a] = pt + (r0 * Mt[0] + r1 * Mt[1] + r2 * Mt[2])


@kernel
def chain_pass(
    x: np.ndarray,
    theta: np.ndarray,
    placements: np.ndarray,
    axes: np.ndarray,
    parents: np.ndarray,
    base_nominal: np.ndarray,
    marker_nominal: np.ndarray,
    marker_joint: np.ndarray,
    columns: np.ndarray,
    exps: np.ndarray,
    jexps: np.ndarray,
    tool_size: int,
    jacobian: bool,
    rotations: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Markers in W and their Jacobians w.r.t. the full parameter vector, for every configuration.

    Args:
        x: ``(7 n + 6 + tool_size M,)`` full parameter vector (SI): placements, offsets, base, tools.
        theta: ``(N, n)`` joint values with their offsets (m, rad).
        placements: ``(n, 4, 4)`` nominal joint placements in their parents' frames (m).
        axes: ``(n, 6)`` unit joint twists ``[v; w]`` in the joint frames.
        parents: ``(n,)`` int64 chain index of each joint's parent (-1: the base).
        base_nominal: ``(4, 4)`` nominal base placement in W (m).
        marker_nominal: ``(M, 4, 4)`` nominal marker placements in their parent joint frames (m).
        marker_joint: ``(M,)`` int64 chain index of each marker's parent joint (-1: the base).
        columns: ``(M, 7 n + 6)`` 1.0 where the placement, offset or base parameter moves marker ``m``, 0.0
            where its joint is off the marker's path.
        exps: ``(n + 1 + M', 4, 4)`` ``exp6`` of the placement increments, the base's, then (``tool_size``
            6: ``M' = M``, else 0) the tools'.
        jexps: ``(n + 1 + M', 6, 6)`` their ``Jexp6`` (any ``(0, 6, 6)`` array without ``jacobian``).
        tool_size: 3 (point offsets) or 6 (frame increments ``[t; r]``) parameters per marker.
        jacobian: also compute ``J_point`` (and, with ``rotations``, ``J_rot``).
        rotations: with ``jacobian``, also ``J_rot``.

    Returns:
        ``(R, p, J_point, J_rot)``: ``(N, M, 3, 3)`` rotations, ``(N, M, 3)`` points (m), ``(N, M, 3, size)``
        d p / d x and rotation change per unit parameter; a Jacobian not asked for has shape ``(0, 0, 0, 0)``.
    """
    N, n = theta.shape
    M = marker_nominal.shape[0]
    size = x.shape[0]
    common = 7 * n + 6
    # the placed joints M_k exp6(d_k), the base B0 exp6(d_b) and the tools, once per call
    MR = np.empty((n, 3, 3))
    Mt = np.empty((n, 3))
    for k in range(n):
        for a in range(3):
            for b in range(3):
                s = 0.0
                for c in range(3):
                    s += placements[k, a, c] * exps[k, c, b]
                MR[k, a, b] = s
            s = placements[k, a, 3]
            for c in range(3):
                s += placements[k, a, c] * exps[k, c, 3]
            Mt[k, a] = s
    BR = np.empty((3, 3))
    Bt = np.empty(3)
    for a in range(3):
        for b in range(3):
            s = 0.0
            for c in range(3):
                s += base_nominal[a, c] * exps[n, c, b]
            BR[a, b] = s
        s = base_nominal[a, 3]
        for c in range(3):
            s += base_nominal[a, c] * exps[n, c, 3]
        Bt[a] = s
    TmR = np.empty((M, 3, 3))
    Tmt = np.empty((M, 3))
    for m in range(M):
        off = common + tool_size * m
        for a in range(3):
            if tool_size == 3:
                for b in range(3):
                    TmR[m, a, b] = marker_nominal[m, a, b]
                Tmt[m, a] = marker_nominal[m, a, 3] + x[off + a]
            else:
                for b in range(3):
                    s = 0.0
                    for c in range(3):
                        s += marker_nominal[m, a, c] * exps[n + 1 + m, c, b]
                    TmR[m, a, b] = s
                s = marker_nominal[m, a, 3]
                for c in range(3):
                    s += marker_nominal[m, a, c] * exps[n + 1 + m, c, 3]
                Tmt[m, a] = s
    # hat(w) and hat(w)^2 of every joint axis
    H = np.zeros((n, 3, 3))
    H2 = np.empty((n, 3, 3))
    for k in range(n):
        H[k, 0, 1], H[k, 0, 2], H[k, 1, 2] = -axes[k, 5], axes[k, 4], -axes[k, 3]
        H[k, 1, 0], H[k, 2, 0], H[k, 2, 1] = axes[k, 5], -axes[k, 4], axes[k, 3]
        for a in range(3):
            for b in range(3):
                s = 0.0
                for c in range(3):
                    s += H[k, a, c] * H[k, c, b]
                H2[k, a, b] = s
    R = np.empty((N, M, 3, 3))
    p = np.empty((N, M, 3))
    # every entry of the Jacobians is written below (zero where a parameter does not move the marker)
    if jacobian:
        J_point = np.empty((N, M, 3, size))
    else:
        J_point = np.empty((0, 0, 0, 0))
    if jacobian and rotations:
        J_rot = np.empty((N, M, 3, size))
    else:
        J_rot = np.empty((0, 0, 0, 0))
    tw_v = np.empty((3, common))
    tw_w = np.empty((3, common))
    if jacobian:  # the base's columns do not depend on the configuration
        for c in range(6):
            for a in range(3):
                sv, sw = 0.0, 0.0
                for b in range(3):
                    sv += BR[a, b] * jexps[n, b, c]
                    sw += BR[a, b] * jexps[n, 3 + b, c]
                tw_v[a, 7 * n + c], tw_w[a, 7 * n + c] = sv, sw
            w0, w1, w2 = tw_w[0, 7 * n + c], tw_w[1, 7 * n + c], tw_w[2, 7 * n + c]
            tw_v[0, 7 * n + c] += Bt[1] * w2 - Bt[2] * w1
            tw_v[1, 7 * n + c] += Bt[2] * w0 - Bt[0] * w2
            tw_v[2, 7 * n + c] += Bt[0] * w1 - Bt[1] * w0
    # whether a joint rotates
    revolute = np.empty(n, np.bool_)
    for k in range(n):
        revolute[k] = axes[k, 3] != 0.0 or axes[k, 4] != 0.0 or axes[k, 5] != 0.0
    FR = np.empty((3, 3))
    Ft = np.empty(3)
    E = np.empty((3, 3))
    TR = np.empty((n, 3, 3))
    Tt = np.empty((n, 3))
    for i in range(N):
        for k in range(n):
            _placed(parents[k], BR, Bt, TR, Tt, MR[k], Mt[k], FR, Ft)  # F = T_parent M_k
            # T = F exp(S theta): a rotation about w (revolute) or a translation along v (prismatic)
            th = theta[i, k]
            if revolute[k]:
                sn, vc = np.sin(th), 1.0 - np.cos(th)
                for a in range(3):
                    for b in range(3):
                        E[a, b] = (1.0 if a == b else 0.0) + sn * H[k, a, b] + vc * H2[k, a, b]
                for a in range(3):
                    for b in range(3):
                        TR[k, a, b] = FR[a, 0] * E[0, b] + FR[a, 1] * E[1, b] + FR[a, 2] * E[2, b]
                    Tt[k, a] = Ft[a]
            else:
                for a in range(3):
                    for b in range(3):
                        TR[k, a, b] = FR[a, b]
                    Tt[k, a] = Ft[a] + (
                        FR[a, 0] * (th * axes[k, 0]) + FR[a, 1] * (th * axes[k, 1]) + FR[a, 2] * (th * axes[k, 2])
                    )
            if not jacobian:
                continue
            # world twists of the placement increments (6 columns) and of the offset
            for a in range(3):
                f0, f1, f2 = FR[a, 0], FR[a, 1], FR[a, 2]
                for c in range(6):
                    tw_v[a, 6 * k + c] = f0 * jexps[k, 0, c] + f1 * jexps[k, 1, c] + f2 * jexps[k, 2, c]
                    tw_w[a, 6 * k + c] = f0 * jexps[k, 3, c] + f1 * jexps[k, 4, c] + f2 * jexps[k, 5, c]
                tw_v[a, 6 * n + k] = f0 * axes[k, 0] + f1 * axes[k, 1] + f2 * axes[k, 2]
                tw_w[a, 6 * n + k] = f0 * axes[k, 3] + f1 * axes[k, 4] + f2 * axes[k, 5]
            for c in range(7):
                col = 6 * k + c if c < 6 else 6 * n + k
                w0, w1, w2 = tw_w[0, col], tw_w[1, col], tw_w[2, col]
                tw_v[0, col] += Ft[1] * w2 - Ft[2] * w1
                tw_v[1, col] += Ft[2] * w0 - Ft[0] * w2
                tw_v[2, col] += Ft[0] * w1 - Ft[1] * w0
        for m in range(M):
            _placed(marker_joint[m], BR, Bt, TR, Tt, TmR[m], Tmt[m], R[i, m], p[i, m])
            if not jacobian:
                continue
            p0, p1, p2 = p[i, m, 0], p[i, m, 1], p[i, m, 2]
            for a in range(3):
                J_point[i, m, a, common:] = 0.0
                if rotations:
                    J_rot[i, m, a, common:] = 0.0
            on = columns[m]
            v0, v1, v2, w0, w1, w2 = tw_v[0], tw_v[1], tw_v[2], tw_w[0], tw_w[1], tw_w[2]
            J0, J1, J2 = J_point[i, m, 0], J_point[i, m, 1], J_point[i, m, 2]
            for col in range(common):  # v + w x p, zero where the joint is off the marker's path
                J0[col] = (v0[col] + (w1[col] * p2 - w2[col] * p1)) * on[col]
                J1[col] = (v1[col] + (w2[col] * p0 - w0[col] * p2)) * on[col]
                J2[col] = (v2[col] + (w0[col] * p1 - w1[col] * p0)) * on[col]
            if rotations:
                for a in range(3):
                    for col in range(common):
                        J_rot[i, m, a, col] = tw_w[a, col] * on[col]
            off = common + tool_size * m
            if tool_size == 3:  # the parent frame's rotation
                j = marker_joint[m]
                for a in range(3):
                    for b in range(3):
                        J_point[i, m, a, off + b] = BR[a, b] if j < 0 else TR[j, a, b]
            else:
                for a in range(3):
                    for c in range(6):
                        J_point[i, m, a, off + c] = (
                            R[i, m, a, 0] * jexps[n + 1 + m, 0, c]
                            + R[i, m, a, 1] * jexps[n + 1 + m, 1, c]
                            + R[i, m, a, 2] * jexps[n + 1 + m, 2, c]
                        )
                        if rotations:
                            J_rot[i, m, a, off + c] = (
                                R[i, m, a, 0] * jexps[n + 1 + m, 3, c]
                                + R[i, m, a, 1] * jexps[n + 1 + m, 4, c]
                                + R[i, m, a, 2] * jexps[n + 1 + m, 5, c]
                            )
    return R, p, J_point, J_rot
