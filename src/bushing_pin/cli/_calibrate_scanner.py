"""``bushing-pin calibrate scanner stations|simulate|fit``: the profiler's hand-eye calibration (not a command module).

Files (SI):

* **profiles** (``.csv`` or ``.ply``, the cloud formats of ``scan``/``fit``): every return as a point
  ``x, y, z`` in the *scanner's* frame (m; a line profiler gives ``y = 0``) with its ``profile`` index; the
  ray is the line from the scanner's origin through the point, the range its distance;
* **joints** (``.csv``): one row per profile (row k = profile k), a column per joint (m, rad), as the
  configuration lists of ``calibrate``;
* **artefact** (``.json``): what the tracker measured, ``{"kind": "sphere", "centre_m": [x, y, z],
  "radius_m": r, "sigma_m": s}`` in the tracker frame (the calibrated URDF's root); ``--sphere X Y Z``
  gives the same on the command line.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from bushing_pin.cli._args import (
    LazyBar,
    angle,
    check_outputs,
    commit_outputs,
    int_at_least,
    length,
    pos_length,
    seed,
)
from bushing_pin.cli._calibrate_flange import add_flange_options


class _MountError(argparse.Action):
    """``--mount-error LENGTH ANGLE``: a length (m) and an angle (rad), units accepted."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        try:
            setattr(namespace, self.dest, (length(values[0]), angle(values[1])))
        except argparse.ArgumentTypeError as exc:
            parser.error(f"argument {option_string}: {exc}")


EXAMPLES = """examples:
  bushing-pin calibrate simulate --frame hook_tcp --frame upper_hook --frame lower_scanner --poses 50 \\
      --seed 1 -o campaign.csv --true-urdf true.urdf
  bushing-pin calibrate fit campaign.csv --frame hook_tcp --frame upper_hook --frame lower_scanner \\
      -o calibrated.urdf
  bushing-pin calibrate scanner simulate --urdf calibrated.urdf --true-urdf true.urdf --seed 1 \\
      -o profiles.csv --joints joints.csv --artefact sphere.json
  bushing-pin calibrate scanner fit profiles.csv --joints joints.csv --artefact sphere.json \\
      --urdf calibrated.urdf -o calibrated_scanner.urdf --report hand_eye.json
  bushing-pin calibrate scanner stations --urdf calibrated.urdf --stations 8 -o joints.csv   # a real campaign
  bushing-pin calibrate scanner simulate --mount-error 2mm 3mrad --true-out true.urdf -o p.ply --joints j.csv
"""


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--urdf", type=Path, default=None, help="the model (calibrated URDF; default the committed nominal one)"
    )
    p.add_argument(
        "--scanner",
        default="lower_scanner",
        metavar="FRAME",
        help="the scanner frame to calibrate, any frame of the URDF (default lower_scanner)",
    )
    p.add_argument(
        "--noise", type=pos_length, default=5e-4, help="profiler range noise, 1 sigma along the ray (default 0.5mm)"
    )
    p.add_argument(
        "--tracker-sigma",
        type=pos_length,
        default=5e-5,
        help="the tracker's noise per axis on the artefact's centre (default 0.05mm)",
    )
    p.add_argument(
        "--sphere",
        type=length,
        nargs=3,
        default=None,
        metavar=("X", "Y", "Z"),
        help="the artefact sphere's centre as the tracker measured it (m, tracker frame; default "
        "the default stand at 1.9 0.5 1.75)",
    )
    p.add_argument("--radius", type=pos_length, default=0.1, help="certified sphere radius (default 0.1 m)")


