"""A simulated hand-eye campaign of the profiler (what ``calibrate scanner simulate`` writes).

:func:`simulate_scanner_campaign` draws the true scanner's mount error (optional) and the tracker's
measurement of the sphere, lets the model plan the stations from that measurement, and has the true robot
scan the true sphere from them; :class:`ScannerCampaign` holds the profiles, the joints, the tracker's
measurement and the true robot's URDF with its scanner error.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from bushing_pin.calibration.hand_eye.artefact import ArtefactPrior, SphereArtefact
from bushing_pin.calibration.hand_eye.measurement import ArtefactScan, simulate_artefact_scan
from bushing_pin.calibration.hand_eye.station_plan import with_mount_error
from bushing_pin.calibration.hand_eye.stations import StationSelection, scanner_urdf, stations_configurations

if TYPE_CHECKING:
    from bushing_pin.model import Manipulator
    from bushing_pin.scan.profiler import ProfilerSettings


@dataclass(frozen=True, kw_only=True)
class ScannerCampaign:
    """The profiles the true robot took of the sphere, with what a real campaign would also record.

    Attributes:
        selection: the stations the model chose.
        Q: one configuration per profile, shape ``(P, nq)`` (m, rad).
        scan: the true robot's profiles (scanner frame, m).
        measured: the tracker's measurement of the sphere (tracker frame, m).
        tracker_sigma: the tracker's noise per axis (m).
        truth: the true robot, with its scanner's mount error when there is one.
        scanner: the scanner frame.
        mount: the mount error drawn (6,) (m, rad); zeros without one.
        mount_error: a mount error was drawn.
        seed: the seed of the noise and the mount error.
    """

    selection: StationSelection
    Q: np.ndarray
    scan: ArtefactScan
    measured: SphereArtefact
    tracker_sigma: float
    truth: Manipulator
    scanner: str
    mount: np.ndarray
    mount_error: bool
    seed: int

    def artefact_json(self) -> dict[str, object]:
        """The tracker's measurement as the artefact file holds it (``centre_m``, ``radius_m``, ``sigma_m``)."""
        return {**self.measured.to_dict(), "sigma_m": self.tracker_sigma}

    def true_urdf(self) -> str:
        """The true robot's URDF: as read, or with the scanner's joint at its erroneous mount."""
        urdf_xml = self.truth.urdf_xml
        assert urdf_xml is not None  # both robots are read from URDF files
        if not self.mount_error:
            return urdf_xml
        truth, scanner = self.truth, self.scanner
        return scanner_urdf(
            urdf_xml,
            truth,
            scanner,
            np.array(truth.model.frames[truth.frame_id(scanner)].placement.homogeneous),
            comment=f"true robot, scanner mount error {np.round(self.mount, 6).tolist()} (m, rad), seed {self.seed}",
        )


def simulate_scanner_campaign(
    truth: Manipulator,
    sphere: SphereArtefact,
    scanner: str,
    plan: Callable[[ArtefactPrior], tuple[StationSelection, ProfilerSettings]],
    *,
    tracker_sigma: float,
    mount_error: tuple[float, float] | None = None,
    seed: int = 0,
) -> ScannerCampaign:
    """The true robot scans the true sphere from the stations the model plans on the tracker's measurement.

    Args:
        truth: the true robot (rooted at the tracker frame).
        sphere: the true sphere (tracker frame, m).
        scanner: the scanner frame.
        plan: the model's station plan from the tracker's prior: ``(StationSelection, ProfilerSettings)``
            (e.g. :func:`~bushing_pin.calibration.hand_eye.plan_stations` on the model).
        tracker_sigma: the tracker's noise per axis on the sphere's centre (m).
        mount_error: ``(translation m, rotation rad)`` of a random scanner mount error on the true robot.
        seed: seed of the mount error's direction, the tracker's and the profiler's noise (in that order).
    """
    rng = np.random.default_rng(seed)
    mount = np.zeros(6)
    if mount_error is not None:
        truth, mount = with_mount_error(truth, scanner, mount_error[0], mount_error[1], rng)
    measured = SphereArtefact(sphere.centre + rng.normal(size=3) * tracker_sigma, sphere.radius)
    sel, settings = plan(ArtefactPrior.tracker(measured, tracker_sigma))
    Q, station = stations_configurations(sel.stations)
    scan = simulate_artefact_scan(truth, sphere, scanner, Q, station, settings, rng)
    return ScannerCampaign(
        selection=sel,
        Q=Q,
        scan=scan,
        measured=measured,
        tracker_sigma=tracker_sigma,
        truth=truth,
        scanner=scanner,
        mount=mount,
        mount_error=mount_error is not None,
        seed=seed,
    )
