"""The sweep's profiles cast at once (the fast path of :func:`bushing_pin.scan.sweep.sweep`).

The reference loop (inside :func:`bushing_pin.fastpath.reference`) takes one profile per station with
:func:`~bushing_pin.scan.profiler.take_profile` and re-expresses it through the model's placement of the
scanner. Here the placements are computed in one loop, every ray of every station is cast in one pass
(:func:`~bushing_pin.scan.profiler.take_profiles`, the generator's draws in the loop's order: the same
returns) and the points are moved into the model's world with one batched product. The ranges and points
agree with the loop's to rounding (1e-15 relative).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bushing_pin.model import Manipulator
from bushing_pin.scan.profiler import ProfilerSettings, take_profiles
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
    poses = np.empty((P, 4, 4))
    Rt, pt = np.empty((P, 3, 3)), np.empty((P, 3))  # the true scanner placements
    Rm, pm = np.empty((P, 3, 3)), np.empty((P, 3))  # true world -> model world, per station
    # private Pinocchio workspaces (the rows of Q are validated joints): Manipulator.frame_placement's numbers
    kin, fid = arm.kinematics(), arm.frame_id(scanner)
    true_kin, true_fid = (truth.kinematics(), truth.frame_id(scanner)) if truth is not None else (kin, fid)
    for k, q in enumerate(np.asarray(Q, dtype=float)):
        oMs = kin.placement(q, fid)  # a reference into kin's data until its next call
        poses[k] = oMs.homogeneous
        true_oMs = true_kin.placement(q, true_fid) if truth is not None else oMs
        Rt[k], pt[k] = true_oMs.rotation, true_oMs.translation
        if truth is not None:
            mMt = oMs * true_oMs.inverse()
            Rm[k], pm[k] = mMt.rotation, mMt.translation
    # the returns of the effective profiles only (the others are counted in hits)
    profile, r, hits = take_profiles(Rt, pt, bushing, settings, gen, min_hits=min_fraction * settings.n_points)
    effective = hits >= min_fraction * settings.n_points
    points, directions = r.points, r.directions
    if truth is not None:  # ranges along the scanner's rays, expressed through the model's placement
        points = np.einsum("kij,kj->ki", Rm[profile], points) + pm[profile]
        directions = np.einsum("kij,kj->ki", Rm[profile], directions)
    return {
        "points": points,
        "true_points": points - (r.ranges - r.true_ranges)[:, None] * directions,
        "profile": profile,
        "ray_index": r.ray_index,
        "directions": directions,
        "surface": r.surface,
        "poses": poses,
        "hits": hits,
        "effective": effective,
    }
