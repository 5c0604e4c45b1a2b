"""Fit a point cloud: the virtual profiler scans the bushing, the cloud goes through a PLY file, the fit finds the axis.

Run: ``python examples/fit_cloud.py [OUT_DIR] [CLOUD]`` (default: a temporary folder). Writes ``scan.ply``
(the simulated scan, 0.2 mm range noise, with profile indices and ray directions) there, reads it back and
fits the cylinder with the ray-aware residual; prints the fit against the true bushing (radius error in
mm, axis angle in deg, axis offset in mm). With ``CLOUD`` (a .ply, .csv or .pcd of a real scanner, m) it
fits that file instead and prints the fit alone (e.g. ``tests/data/osd_test31_cylinder.pcd``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from _out import output_folder

from bushing_pin.scan import PointCloud, ProfilerSettings, fit_cylinder, read_cloud, scan_bushing, write_cloud
from bushing_pin.scene import load_scene
from bushing_pin.world import load_model


def _report(fit) -> None:
    print(
        f"fit: radius {1e3 * fit.radius:.3f} mm, axis direction {np.round(fit.direction, 5)}, "
        f"{fit.n_inliers} of {fit.n_points} points kept, RMS {1e3 * fit.rms:.3f} mm"
    )


def main() -> int:
    """Scan, write, read, fit, compare with the truth (or fit a given file); exit 1 if the fit is off."""
    if len(sys.argv) > 2:
        fit = fit_cylinder(read_cloud(Path(sys.argv[2])).points)
        _report(fit)
        return 0
    scene = load_scene()
    model = load_model(None, scene)
    scan = scan_bushing(model, scene.bushing, settings=ProfilerSettings(sigma=2e-4), rng=np.random.default_rng(5))
    with output_folder(sys.argv[1:2]) as out:
        path = write_cloud(out / "scan.ply", PointCloud(scan.points, scan.profile, scan.directions))
        cloud = read_cloud(path)
        print(f"wrote {path.name}: {len(cloud.points)} points in {len(np.unique(cloud.profile))} profiles")
    fit = fit_cylinder(cloud.points, directions=cloud.directions)
    _report(fit)
    truth = scene.bushing
    radius_error = abs(fit.radius - truth.radius)
    angle = float(np.degrees(np.arccos(min(1.0, abs(float(fit.direction @ truth.direction))))))
    offset = fit.point - truth.point
    offset -= (offset @ truth.direction) * truth.direction  # distance of the fitted point from the true axis
    print(
        f"vs the true bushing: radius {1e3 * radius_error:.4f} mm off, axis {angle:.5f} deg, "
        f"{1e3 * np.linalg.norm(offset):.4f} mm off the axis"
    )
    return 0 if radius_error < 1e-4 and angle < 0.01 and np.linalg.norm(offset) < 1e-4 else 1


if __name__ == "__main__":
    raise SystemExit(main())
