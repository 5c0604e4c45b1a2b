"""The sweep's profiles cast at once (the fast path of :func:`bushing_pin.scan.sweep.sweep`).

The reference loop (inside :func:`bushing_pin.fastpath.reference`) takes one profile per station with
:func:`~bushing_pin.scan.profiler.take_profile` and re-expresses it through the model's placement of the
scanner (``mMt = oMs_model oMs_true^-1``). Here the placements are computed in one loop and every ray of every
station is cast and gathered in one compiled pass (:func:`~bushing_pin.scan.profiler.cast_returns`, the
generator's draws in the loop's order: the same returns). A return at range ``r`` along the true scanner's ray
``R_t f`` is ``mMt (p_t + r R_t f) = p_m + r R_m f``: the pass places each range along the model's ray from
the model's scanner origin directly. The ranges and points agree with the loop's to rounding (1e-15 relative).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bushing_pin.model import Manipulator
from bushing_pin.scan.profiler import ProfilerSettings, cast_returns
from bushing_pin.scene import Bushing


def cast_at_once(
    arm: Manipulator,
    bushing: Bushing,
    Q: np.ndarray,
    settings: ProfilerSettings,
    scanner: str,
    min_fraction: float,
    gen: np.random.Generator,
    truth: Manipulator | None = None,
) -> dict[str, Any]:
    """The :class:`~bushing_pin.scan.sweep.ScanResult` fields of a sweep but ``q``, ``settings``, ``sweep_settings``.

    Args:
        arm: the model: the scanner placements the points are built through.
        bushing: the scanned (true) bushing, in the true robot's world.
        Q: ``(P, nq)`` the stations' joints (m, rad).
        settings: profiler parameters.
        scanner: the scanner frame.
        min_fraction: fraction of the fan an effective profile returns.
        gen: the generator of noise and dropout.
        truth: the true robot (same joints); None for a perfect model.

    Returns:
        ``points``, ``true_points`` ``(k, 3)`` (m, model world), ``profile``, ``ray_index``, ``surface`` ``(k,)``,
        ``directions`` ``(k, 3)``, ``poses`` ``(P, 4, 4)``, ``hits`` ``(P,)``, ``effective`` ``(P,)``.
    """
    P = len(Q)
    poses = np.empty((P, 4, 4))  # the model's scanner placements
    true_poses = np.empty((P, 4, 4)) if truth is not None else poses
    # the Pinocchio workspaces the arms keep for such loops (the rows of Q are validated joints):
    # Manipulator.frame_placement's numbers
    kin, fid = arm.workspace(), arm.frame_id(scanner)
    for k, q in enumerate(np.asarray(Q, dtype=float)):
        poses[k] = kin.placement(q, fid).homogeneous
    if truth is not None:
        true_kin, true_fid = truth.workspace(), truth.frame_id(scanner)
        for k, q in enumerate(np.asarray(Q, dtype=float)):
            true_poses[k] = true_kin.placement(q, true_fid).homogeneous
    # the true scanner casts; the ranges along its rays are placed where the model puts the scanner
    profile, ray, _, _, points, true_points, directions, surface, _, hits = cast_returns(
        true_poses[:, :3, :3],
        true_poses[:, :3, 3],
        bushing,
        settings,
        gen,
        min_hits=min_fraction * settings.n_points,
        placed=(poses[:, :3, :3], poses[:, :3, 3]) if truth is not None else None,
    )
    return {
        "points": points,
        "true_points": true_points,
        "profile": profile,
        "ray_index": ray,
        "directions": directions,
        "surface": surface,
        "poses": poses,
        "hits": hits,
        "effective": hits >= min_fraction * settings.n_points,
    }
