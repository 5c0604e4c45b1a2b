"""``bushing-pin ik``: joint values for a hook position and boom direction (closed form or numeric)."""

from __future__ import annotations

import argparse
import json

from bushing_pin.cli._args import finite_float, length, nonneg_float, parse_joint_values
from bushing_pin.cli._common import add_urdf_option, load_manipulator
from bushing_pin.errors import InvalidParameter
from bushing_pin.ik import POLICIES
from bushing_pin.ik.command import fixed_joints, solve_request

EXAMPLES = """examples:
  bushing-pin ik --position -0.3 2.2 2.7 --direction -0.12 0.87 0.47
  bushing-pin ik --position -0.3 2.2 2.7 --direction -0.12 0.87 0.47 --fix hook_telescope=0.5 --json
  bushing-pin ik --position -0.3 2.2 2.7 --direction -0.12 0.87 0.47 --near 0 1 0.5 0 0.5 1 0.5
  bushing-pin ik --position -0.3 2.2 2.7 --direction -0.12 0.87 0.47 --numeric
  bushing-pin ik --urdf calibrated.urdf --position -0.3 2.2 2.7 --direction -0.12 0.87 0.47

The target is the origin of hook_tcp (the lower hook's rope mouth) in the model's world frame
(base_link for the nominal URDF, the tracker's measurement_frame for a calibrated one) and the boom
direction (hook_tcp's y axis; any length, it is normalised). The arm has a 2-D self-motion (boom
length and the split between boom_translation and hook_telescope): --fix removes freedoms,
--near picks the solution nearest to a configuration, otherwise the middle of the feasible
interval is used. Exit status 2 with one line on stderr if the target is out of reach.
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``ik`` subcommand."""
    p = sub.add_parser(
        "ik",
        help="inverse kinematics: joints for a hook position and boom direction",
        description=__doc__,
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--position",
        nargs=3,
        type=length,
        required=True,
        metavar=("X", "Y", "Z"),
        help="hook_tcp origin in base_link (m); units accepted: 879mm",
    )
    p.add_argument(
        "--direction",
        nargs=3,
        type=finite_float,
        required=True,
        metavar=("BX", "BY", "BZ"),
        help="boom direction in base_link (unitless; normalised)",
    )
    p.add_argument(
        "--fix",
        action="append",
        default=[],
        metavar="JOINT=VALUE",
        help="hold a joint at a value (m for prismatic, rad for revolute joints; units accepted: "
        "hook_telescope=500mm, turntable=10deg); repeatable",
    )
    p.add_argument(
        "--near",
        nargs=7,
        default=None,
        metavar="Q",
        help="configuration q1..q7 to stay near (m, rad; units accepted); selects the 'nearest' policy",
    )
    p.add_argument(
        "--weights",
        nargs=7,
        type=nonneg_float,
        default=None,
        metavar="W",
        help="weights of the distance to --near, one per joint (1/m^2, 1/rad^2; default 1)",
    )
    p.add_argument(
        "--policy", choices=POLICIES, default=None, help="redundancy policy (default: nearest with --near, else middle)"
    )
    p.add_argument(
        "--numeric",
        action="store_true",
        help="use the numeric IK (damped least squares on the Pinocchio model) instead",
    )
    p.add_argument("--json", action="store_true", help="print JSON (SI units: m, rad) instead of a table")
    add_urdf_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Solve and print."""
    if args.numeric and (args.weights is not None or args.policy is not None):
        raise InvalidParameter(
            "--weights and --policy choose among the closed-form solutions; the numeric IK "
            "(--numeric) takes --near as its start and posture instead"
        )
    arm = load_manipulator(args)
    fix = fixed_joints(arm, args.fix)
    if args.near is not None:
        args.near = parse_joint_values(arm, args.near, "--near")
    answer = solve_request(
        arm,
        args.position,
        args.direction,
        fix=fix,
        near=args.near,
        weights=args.weights,
        policy=args.policy,
        numeric=args.numeric,
    )
    if args.json:
        print(json.dumps({**answer.out, "target": answer.target}, indent=2))
        return 0
    print("\n".join(answer.lines))
    return 0
