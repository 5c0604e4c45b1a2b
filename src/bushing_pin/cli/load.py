"""``bushing-pin load``: hook wrenches and deflection for a payload split between the two hooks.

The stiffness is matched to the paper's FEA figures, or to an FEA's figures given with ``--fea``; a match
to given figures checks itself first (:mod:`bushing_pin.load.fea_checks`): figures no stiffness model
reproduces, that need a stiffness beyond the physical range, or that several stiffnesses reproduce are
refused with one line naming the check and its figure (exit status 3); ``--accept-suspect`` turns the
refusal into a loud warning and puts the verdict in the JSON. Plainly invalid figures (an x component
larger than its total, one load split only) are exit status 2.
"""

from __future__ import annotations

import argparse
import json

from bushing_pin.cli._args import add_payload_options, parse_joint_values
from bushing_pin.cli._common import add_model_options, load_belief
from bushing_pin.errors import InvalidParameter
from bushing_pin.load.loadcase import LoadCase
from bushing_pin.load.prediction import predict_load
from bushing_pin.load.report_text import load_report, load_text
from bushing_pin.units import parse_quantity

EXAMPLES = """examples:
  bushing-pin load --ratio 2:1
  bushing-pin load --ratio 1:1 --mass 1200 --json
  bushing-pin load --ratio 3:2 --q 0.04 1.41 0 -0.1185 0.4858 1.73 0.5 --breakdown
  bushing-pin load --sensitivity            # what 1 % on each FEA number does to every prediction
  bushing-pin load --ratio 2:1 --fea 1:1=1.3688mm,0.059237mm --fea 2:1=1.5654mm,0.053988mm   # another FEA

At the paper's FEA configuration and loads, hook_tcp's deflection is fitted (4 stiffness multipliers for the
FEA's 4 numbers: it equals the paper's by construction); everything else is predicted.
"""


def fea_figure(text: str) -> tuple[str, float, float]:
    """Type of ``--fea``: ``RATIO=TOTAL,X`` (lengths, units accepted) -> ``(ratio, total, x)`` (m)."""
    ratio, sep, values = text.partition("=")
    parts = values.split(",")
    if not sep or len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected RATIO=TOTAL,X (e.g. 2:1=1.5654mm,0.053988mm), got {text!r}")
    try:
        key = LoadCase.from_ratio(ratio.strip()).ratio_text
        total, x = (parse_quantity(v.strip(), "length") for v in parts)
    except InvalidParameter as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return key, total, x


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``load`` subcommand."""
    p = sub.add_parser(
        "load",
        help="hook wrenches and elastic deflection under the bushing (paper Sec. 3.4)",
        description=__doc__ + " Default configuration: the paper's FEA case (maximum arm length, "
        "boom parallel to the bushing axis).",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--ratio",
        default="1:1",
        help="load split LOWER:UPPER between hook_tcp and upper_hook (e.g. 1:1, 2:1, 0.6:0.4; default 1:1)",
    )
    add_payload_options(
        p,
        mass_default=None,
        mass_help="payload mass in kg (default: the scene's bushing mass, 1700 kg; the paper's FEA figures "
        "are compared only for the paper's 1700 kg)",
    )
    p.add_argument(
        "--q",
        nargs=7,
        metavar="Q",
        default=None,
        help="configuration q1..q7 (m, rad, units accepted; within the joint limits) instead of the FEA configuration",
    )
    p.add_argument("--breakdown", action="store_true", help="list the deflection caused by each joint and segment")
    p.add_argument(
        "--sensitivity",
        action="store_true",
        help="conditioning of the FEA match and the change of every prediction for +1 %% on each FEA number "
        "(a few seconds; JSON key fea_sensitivity)",
    )
    p.add_argument(
        "--fea",
        type=fea_figure,
        action="append",
        default=None,
        metavar="RATIO=TOTAL,X",
        help="an FEA's maximum and x deformation of hook_tcp for one load split at the design load (25500 N) in the "
        "FEA configuration, e.g. 2:1=1.5654mm,0.053988mm; repeat for at least two splits (default: the paper's)",
    )
    p.add_argument(
        "--accept-suspect",
        action="store_true",
        help="use a match to --fea figures that fails a self-check (a loud warning; the verdict is in the JSON) "
        "instead of exit 3",
    )
    p.add_argument("--json", action="store_true", help="print JSON (SI units) instead of tables")
    add_model_options(p, simulates=False)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the load case, the stiffness matched to the FEA and the deflection of both hooks."""
    scene, arm = load_belief(args)
    mass = scene.bushing.mass if args.mass is None else args.mass
    load = LoadCase.from_ratio(args.ratio, mass, g=args.g, safety_factor=args.safety_factor)
    prediction = predict_load(
        arm,
        scene.bushing,
        load,
        fea=args.fea or (),
        accept_suspect=args.accept_suspect,
        q=None if args.q is None else parse_joint_values(arm, args.q, "--q"),
        breakdown=args.breakdown,
        sensitivity=args.sensitivity,
    )
    if args.json:
        print(json.dumps(load_report(arm, prediction), indent=2))
        return 0
    for line in load_text(arm, prediction):
        print(line)
    return 0