def _station_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--stations", type=int_at_least(2), default=8, help="stations to choose (default 8)")
    p.add_argument("--profiles", type=int_at_least(1), default=7, help="profiles per station (default 7)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def register_scanner(csub: argparse._SubParsersAction, parser_class: type) -> None:
    """Add ``calibrate scanner`` and its actions."""
    fmt = argparse.RawDescriptionHelpFormatter
    p = csub.add_parser(
        "scanner",
        help="profiler hand-eye: the scanner's placement from scans of a tracker-measured sphere",
        description=__doc__,
        epilog=EXAMPLES,
        formatter_class=fmt,
    )
    ssub = p.add_subparsers(dest="scanner_command", metavar="ACTION", parser_class=parser_class)
    ssub.required = True

    pl = ssub.add_parser(
        "stations",
        help="choose the stations (D-optimal) and write their joints",
        description="Stations from which the model sweeps the scanner across the sphere; the chosen ones' joints.",
        epilog=EXAMPLES,
        formatter_class=fmt,
    )
    _common(pl)
    _station_options(pl)
    from bushing_pin.cli.calibrate import SCENE_HELP

    pl.add_argument("--scene", type=Path, default=None, help=SCENE_HELP.replace("configurations", "stations"))
    pl.add_argument("-o", "--output", type=Path, required=True, help="joints CSV to write (one row per profile)")
    pl.add_argument("--json", action="store_true", help="print the selection as JSON (SI)")
    pl.set_defaults(func=run_scanner_stations)

    s = ssub.add_parser(
        "simulate",
        help="the true robot scans the sphere from the chosen stations (profiles + joints)",
        description="Plan on the model, scan with the true robot (--true-urdf, default the model), measure the "
        "sphere's centre with the tracker's noise.",
        epilog=EXAMPLES,
        formatter_class=fmt,
    )
    _common(s)
    _station_options(s)
    s.add_argument("--true-urdf", type=Path, default=None, help="the true robot (default: the model itself)")
    s.add_argument(
        "--mount-error",
        nargs=2,
        action=_MountError,
        default=None,
        metavar=("LENGTH", "ANGLE"),
        help="also turn and shift the true scanner by this much (random directions from --seed), "
        "e.g. 2mm 3mrad (the second value is read as an angle)",
    )
    s.add_argument("--seed", type=seed, default=0, help="seed of the noise and the mount error (default 0)")
    s.add_argument("-o", "--output", type=Path, required=True, help="profiles to write (.csv or .ply)")
    s.add_argument("--joints", type=Path, required=True, help="joints CSV to write (one row per profile)")
    s.add_argument("--artefact", type=Path, default=None, help="write the tracker's measurement of the sphere (.json)")
    s.add_argument("--true-out", type=Path, default=None, help="write the true robot with its scanner error (.urdf)")
    s.set_defaults(func=run_scanner_simulate)

    f = ssub.add_parser(
        "fit",
        help="identify the scanner's placement and write it into the URDF's scanner joint",
        description="Levenberg-Marquardt on the ray ranges with the tracker's measurement as a prior.",
        epilog=EXAMPLES,
        formatter_class=fmt,
    )
    _common(f)
    f.add_argument("profiles", type=Path, help="profiles (.csv or .ply: x,y,z in the scanner frame, profile)")
    add_flange_options(f)
    f.add_argument("--artefact", type=Path, default=None, help="the tracker's measurement (.json, from simulate)")
    f.add_argument("-o", "--output", type=Path, default=None, help="URDF to write with the identified scanner joint")
    f.add_argument("--report", type=Path, default=None, help="JSON report to write (SI)")
    f.add_argument(
        "--origin-prior",
        type=Path,
        default=None,
        metavar="REPORT",
        help="calibrate fit's --report of a campaign that measured the scanner's reflector (with --joints, --urdf "
        "the calibrated URDF): its estimate and covariance of the scanner's origin become a prior",
    )
    f.add_argument("--json", action="store_true", help="print the report as JSON (SI)")
    f.set_defaults(func=run_scanner_fit)


# ---------------------------------------------------------------- helpers
def _model(args):
    from bushing_pin.model import Manipulator

    return Manipulator.from_urdf(args.urdf)


def _prior(args, read_file: bool = False):
    from bushing_pin.calibration.hand_eye import DEFAULT_SPHERE, ArtefactPrior, SphereArtefact, read_artefact

    if read_file and getattr(args, "artefact", None) is not None:
        return read_artefact(args.artefact, args.tracker_sigma)
    centre = DEFAULT_SPHERE.centre if args.sphere is None else np.array(args.sphere)
    return ArtefactPrior.tracker(SphereArtefact(centre, args.radius), args.tracker_sigma)


def _selection(args, model, prior):
    from bushing_pin.calibration.hand_eye import plan_stations

    admissible, where = None, "within the joint limits"
    if getattr(args, "scene", None) is not None:  # every profile of a station collision-free in the hall
        from bushing_pin.scene import load_scene
        from bushing_pin.workflow.admissible import collision_free

        scene = load_scene(args.scene)
        admissible, where = (
            (lambda Q: collision_free(model, scene, Q)),
            f"within the joint limits and collision-free in {args.scene}",
        )
    with LazyBar(args.no_progress, desc="stations", unit="station") as bar:
        return plan_stations(
            model,
            prior,
            args.scanner,
            stations=args.stations,
            profiles=args.profiles,
            noise=args.noise,
            admissible=admissible,
            where=where,
            progress=bar.update,
        )


def run_scanner_stations(args: argparse.Namespace) -> int:
    """Choose the stations and write their joints."""
    from bushing_pin.calibration.files import write_configurations
    from bushing_pin.calibration.hand_eye import selection_text, stations_configurations

    check_outputs([("-o", args.output, (".csv",))])
    model = _model(args)
    prior = _prior(args)
    sel, _ = _selection(args, model, prior)
    Q, _ = stations_configurations(sel.stations)
    write_configurations(
        args.output, model.model, Q, comment=f"{args.stations} hand-eye stations x {args.profiles} profiles"
    )
    commit_outputs()  # written before anything says so
    out = {"artefact": prior.to_dict(), "selection": sel.to_dict(), "output": str(args.output)}
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(selection_text(sel))
    print(f"wrote {args.output} ({len(Q)} profiles)")
    return 0


def run_scanner_simulate(args: argparse.Namespace) -> int:
    """Plan, scan with the true robot, write the profiles, joints and the tracker's measurement."""
    from bushing_pin.calibration.files import write_configurations
    from bushing_pin.calibration.hand_eye import selection_text
    from bushing_pin.calibration.scanner_campaign import simulate_scanner_campaign
    from bushing_pin.io import atomic_write_json, atomic_write_text
    from bushing_pin.model import Manipulator
    from bushing_pin.scan.ply import PointCloud, write_cloud

    check_outputs(
        [
            ("-o", args.output, (".csv", ".ply")),
            ("--joints", args.joints, (".csv",)),
            ("--artefact", args.artefact, (".json",)),
            ("--true-out", args.true_out, (".urdf",)),
        ]
    )
    model = _model(args)
    truth = model if args.true_urdf is None else Manipulator.from_urdf(args.true_urdf)
    c = simulate_scanner_campaign(
        truth,
        _prior(args).artefact,
        args.scanner,
        lambda prior: _selection(args, model, prior),
        tracker_sigma=args.tracker_sigma,
        mount_error=args.mount_error,
        seed=args.seed,
    )
    write_cloud(args.output, PointCloud(c.scan.points(), c.scan.profile))
    comment = f"hand-eye stations, seed {args.seed}: row k = profile k"
    write_configurations(args.joints, model.model, c.Q, comment=comment)
    if args.artefact is not None:
        atomic_write_json(args.artefact, c.artefact_json())
    if args.true_out is not None:
        atomic_write_text(args.true_out, c.true_urdf())
    commit_outputs()  # every file or none, before anything says so
    print(selection_text(c.selection))
    print(
        f"wrote {args.output}: {len(c.scan.ranges)} returns in {c.scan.n_profiles} profiles; {args.joints}"
        + (f"; {args.artefact} (sphere centre {np.round(c.measured.centre, 6).tolist()} m)" if args.artefact else "")
        + (f"; {args.true_out}" if args.true_out else "")
    )
    return 0


def run_scanner_fit(args: argparse.Namespace) -> int:
    """``calibrate scanner fit``: the flange-pose path or the joints/URDF path."""
    if args.flange_poses is not None:
        from bushing_pin.cli._calibrate_flange import run_flange_fit
        from bushing_pin.errors import InvalidParameter

        if args.origin_prior is not None:
            raise InvalidParameter("--origin-prior needs --joints and the calibrated --urdf (its chain at the joints)")
        return run_flange_fit(args)
    from bushing_pin.cli._calibrate_joints import run_joints_fit

    return run_joints_fit(args, _model(args), _prior)
