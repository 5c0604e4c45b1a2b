"""``bushing-pin fit``: fit a cylinder to a point cloud file (PLY, CSV or PCD; metres, or ``--units``).

For a cloud from a real scanner: robust geometric least squares on the radial
residual (MAD trimming). When the file carries ray directions (``vx vy vz``)
the range residual along each ray is minimised instead (maximum likelihood for
a laser profiler's range noise); ``--viewpoint X Y Z`` derives them from the sensor origin (m, the
cloud's frame) for a cloud that has none, e.g. a PCD's VIEWPOINT; ``--no-rays`` ignores them. Points
whose ray meets the surface from inside (an inner wall seen through an opening) are dropped in the
ray-aware fit and counted.

The fit checks itself before it answers (standard errors against the radius, residual structure
per profile and arc sector, the variance factor against ``--noise``, the radius against the scene's
bushing for a unit slip): a failed check is one line and exit status 3, nothing written;
``--accept-suspect`` turns it into a warning and puts the verdict in the JSON.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bushing_pin.cli._args import (
    check_outputs,
    commit_outputs,
    finite_float,
    input_file,
    pos_length,
    renamed,
)
from bushing_pin.cli._common import add_model_options, load_belief
from bushing_pin.io import atomic_write_bytes, atomic_write_json, report_path
from bushing_pin.magnitude import LENGTH_UNITS
from bushing_pin.scan.cloud_fit import fit_cloud
from bushing_pin.scan.plots import render_fit_png
from bushing_pin.scan.ply import read_cloud
from bushing_pin.scan.report_text import cylinder_fit_text
from bushing_pin.scan.target import aim_hooks

EXAMPLES = """examples:
  bushing-pin scan -o cloud.ply -o cloud.csv && bushing-pin fit cloud.ply
  bushing-pin fit cloud.csv --json
  bushing-pin fit cloud.ply --png fit.png --report fit.json --trim 3
  bushing-pin fit cloud.ply --hook-target       # aim both hooks (add --urdf calibrated.urdf, --scene hall.yaml)
  bushing-pin fit cloud.csv --incidence-exponent 1
  bushing-pin fit cloud.ply --units m --accept-suspect   # --units mm: a cloud in mm; --noise 0.2mm: check it

a real scan without rays, sensor at the origin of its frame (e.g. a PCD from PCL):
  bushing-pin fit mug.pcd --viewpoint 0 0 0 --incidence-exponent 1

file formats: PLY (ascii or binary; vertex x y z in m, optional profile, vx vy vz),
CSV with a header row (x,y,z[,profile][,vx,vy,vz]; '#' lines are comments),
PCD (ascii, binary or binary_compressed; x y z in m, rows of NaN = no return).
"""


def _trim(text: str) -> float:
    value = finite_float(text)
    if not 2.0 <= value <= 100.0:
        raise argparse.ArgumentTypeError(f"must be in [2, 100] robust standard deviations, got {text}")
    return value


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``fit`` subcommand."""
    p = sub.add_parser(
        "fit",
        help="robust cylinder fit of a point cloud file (m; prints mm, deg)",
        description=__doc__,
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("cloud", type=input_file, help="point cloud, .ply, .csv or .pcd (coordinates in m)")
    p.add_argument(
        "--trim",
        type=_trim,
        default=3.5,
        help="outlier threshold in robust standard deviations of the residual (default 3.5, in [2, 100])",
    )
    p.add_argument(
        "--units",
        choices=tuple(LENGTH_UNITS),
        default="m",
        help="unit of the coordinates in the cloud file and of --viewpoint (default m)",
    )
    p.add_argument(
        "--noise",
        type=pos_length,
        default=None,
        metavar="SIGMA",
        help="the sensor's noise (m at normal incidence, units accepted: 0.5mm): checks the residuals against it",
    )
    p.add_argument(
        "--accept-suspect",
        action="store_true",
        help="answer even when a self-check fails (a loud warning; the verdict is in the JSON) instead of exit 3",
    )
    p.add_argument("--no-rays", action="store_true", help="ignore ray directions in the file (fit rho - R)")
    p.add_argument("--plain", action="store_true", help="no outlier rejection (plain least squares)")
    p.add_argument(
        "--viewpoint",
        type=finite_float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        default=None,
        help="sensor origin (in --units, frame of the cloud): rays from it to each point, for a ray-aware fit",
    )
    p.add_argument(
        "--incidence-exponent",
        type=finite_float,
        default=0.0,
        metavar="K",
        help="ray-aware fit: range noise grows as 1/cos(incidence)^K (default 0: constant; 1 suits most real sensors)",
    )
    p.add_argument(
        "--report", type=Path, default=None, metavar="FILE", help="write the fit (what --json prints) as JSON (SI)"
    )
    p.add_argument("--png", type=Path, default=None, metavar="FILE", help="PNG of the cloud and fitted cylinder")
    renamed(p, "--report", "--out")
    renamed(p, "--png", "--plot")
    p.add_argument(
        "--hook-target",
        action="store_true",
        help="also aim both hooks: the scene's hole layout on the fitted axis, IK on the model (--urdf, --scene)",
    )
    p.add_argument("--json", action="store_true", help="print JSON (SI units) instead of a table")
    add_model_options(p, simulates=False)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Read, fit, report; returns the exit status."""
    check_outputs([("--report", args.report, (".json",)), ("--png", args.png, (".png",))])
    cloud = read_cloud(args.cloud)
    from bushing_pin.scene import load_scene

    result = fit_cloud(
        cloud,
        load_scene(args.scene).bushing.radius,
        units=args.units,
        viewpoint=args.viewpoint,
        no_rays=args.no_rays,
        trim=args.trim,
        robust=not args.plain,
        incidence_exponent=args.incidence_exponent,
        noise=args.noise,
        accept_suspect=args.accept_suspect,
    )
    fit, points, rays = result.fit, result.points, result.rays
    out: dict[str, object] = {
        "file": report_path(args.cloud, args.report),
        "units": args.units,
        "used_rays": rays is not None,
        "fit": fit.to_dict(),
    }
    aim = None
    if args.hook_target:
        scene, arm = load_belief(args)
        aim = aim_hooks(arm, fit, scene.bushing)
        out["model"] = report_path(arm.source, args.report)
        out["hook_target"] = aim.to_dict()
    png = (
        None
        if args.png is None
        else render_fit_png(points, fit, cloud.profile, title=f"cylinder fit of {args.cloud.name}")
    )
    # everything is computed: write
    if args.report is not None:
        atomic_write_json(args.report, out)
    if png is not None:
        atomic_write_bytes(args.png, png)
    commit_outputs()  # both files or none, before saying so
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    model = None if aim is None else str(out["model"])
    for line in cylinder_fit_text(str(args.cloud), fit, rays is not None, aim, model, arm if aim is not None else None):
        print(line)
    for path in (args.report, args.png):
        if path is not None:
            print(f"wrote {path}")
    return 0
