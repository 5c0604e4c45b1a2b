"""Bushing localisation: virtual laser profiler driven by the arm, robust cylinder fit, hook target.

Data flow: :mod:`~bushing_pin.scan.sweep` moves the :mod:`~bushing_pin.scan.profiler`
along the bushing with the arm (Pinocchio placements) -> point cloud in
``base_link`` -> :func:`~bushing_pin.scan.cylinder.fit_cylinder` ->
:mod:`~bushing_pin.scan.target` (both hoisting-hole targets, IK on the model);
:func:`~bushing_pin.scan.localise.localise` runs it all, the world's robot scanning.
:mod:`~bushing_pin.scan.crlb` gives the Cramer-Rao floor of the fit,
:mod:`~bushing_pin.scan.table1` reproduces the paper's Table 1.
"""

from bushing_pin.scan.crlb import CylinderFloor, cylinder_crlb
from bushing_pin.scan.cylinder import CylinderFit, fit_cylinder
from bushing_pin.scan.localise import Localisation, localise
from bushing_pin.scan.noise import range_sigma_factor
from bushing_pin.scan.ply import PointCloud, read_cloud, write_cloud
from bushing_pin.scan.profiler import ProfilerSettings, add_outliers, intersect_bushing, take_profile
from bushing_pin.scan.sweep import (
    ScanResult,
    SweepSettings,
    planned_sweep,
    scan_bushing,
    scanning_configuration,
    sweep,
    sweep_configurations,
)
from bushing_pin.scan.table1 import Table1Report, reproduce_table1
from bushing_pin.scan.target import HookTargetResult, fitted_bushing, hook_target_from_fit

__all__ = [
    "CylinderFit",
    "CylinderFloor",
    "HookTargetResult",
    "Localisation",
    "PointCloud",
    "ProfilerSettings",
    "ScanResult",
    "SweepSettings",
    "Table1Report",
    "add_outliers",
    "cylinder_crlb",
    "fit_cylinder",
    "fitted_bushing",
    "hook_target_from_fit",
    "intersect_bushing",
    "localise",
    "planned_sweep",
    "range_sigma_factor",
    "read_cloud",
    "reproduce_table1",
    "scan_bushing",
    "scanning_configuration",
    "sweep",
    "sweep_configurations",
    "take_profile",
    "write_cloud",
]
