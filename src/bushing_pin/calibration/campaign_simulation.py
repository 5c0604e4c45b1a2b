"""A simulated geometric calibration campaign (what ``calibrate simulate`` writes).

:func:`simulation_configurations` gives the configurations (random within the limits, or read from a file
and checked against the limits: a simulated robot moves within them); :func:`simulate_calibration` draws
the true robot, measures the campaign and, on request, the noise-free held-out campaign and the true
robot's URDF; :class:`SimulatedCalibration` holds them.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bushing_pin.calibration.files.csvio import read_campaign
from bushing_pin.calibration.files.export import calibrated_urdf
from bushing_pin.calibration.identification.campaign import Campaign
from bushing_pin.calibration.identification.chain import Chain
from bushing_pin.calibration.identification.residuals import Noise
from bushing_pin.calibration.identification.simulate import (
    Spreads,
    TrueRobot,
    held_out_campaign,
    simulate_campaign,
)
from bushing_pin.errors import InvalidParameter


def simulation_configurations(
    chain: Chain, rng: np.random.Generator, poses: int, path: str | os.PathLike[str] | None = None
) -> np.ndarray:
    """The campaign's configurations ``(N, nq)`` (m, rad): ``poses`` random ones, or those of a CSV file.

    Raises:
        InvalidParameter: a configuration of the file outside its joint limits (naming the row and joint).
    """
    if path is None:
        return chain.random_configurations(rng, poses)
    Q = read_campaign(path, chain).read_configurations
    lo, hi = chain.joint_limits()
    for k, theta in enumerate(chain.joint_values(Q)):  # a simulated robot moves within its joint limits
        bad = np.flatnonzero((theta < lo - 1e-12) | (theta > hi + 1e-12))
        if bad.size:
            j = bad[0]
            raise InvalidParameter(
                f"{path}: data row {k + 1}: {chain.names[j]} = {theta[j]:.6g} is outside its "
                f"limits [{lo[j]:.6g}, {hi[j]:.6g}]"
            )
    return Q


@dataclass(frozen=True, kw_only=True)
class SimulatedCalibration:
    """A true robot and its measured campaign.

    Attributes:
        robot: the true robot (its parameters in SI).
        campaign: the noisy campaign (m, rad).
        held: the noise-free held-out campaign, or None.
        true_urdf: the true robot's URDF text, or None.
    """

    robot: TrueRobot
    campaign: Campaign
    held: Campaign | None
    true_urdf: str | None


def simulate_calibration(
    chain: Chain,
    robot: TrueRobot,
    Q: np.ndarray,
    rng: np.random.Generator,
    *,
    measurement: str = "position",
    noise: Noise,
    outliers: float = 0.0,
    outlier_size: float = 2e-3,
    held_out_poses: int | None = None,
    urdf: str | os.PathLike[str] | None = None,
    seed: int = 0,
    progress: Callable[[int], object] | None = None,
) -> SimulatedCalibration:
    """Measure ``robot`` at ``Q``; the held-out campaign and the true URDF on request.

    Args:
        chain: the nominal chain of the measured markers.
        robot: the true robot (:func:`~bushing_pin.calibration.identification.simulate.true_robot`).
        Q: the configurations ``(N, nq)`` (m, rad).
        rng: the generator of the noise, the outliers and then the held-out configurations.
        measurement: ``"position"``, ``"pose"`` or ``"distance"``.
        noise: the measurement noise (m, rad).
        outliers: the fraction of measurements replaced by gross errors.
        outlier_size: the gross errors' size (m).
        held_out_poses: held-out configurations to measure without noise, or None.
        urdf: the nominal URDF the true robot's is written from, or None (no true URDF).
        seed: the true robot's seed (in the URDF's comment).
        progress: called with the configurations measured in each chunk.
    """
    campaign = simulate_campaign(chain, robot, Q, measurement, noise, rng, outliers, outlier_size, progress=progress)
    held = None if held_out_poses is None else held_out_campaign(chain, robot, held_out_poses, measurement, rng)
    true_urdf = None
    if urdf is not None:
        true_urdf = calibrated_urdf(
            Path(urdf).read_text(encoding="utf-8"),
            chain,
            robot.layout,
            robot.x,
            comment=f"true robot drawn by bushing-pin calibrate simulate, seed {seed}",
        )
    return SimulatedCalibration(robot=robot, campaign=campaign, held=held, true_urdf=true_urdf)


def spreads_of(spread: float, spread_rot: float, frame_spread: float, frame_spread_rot: float) -> Spreads:
    """The true robot's error spreads: joints ``spread`` (m) and ``spread_rot`` (rad), base and tool frames."""
    return Spreads(
        placement_m=spread,
        placement_rad=spread_rot,
        offset_m=spread,
        offset_rad=spread_rot,
        base_m=frame_spread,
        base_rad=frame_spread_rot,
        tool_m=frame_spread,
        tool_rad=frame_spread_rot,
    )
