"""``bushing-pin calibrate scanner fit PROFILES --flange-poses POSES.csv``: any line profiler on any robot.

Files:

* **profiles** (``.csv``/``.ply``): ``profile, x, y, z`` in the sensor's own frame (m, or ``--units mm``;
  the laser plane ``y = 0``); whatever the frame's origin (``--ray-origin`` gives the fan's apex, else the
  residuals are geometric);
* **flange poses** (``.csv``): ``profile, x, y, z`` and ``qx, qy, qz, qw`` or ``roll, pitch, yaw`` (fixed
  axes X, Y, Z: Fanuc's W, P, R), the flange in the robot's base frame at each profile (m and rad, or
  ``--units mm`` and ``--angles deg``);
* **artefact** (``.json``, optional): ``{"kind": "sphere", "centre_m": [x, y, z] or null, "radius_m": r,
  "sigma_m": s}``, the centre in the robot's base frame (null: unknown).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bushing_pin.cli._args import check_outputs, commit_outputs, pos_length


def add_flange_options(f: argparse.ArgumentParser) -> None:
    """``calibrate scanner fit``'s inputs (``--joints`` or ``--flange-poses``) and the flange-pose options."""
    src = f.add_mutually_exclusive_group(required=True)
    src.add_argument("--joints", type=Path, help="joints CSV (one row per profile), with --urdf")
    src.add_argument(
        "--flange-poses",
        type=Path,
        help="flange poses CSV: profile,x,y,z and qx,qy,qz,qw or roll,pitch,yaw (fixed axes; Fanuc W,P,R), "
        "one per profile, robot base frame (m, rad; see --units, --angles)",
    )
    f.add_argument(
        "--units", choices=("m", "mm"), default="m", help="length unit of the profiles and poses (default m)"
    )
    f.add_argument("--angles", choices=("rad", "deg"), default="rad", help="unit of roll,pitch,yaw (default rad)")
    f.add_argument(
        "--ray-origin",
        type=float,
        nargs=3,
        default=None,
        metavar=("X", "Y", "Z"),
        help="apex of the laser fan in the sensor frame (--units; default unknown: geometric residuals)",
    )
    f.add_argument("--fit-radius", action="store_true", help="fit the sphere's radius instead of --radius")
    f.add_argument(
        "--max-gap", type=pos_length, default=2e-3, help="a jump above this ends a profile's run (default 2mm)"
    )
    f.add_argument(
        "--pose-bias",
        type=pos_length,
        default=2e-4,
        help="the robot's positioning error per pose tolerated by the residual check (default 0.2mm)",
    )
    f.add_argument("--accept-suspect", action="store_true", help="a failed self-check warns instead of refusing")


def run_flange_fit(args: argparse.Namespace) -> int:
    """Fit the sensor's placement on the flange from the flange poses; write the report."""
    from bushing_pin.calibration.flange_files import fit_flange_files
    from bushing_pin.errors import InvalidParameter
    from bushing_pin.io import atomic_write_json

    if args.output is not None:
        raise InvalidParameter("-o writes a URDF: with --flange-poses there is none (use --report)")
    check_outputs([("--report", args.report, (".json",))])
    fit = fit_flange_files(
        args.profiles,
        args.flange_poses,
        units=args.units,
        angles=args.angles,
        noise=args.noise,
        max_gap=args.max_gap,
        pose_bias=args.pose_bias,
        ray_origin=args.ray_origin,
        accept_suspect=args.accept_suspect,
        radius=args.radius,
        fit_radius=args.fit_radius,
        artefact=args.artefact,
        sphere=args.sphere,
        tracker_sigma=args.tracker_sigma,
    )
    if args.report is not None:
        atomic_write_json(args.report, fit.report)
    commit_outputs()  # every file or none, before anything says so
    if args.json:
        print(json.dumps(fit.report, indent=2))
        return 0
    print("\n".join(fit.lines()))
    if args.report is not None:
        print(f"wrote {args.report}")
    return 0
