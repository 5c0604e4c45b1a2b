"""A cylinder fit of a point cloud file's points (what ``bushing-pin fit`` reports).

:func:`fit_cloud` scales the cloud to metres, takes its rays (the file's, or from a viewpoint), fits the
cylinder (:func:`~bushing_pin.scan.cylinder.fit_cylinder`, which checks itself) and adds a unit-slip check:
the fitted radius against the expected one (the scene's bushing). :class:`CloudFit` holds the points used.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from bushing_pin.magnitude import LENGTH_UNITS, unit_check
from bushing_pin.scan.cylinder import CylinderFit, fit_cylinder
from bushing_pin.scan.ply import PointCloud
from bushing_pin.verdict import Verdict, judge


@dataclass(frozen=True)
class CloudFit:
    """The fit of a cloud with the points and rays it used.

    Attributes:
        fit: the cylinder fit (m, rad) with its verdict, the unit check among its checks.
        points: the cloud's points in metres, shape ``(N, 3)`` (the cloud's frame).
        rays: the unit ray directions used, shape ``(N, 3)``, or None (a fit of ``rho - R``).
    """

    fit: CylinderFit
    points: np.ndarray
    rays: np.ndarray | None


def cloud_rays(
    points: np.ndarray, directions: np.ndarray | None, viewpoint: Sequence[float] | None, no_rays: bool
) -> np.ndarray | None:
    """The unit rays of a cloud ``(N, 3)``: from ``viewpoint`` (m) to each point (m), else the file's, or None.

    ``no_rays`` ignores both (the fit then minimises ``rho - R``).
    """
    if no_rays:
        return None
    if viewpoint is None:
        return directions
    v = points - np.asarray(viewpoint)
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)


def fit_cloud(
    cloud: PointCloud,
    expected_radius: float,
    *,
    units: str = "m",
    viewpoint: Sequence[float] | None = None,
    no_rays: bool = False,
    trim: float = 3.5,
    robust: bool = True,
    incidence_exponent: float = 0.0,
    noise: float | None = None,
    accept_suspect: bool = False,
) -> CloudFit:
    """Fit a cylinder to a cloud given in ``units``, checked against the expected radius for a unit slip.

    Args:
        cloud: the cloud as read, its points in ``units``.
        expected_radius: the radius a plausible fit is near (m), e.g. the scene's bushing radius.
        units: the cloud's unit of length (a key of :data:`~bushing_pin.magnitude.LENGTH_UNITS`).
        viewpoint: the sensor origin in ``units`` (the cloud's frame): rays from it to each point.
        no_rays: ignore ray directions (the file's and ``viewpoint``).
        trim: outlier rejection threshold in robust sigmas.
        robust: reject outliers (False: plain least squares).
        incidence_exponent: the ray-aware fit's range noise grows as ``1/cos(incidence)^K``.
        noise: the sensor's noise (m at normal incidence) to check the residuals against, or None.
        accept_suspect: answer even when a self-check fails (a loud warning).

    Raises:
        SuspectResult: a self-check failed (the unit check too) and ``accept_suspect`` is false.
    """
    unit = LENGTH_UNITS[units]
    points = cloud.points if unit == 1.0 else cloud.points * unit
    rays = cloud_rays(points, cloud.directions, None if viewpoint is None else unit * np.asarray(viewpoint), no_rays)
    fit = fit_cylinder(
        points,
        directions=rays,
        trim=trim,
        robust=robust,
        incidence_exponent=incidence_exponent,
        profiles=cloud.profile,
        noise=noise,
        accept_suspect=accept_suspect,
    )
    # a unit slip: the radius against the expected one (a mug or a can is plausible, 1000x is not)
    unit_ok = unit_check("fitted radius", fit.radius, expected_radius, "the scene's bushing radius", units, "--units")
    judge("cylinder fit", [unit_ok], accept_suspect=accept_suspect)
    if fit.verdict is not None:
        checks = (*fit.verdict.checks, unit_ok)
        fit = replace(fit, verdict=Verdict("cylinder fit", checks, fit.verdict.accepted_suspect or not unit_ok.passed))
    return CloudFit(fit, points, rays)
