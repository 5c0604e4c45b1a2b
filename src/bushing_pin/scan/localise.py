"""Bushing localisation as one call: scan with the world, fit, aim both hooks with the model.

:func:`localise` is what ``bushing-pin scan``, ``simulate``, ``view`` and the demo share:

1. the model places the coarse position and the sweep on the bushing it was told about
   (the scene's); the profiler measures the *world's* bushing with the *world's* robot at
   the commanded joints, the cloud is built through the model's scanner placement
   (:func:`~bushing_pin.scan.sweep.scan_bushing`);
2. optional spurious returns are added (a stress test of the robust fit);
3. the ray-aware cylinder fit (:func:`~bushing_pin.scan.cylinder.fit_cylinder`, weighted with
   the profiler's incidence exponent: the sensor's noise model is known; the scene's axis as the
   hint and the profiler's noise stated (without injected outliers), so the fit takes its hinted path
   when that passes) and the
   scene's bushing moved onto the fitted axis (:func:`~bushing_pin.scan.target.fitted_bushing`);
4. both hook targets from the fit, solved on the model and judged on the world's robot
   (:func:`~bushing_pin.scan.target.hook_target_from_fit`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bushing_pin.errors import InvalidParameter
from bushing_pin.model import Manipulator
from bushing_pin.scan.cylinder import CylinderFit, fit_cylinder
from bushing_pin.scan.profiler import ProfilerSettings, add_outliers
from bushing_pin.scan.sweep import ScanResult, SweepSettings, scan_bushing
from bushing_pin.scan.target import HookTargetResult, fitted_bushing, hook_target_from_fit
from bushing_pin.scene import Bushing, Scene, axis_angle_deg
from bushing_pin.world import World


@dataclass(frozen=True)
class Localisation:
    """A scan, its fit and the hook targets (scene frame, SI).

    Attributes:
        scan: the sweep (stations, hits, the cloud without the added outliers).
        points: ``(N, 3)`` the fitted cloud (with outliers if any were added), m.
        fit: the cylinder fit.
        fitted: the scene's bushing moved onto the fitted axis (what the workflow plan uses).
        target: both hook targets, their IK on the model and the landing on the world's robot.
        truth: the world's bushing (for the errors).
    """

    scan: ScanResult
    points: np.ndarray
    fit: CylinderFit
    fitted: Bushing
    target: HookTargetResult
    truth: Bushing

    @property
    def fit_errors(self) -> dict[str, float]:
        """Fit vs the true bushing: axis angle (rad), point-to-axis distance (m), radius error (m)."""
        return {
            "axis_angle_error_rad": float(np.radians(axis_angle_deg(self.fit.direction, self.truth.direction))),
            "axis_position_error_m": float(self.truth.distance_to_axis(self.fit.point[None])[0]),
            "radius_error_m": float(self.fit.radius - self.truth.radius),
        }

    def to_dict(self) -> dict[str, object]:
        """JSON form (SI; no point arrays)."""
        return {
            "scan": self.scan.summary(),
            "fit": self.fit.to_dict(),
            "fit_errors": self.fit_errors,
            "hook_target": self.target.to_dict(),
            "landing_error_m": self.target.landing_error,
        }


def localise(
    model: Manipulator,
    scene: Scene,
    *,
    world: World | None = None,
    settings: ProfilerSettings | None = None,
    sweep_settings: SweepSettings | None = None,
    outliers: float = 0.0,
    rng: np.random.Generator | int | None = 0,
) -> Localisation:
    """Scan the world's bushing, fit it, aim both hooks with the model, judge them in the world.

    Args:
        model: the belief's robot, rooted at the scene frame (:func:`bushing_pin.world.load_model`).
        scene: the scene the software was told about (its bushing places the scan and lays out the holes).
        world: the true robot and scene (default: ``model`` and ``scene``, a perfect model).
        settings: profiler parameters (default: the paper's).
        sweep_settings: the sweep (default: the paper's).
        outliers: fraction of points replaced by spurious returns along their rays (0..1).
        rng: generator or seed (noise, dropout, outliers).

    Raises:
        InvalidParameter: no effective profile (the message gives the hits per profile).
        Unreachable: the scan or the hook targets are out of reach.
    """
    world = world or World(model, scene, model.source)
    settings = settings or ProfilerSettings.paper()
    sweep_settings = sweep_settings or SweepSettings()
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    scan = scan_bushing(model, scene.bushing, settings, sweep_settings, gen, world=world)
    if len(scan.points) == 0:
        raise InvalidParameter(
            f"no effective profile among {scan.n_profiles}: hits per profile {scan.hits.tolist()} of "
            f"{settings.n_points} rays, a fraction {sweep_settings.min_fraction:g} of them needed; check the measuring "
            "window, the clearance, the fan, the misalignment, the dropout and the fraction (and, with a true "
            "robot, that the model's scanner frame is calibrated)"
        )
    points = scan.points
    if outliers > 0:
        points, _ = add_outliers(points, scan.directions, outliers, gen)
    fit = fit_cylinder(
        points,
        directions=scan.directions,
        reference_direction=scene.bushing.direction,
        incidence_exponent=settings.incidence_exponent,  # the sensor's noise model (its datasheet), known
        # the belief's axis and the sensor's noise: the hinted path (the full search when it fails). Not with
        # injected spurious returns: there the start moves the trimmed set at its margin (~0.03 standard
        # errors), and the full search is what `bushing-pin fit` of the written cloud reproduces
        axis_hint=scene.bushing.direction if outliers == 0 else None,
        noise=settings.sigma if settings.sigma > 0 and outliers == 0 else None,
    )
    target = hook_target_from_fit(model, fit, scene.bushing, world=world)
    return Localisation(scan, points, fit, fitted_bushing(fit, scene.bushing), target, world.bushing)
