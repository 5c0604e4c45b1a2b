"""The flange-pose hand-eye from files (what ``calibrate scanner fit --flange-poses`` reports).

:func:`fit_flange_files` reads the profiles (sensor frame) and the flange poses (robot base frame), checks
that they go together and are in the stated unit, drops each profile's background (all but its largest
connected run) and fits the sensor's placement on the flange
(:func:`~bushing_pin.calibration.hand_eye.flange.fit_flange_hand_eye`). :func:`flange_sphere` states
the sphere from an artefact file or the command line.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from bushing_pin.calibration.hand_eye.files import read_artefact_file
from bushing_pin.calibration.hand_eye.flange import FlangeHandEye, fit_flange_hand_eye
from bushing_pin.calibration.hand_eye.flange_model import FlangeOptions
from bushing_pin.calibration.hand_eye.flange_poses import read_flange_poses
from bushing_pin.calibration.hand_eye.start import largest_runs
from bushing_pin.errors import MalformedFile

PathLike = str | os.PathLike[str]


@dataclass(frozen=True)
class FlangeFileFit:
    """The sensor's placement on the flange fitted from files, with the report.

    Attributes:
        n_poses: the flange poses read (one per profile).
        result: the fit (the placement ``flange_M_sensor`` in m, rad; its self-check verdict).
        report: the JSON report (SI): the files, their units, the background dropped, the noise, the fit.
    """

    n_poses: int
    result: FlangeHandEye
    report: dict[str, Any]

    def lines(self) -> list[str]:
        """The report for people: returns kept, the placement (mm), the sphere, the standard errors, the verdict."""
        result, report = self.result, self.report
        X, quat = result.placement, np.round(report["flange_M_sensor"]["quaternion_xyzw"], 6)
        formal_r, formal_t = result.formal_se
        return [
            f"{self.n_poses} flange poses, {int(result.kept.sum())} returns kept ({report['background_dropped']} "
            f"background, {result.n_outliers} outliers, {result.n_grazing} grazing dropped); {result.residual_kind} "
            f"residuals, RMS {result.rms * 1e3:.4f} mm, variance factor {result.variance_factor:.3f}",
            f"flange_M_sensor xyz {np.round(X[:3, 3] * 1e3, 4).tolist()} mm, quaternion xyzw {quat.tolist()}",
            f"sphere centre {np.round(result.centre * 1e3, 4).tolist()} mm, radius {result.radius * 1e3:.4f} mm; "
            f"standard errors rotation {result.rotation_se * 1e3:.3f} mrad, translation "
            f"{result.translation_se * 1e3:.4f} mm (larger of formal {formal_r * 1e3:.3f} mrad / "
            f"{formal_t * 1e3:.4f} mm and leave-one-profile-out)",
            result.verdict.summary(),
        ]


def flange_sphere(
    artefact: PathLike | None,
    tracker_sigma: float,
    sphere: tuple[float, float, float] | None,
    radius: float,
    fit_radius: bool,
) -> tuple[float | None, tuple[np.ndarray, np.ndarray] | None]:
    """``(radius or None (fitted), centre prior or None)`` of the sphere the sensor scanned.

    Args:
        artefact: an artefact file (its radius and, when known, its centre in the robot's base frame), or None.
        tracker_sigma: the tracker's noise per axis (m) where the file states none.
        sphere: the centre measured (m, robot base frame) when there is no file, or None (unknown).
        radius: the certified radius (m), unless the file states one.
        fit_radius: fit the radius instead.

    Returns:
        The radius (m; None when fitted) and ``(centre (3,), covariance (3, 3))`` (m, m^2) or None.
    """
    the_radius: float | None = None if fit_radius else radius
    if artefact is None:
        prior = None if sphere is None else (np.array(sphere), np.eye(3) * tracker_sigma**2)
        return the_radius, prior
    stated = read_artefact_file(artefact, tracker_sigma)
    if not fit_radius and stated.radius is not None:
        the_radius = stated.radius
    return the_radius, stated.centre_prior()


def fit_flange_files(
    profiles: PathLike,
    flange_poses: PathLike,
    *,
    units: str = "m",
    angles: str = "rad",
    noise: float,
    max_gap: float = 2e-3,
    radius: float = 0.1,
    fit_radius: bool = False,
    artefact: PathLike | None = None,
    sphere: tuple[float, float, float] | None = None,
    tracker_sigma: float = 5e-5,
    ray_origin: tuple[float, float, float] | None = None,
    pose_bias: float = 2e-4,
    accept_suspect: bool = False,
) -> FlangeFileFit:
    """Fit the sensor's placement on the flange from a profiles file and a flange-poses file.

    Args:
        profiles: the profiles (``.csv``/``.ply``: ``profile, x, y, z`` in the sensor frame, ``units``).
        flange_poses: the flange poses (``.csv``), one per profile, robot base frame (``units``, ``angles``).
        units: ``"m"`` or ``"mm"``, the unit of lengths in both files and of ``ray_origin``.
        angles: ``"rad"`` or ``"deg"``, the unit of the poses' roll, pitch, yaw.
        noise: the profiler's range noise, 1 sigma (m).
        max_gap: a jump above this (m) ends a profile's run (the background is beyond it).
        radius: the sphere's certified radius (m), unless ``artefact`` states one.
        fit_radius: fit the radius instead.
        artefact: an artefact file (:func:`flange_sphere`), or None.
        sphere: the sphere's centre (m, robot base frame) without a file, or None (unknown).
        tracker_sigma: the tracker's noise per axis on the centre (m) where the file states none.
        ray_origin: the fan's apex in the sensor frame (``units``), or None (geometric residuals).
        pose_bias: the robot's positioning error per pose tolerated by the residual check (m).
        accept_suspect: a failed self-check warns instead of refusing.

    Raises:
        MalformedFile: no profile index, indices beyond the poses, or returns far enough to be millimetres.
        SuspectResult: the fit fails a self-check and ``accept_suspect`` is false.
    """
    from bushing_pin.scan.ply import read_cloud

    scale = 1e-3 if units == "mm" else 1.0
    F = read_flange_poses(flange_poses, scale, np.pi / 180 if angles == "deg" else 1.0)
    cloud = read_cloud(profiles)
    if cloud.profile is None:
        raise MalformedFile(f"{profiles}: no 'profile' column/property: every return needs its profile index")
    points, profile = cloud.points * scale, np.asarray(cloud.profile, dtype=int)
    if profile.min() < 0 or profile.max() >= len(F):
        raise MalformedFile(
            f"{profiles}: profile indices {profile.min()}..{profile.max()} but {flange_poses} has {len(F)} poses"
        )
    extent = float(np.max(np.abs(points)))
    if extent > 5.0:
        raise MalformedFile(f"{profiles}: returns up to {extent:.3g} m from the sensor; millimetres? (--units mm)")
    keep = largest_runs(points, profile, max_gap)
    the_radius, centre_prior = flange_sphere(artefact, tracker_sigma, sphere, radius, fit_radius)
    origin = None if ray_origin is None else np.array(ray_origin) * scale
    options = FlangeOptions(
        sigma=noise, radius=the_radius, ray_origin=origin, centre_prior=centre_prior, pose_bias=pose_bias
    )
    result = fit_flange_hand_eye(F, points[keep], profile[keep], options, accept_suspect=accept_suspect)
    report = {
        "profiles": str(profiles),
        "flange_poses": str(flange_poses),
        "units": {"length": units, "angles": angles},
        "background_dropped": int((~keep).sum()),
        "sigma_m": noise,
        **result.to_dict(),
    }
    return FlangeFileFit(len(F), result, report)
