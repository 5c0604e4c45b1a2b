"""The ``calibrate landing`` study: calibrate (simulated or from files), then land both hooks.

:func:`landing_study` identifies the model from a campaign (simulated from a seed exactly as
``calibrate simulate --seed`` draws it, or read from a measured CSV with the robot it measured) and
evaluates :func:`~bushing_pin.calibration.landing.evaluate.hook_landing` for the nominal and the calibrated
model; :class:`LandingStudy` holds the report with where its data came from, its JSON and its text.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from bushing_pin.calibration.files.csvio import read_measured_campaign
from bushing_pin.calibration.identification.identify import identify
from bushing_pin.calibration.identification.simulate import Spreads, TrueRobot, simulate_campaign, true_robot
from bushing_pin.calibration.landing.evaluate import hook_landing
from bushing_pin.calibration.landing.report import LandingReport
from bushing_pin.model import Manipulator

if TYPE_CHECKING:
    from bushing_pin.calibration.files.exports import ExportConvention
    from bushing_pin.calibration.identification.chain import Chain
    from bushing_pin.calibration.identification.residuals import Noise
    from bushing_pin.scene.bushing import Bushing


@dataclass(frozen=True)
class LandingStudy:
    """The landing report of one calibration, with its data's source.

    Attributes:
        source: where the campaign came from (``simulated``, its seed, measurement and poses, or the campaign
            and true-robot files) and the measured markers.
        sigma: the measurement noise the identification weighted with (m).
        report: the landing of the nominal and calibrated models (m, rad; measurement frame).
        markers: the measured markers.
    """

    source: dict[str, Any]
    sigma: float
    report: LandingReport
    markers: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """The JSON report (SI): ``source``, ``sigma_m`` and the landing report's keys."""
        return {"source": self.source, "sigma_m": self.sigma, **self.report.to_dict()}

    def lines(self) -> list[str]:
        """The report for people: the hook targets' setting (mm), the landing table and what each model is."""
        report = self.report
        both = "upper_hook" in self.markers
        return [
            f"hook targets in the measurement frame; hook_telescope {report.hook_telescope * 1e3:.1f} mm, boom "
            f"length {report.boom_length * 1e3:.1f} mm at shift 0 (chassis held along the line)",
            report.table(),
            "nominal: closed form, base = measurement frame; nominal_fit: base frame and markers fitted; calibrated: "
            "numeric IK on the identified model"
            + (
                " (both hooks measured: each hook aimed at its hole)."
                if both
                else ". The upper hook was not measured (not calibrated): add --frame upper_hook."
            ),
        ]


def landing_study(
    chain: Chain,
    arm: Manipulator,
    bushing: Bushing,
    noise: Noise,
    *,
    seed: int = 0,
    measurement: str = "position",
    poses: int = 50,
    campaign: str | os.PathLike[str] | None = None,
    true_urdf: str | os.PathLike[str] | None = None,
    units: str = "m",
    fixed: dict[str, float] | None = None,
    convention: ExportConvention | None = None,
    positions: int = 5,
) -> LandingStudy:
    """Calibrate, then aim both hooks at the bushing's holes with the nominal and the calibrated model.

    Args:
        chain: the nominal chain of the measured markers (``hook_tcp`` among them).
        arm: the nominal manipulator (closed-form IK).
        bushing: the bushing in the measurement frame (m).
        noise: the measurement noise (m, rad).
        seed: the simulated true robot's seed (its campaign draws from ``seed + 1``).
        measurement: the simulated campaign's kind (``"position"`` or ``"pose"``).
        poses: the simulated campaign's configurations.
        campaign: a measured campaign CSV instead of a simulated one (with ``true_urdf``).
        true_urdf: the true robot the campaign measured (URDF in the measurement frame).
        units: the campaign's unit of positions (a key of ``calibration.files.UNITS``).
        fixed: values (m, rad) of joints the campaign has no column for.
        convention: the controller's export conventions of the campaign.
        positions: hole positions from installed to extracted (>= 1).

    Raises:
        InvalidParameter: a malformed campaign or only one of ``campaign`` and ``true_urdf``.
    """
    from bushing_pin.errors import InvalidParameter

    if (campaign is None) != (true_urdf is None):
        raise InvalidParameter("a measured campaign and the true robot it measured go together")
    truth: TrueRobot | Manipulator
    if campaign is None:  # the same draws as `calibrate simulate --seed`
        truth = true_robot(chain, Spreads(), seed)
        rng = np.random.default_rng(seed + 1)
        Q = chain.random_configurations(rng, poses)
        data = simulate_campaign(chain, truth, Q, measurement, noise, rng)
        source: dict[str, Any] = {"simulated": True, "seed": seed, "measurement": measurement, "poses": poses}
    else:
        truth = Manipulator.from_urdf(true_urdf)
        data = read_measured_campaign(campaign, chain, units=units, fixed=fixed, convention=convention)
        source = {"simulated": False, "campaign": str(campaign), "true_urdf": str(true_urdf)}
    source["markers"] = list(chain.marker_names)
    result = identify(chain, data, noise)
    report = hook_landing(chain, truth, result, data, bushing, positions=positions, arm=arm)
    return LandingStudy(source, noise.sigma, report, tuple(chain.marker_names))
