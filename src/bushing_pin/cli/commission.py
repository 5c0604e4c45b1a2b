"""``bushing-pin commission``: commission from measured files; calibrated model, plan, trajectory, GO / NO-GO.

Reads only files (no simulated world): the tracker campaign (the reading options of `calibrate fit`),
optionally the scanner's hand-eye (the files of `calibrate scanner fit`), the bushing as profiles in the
scanner's frame with their joints (one row per profile) or as a cloud in the scene's frame, the nominal URDF
and the scene (read in the tracker's frame: the hall and the hoisting holes measured with the same tracker).
Writes -o DIR as one transaction (complete or absent): calibrated.urdf (hand-eye included), record.json,
trajectory.csv, trajectory.mcap (ROS 2 trajectory_msgs/JointTrajectory), report.html (the page to sign off:
decision, p_hit per hook, budget, calibration residuals, hand-eye and fit quality, margins per state, the
3-D animation, the inputs' SHA-256; self-contained, opens offline), budget.png, scan_fit.png,
calibration_residuals.png.
Exit status 0 on GO, 1 on NO-GO, 2 on a user error (one line on stderr, nothing written).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bushing_pin.cli._args import input_file, quantity, renamed

EXAMPLES = """examples:
  bushing-pin commission --campaign campaign.csv --frame hook_tcp --frame upper_hook --frame lower_scanner \\
      --artefact-profiles sphere_profiles.csv --artefact-joints sphere_joints.csv --artefact sphere.json \\
      --bushing-profiles bushing_profiles.csv --bushing-joints bushing_joints.csv -o commissioning/
  bushing-pin commission --campaign tracker.csv --joints controller.csv --join time --units mm --cv 5 \\
      --bushing-cloud bushing.ply --scene hall.yaml --json -o out/
  bushing-pin budget --record commissioning/ --clearance 1mm     # the same budget with another clearance
  bushing-pin commission --campaign robot.csv --angles deg --joint-map J1=longitudinal_slide,J4=turntable \
      --coupled luffing=luffing+turntable --quaternion wxyz ... -o out/   # a controller's export

