"""The fast path of the chain's markers and identification Jacobian: Pinocchio's increments, one compiled pass.

The fast path of :meth:`~bushing_pin.calibration.identification.chain.Chain.predict` and
:meth:`~bushing_pin.calibration.identification.chain.Chain.point_jacobian` (the reference, inside
:func:`bushing_pin.fastpath.reference`, composes ``(N, 4, 4)`` homogeneous matrices joint by joint and forms
the ``(N, 6, 7 n + 6)`` world twists of every parameter before projecting them on each marker). Here Pinocchio
computes the ``exp6`` and ``Jexp6`` of the configuration-independent increments (each joint placement's, the
base's, each tool frame's) and :func:`~bushing_pin.calibration.identification.chain_jit.chain_pass` does the
rest, one configuration at a time, without temporaries. Same quantities, another order of floating-point
operations: they agree with the reference to rounding.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from bushing_pin.calibration.identification.chain_jit import chain_pass

if TYPE_CHECKING:
    from bushing_pin.calibration.identification.chain import Chain
    from bushing_pin.calibration.identification.params import ParameterLayout

_NO_JEXP = np.zeros((0, 6, 6))


def increments(x: np.ndarray, n: int, markers: int, tool_size: int, jacobian: bool) -> tuple[np.ndarray, np.ndarray]:
    """``exp6`` ``(K, 4, 4)`` and ``Jexp6`` ``(K, 6, 6)`` of the increments of ``x`` that :func:`chain_pass` takes.

    Args:
        x: the full parameter vector (SI).
        n: chain joints.
        markers: measured markers.
        tool_size: 3 or 6 tool parameters per marker.
        jacobian: also the ``Jexp6`` (else a ``(0, 6, 6)`` array).

    Returns:
        ``(exps, jexps)``: rows ``0..n-1`` the joint placements', ``n`` the base's, then (6 tool parameters)
        each marker's; ``K = n + 1 (+ markers)``.
    """
    ds = [x[6 * k : 6 * k + 6] for k in range(n)] + [x[7 * n : 7 * n + 6]]
    if tool_size == 6:
        ds += [x[7 * n + 6 + 6 * m : 7 * n + 12 + 6 * m] for m in range(markers)]
    exps = np.array([pin.exp6(d).homogeneous for d in ds])
    jexps = np.array([pin.Jexp6(d) for d in ds]) if jacobian else _NO_JEXP
    return exps, jexps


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
    exps, jexps = increments(x, chain.n, len(chain.markers), layout.tool_size, jacobian)
    R, p, J_point, J_rot = chain_pass(
        x,
        np.ascontiguousarray(theta, dtype=float),
        chain.placements,
        chain.axes,
        chain.parent_index,
        chain.base_nominal,
        chain.marker_nominal,
        chain.marker_parent_index,
        chain.marker_columns,
        exps,
        jexps,
        int(layout.tool_size),
        bool(jacobian),
        bool(rotations),
    )
    if not jacobian:
        return R, p, None, None
    return R, p, J_point, (J_rot if rotations else None)