record.json (SI): inputs (path, SHA-256), version, options, estimates (calibration, hand_eye, cylinder_fit:
each with its covariance and quality verdict), hook_up_q, keyframes, budget (terms per hook), p_hit,
decision, reduce_first, warnings. trajectory.csv: time_s, then one column per joint (m, rad), sampled at
--rate plus every keyframe (the hook-up included). A scanner with neither a hand-eye nor a reflector carries
its mounting tolerance (5 mm, 5 mrad per axis) in the budget.
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``commission`` subcommand."""
    from bushing_pin.cli._calibrate_fit import add_session_frames_option
    from bushing_pin.cli._calibrate_landing import add_marker_options
    from bushing_pin.cli._reading import add_reading_options
    from bushing_pin.cli.calibrate import folds, pos_angle, pos_length, pos_time

    p = sub.add_parser(
        "commission",
        help="commission from measured files: calibrated model, plan, trajectory, budget, GO / NO-GO",
        description=__doc__,
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    g = p.add_argument_group("campaign (the options of `calibrate fit`)")
    g.add_argument("--campaign", type=input_file, required=True, help="the tracker campaign CSV (m, or --units)")
    add_marker_options(g)
    g.add_argument("--joints", type=input_file, default=None, help="the controller's joint log to join (CSV)")
    g.add_argument("--join", choices=("pose", "time"), default=None, help="join key (default: pose if both have it)")
    g.add_argument("--join-tolerance", type=pos_time, default=0.05, help="largest time difference, s (default 0.05)")
    add_reading_options(g)  # --units, --fixed-joints, --angles, --joint-map, --coupled, --quaternion
    g.add_argument("--cv", type=folds, default=None, metavar="K", help="choose the model by K-fold cross-validation")
    add_session_frames_option(g)  # the campaign's session column: --session-frames base|base+markers
    g.add_argument("--sigma", type=pos_length, default=5e-5, help="tracker noise per axis, m (default 0.05mm)")
    g.add_argument("--sigma-rot", type=pos_angle, default=1e-4, help="tracker orientation noise, rad (default 0.1mrad)")
    h = p.add_argument_group("hand-eye (the files of `calibrate scanner fit`; all three or none)")
    h.add_argument("--artefact-profiles", type=input_file, default=None, help="the sphere's profiles (scanner frame)")
    h.add_argument("--artefact-joints", type=input_file, default=None, help="their joints, one row per profile")
    h.add_argument("--artefact", type=input_file, default=None, help="the tracker's measurement of the sphere (.json)")
    b = p.add_argument_group("the bushing (profiles with joints, or a cloud)")
    b.add_argument(
        "--bushing-profiles", type=input_file, default=None, help="profiles, x,y,z,profile (m, scanner frame)"
    )
    b.add_argument("--bushing-joints", type=input_file, default=None, help="joints, one row per profile (m, rad)")
    b.add_argument("--bushing-cloud", type=input_file, default=None, help="a cloud in the scene's frame (m)")
    b.add_argument(
        "--scanner", choices=("lower_scanner", "upper_scanner"), default="lower_scanner", help="the scanner frame"
    )
    b.add_argument(
        "--profiler-noise",
        type=quantity("length", 0.0, 0.05, open_low=True),
        default=5e-4,
        help="profiler range noise, 1 sigma along the ray, m (default 0.5mm)",
    )
    m = p.add_argument_group("model, scene, plan and decision")
    m.add_argument("--urdf", type=input_file, default=None, help="the nominal URDF (default: the packaged one)")
    m.add_argument("--scene", type=Path, default=None, help="scene YAML, read in the tracker's frame")
    m.add_argument(
        "--fea-uncertainty",
        type=quantity("number", 0.0, 0.49),
        default=0.01,
        help="relative 1-sigma error of each of the FEA's figures (default 0.01)",
    )
    m.add_argument(
        "--clearance",
        type=quantity("length", 0.0, 0.1, open_low=True),
        default=None,
        help="the hoisting hole's clearance, m (default the scene's bushing.hole_clearance)",
    )
    m.add_argument(
        "--confidence",
        type=quantity("number", 0.0, 0.999999, open_low=True),
        default=0.997,
        help="required probability that both hooks meet their holes (default 0.997)",
    )
    m.add_argument("--margin", type=quantity("length", 0.0, 0.5), default=0.005, help="required clearance, m")
    m.add_argument("--legs", choices=("deployed", "retracted"), default="deployed", help="balance legs for the statics")
    m.add_argument(
        "--rate", type=quantity("number", 0.0, 1000.0, open_low=True), default=10.0, help="trajectory sample rate, Hz"
    )
    p.add_argument("-o", "--output", dest="out", type=Path, required=True, help="output folder (complete or absent)")
    renamed(p, "-o/--output", "--out")
    p.add_argument("--json", action="store_true", help="print the record as JSON (SI)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Commission, write the folder, print; 0 GO, 1 NO-GO."""
    from bushing_pin.cli._reading import campaign_options
    from bushing_pin.commission import CommissionInputs, commission
    from bushing_pin.commission.record import OUTPUT_FILES
    from bushing_pin.io import write_into

    staging = args.outputs.folder(args.out, "-o", marker=OUTPUT_FILES[0])
    options = campaign_options(args, ("hook_tcp",), session_frames=args.session_frames)
    done = commission(
        CommissionInputs(
            campaign=args.campaign,
            campaign_options=options,
            urdf=args.urdf,
            scene=args.scene,
            artefact_profiles=args.artefact_profiles,
            artefact_joints=args.artefact_joints,
            artefact=args.artefact,
            bushing_profiles=args.bushing_profiles,
            bushing_joints=args.bushing_joints,
            bushing_cloud=args.bushing_cloud,
            scanner=args.scanner,
            profiler_sigma=args.profiler_noise,
            fea_uncertainty=args.fea_uncertainty,
            clearance=args.clearance,
            confidence=args.confidence,
            margin=args.margin,
            legs=args.legs,
            rate=args.rate,
            record_folder=args.out,  # the record names its inputs relative to where it will live
        )
    )
    write_into(staging, done.files)
    args.outputs.commit()  # the folder appears complete, or not at all, before it is named
    if args.json:
        print(json.dumps(done.record, indent=2))
    else:
        print(done.budget.table())
        for w in done.record["warnings"]:
            print(f"warning: {w}")
        print(done.budget.line())
        first = done.record["reduce_first"]
        print(f"reduce first: {first['label']} - {first['action']}")
        print(f"wrote {args.out}/ ({', '.join(done.files)})")
    return done.exit_status


def run_budget_record(args: argparse.Namespace) -> int:
    """``budget --record DIR``: the commissioning's budget again (``--clearance``, ``--confidence``); 1 on NO-GO."""
    from bushing_pin.commission.budget import budget_record
    from bushing_pin.commission.run import budget_from_record
    from bushing_pin.io import atomic_write_bytes, atomic_write_json, jsonable

    budget = budget_from_record(args.record, args.clearance, args.confidence)
    report = jsonable({"record": str(args.record), **budget_record(budget)})
    if args.png is not None:
        atomic_write_bytes(args.png, budget.png())
    if args.report is not None:
        atomic_write_json(args.report, report)
    args.outputs.commit()
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(budget.table())
        print(budget.line())
    return 0 if budget.decision == "GO" else 1
