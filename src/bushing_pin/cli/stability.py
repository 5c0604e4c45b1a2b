"""``bushing-pin stability``: centre of mass, tip-over margins, tipping load, support reactions, efforts, cylinders."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bushing_pin.cli._args import MASS_MAX, check_outputs, parse_joint_values, pos_float, quantity
from bushing_pin.cli._common import add_model_options, load_belief
from bushing_pin.errors import InvalidParameter
from bushing_pin.io import atomic_write_bytes
from bushing_pin.load.loadcase import PAPER_G
from bushing_pin.statics.report_text import stability_text
from bushing_pin.units import parse_grade

EXAMPLES = """examples:
  bushing-pin stability                                   # the bushing at maximum reach (the paper's FEA pose)
  bushing-pin stability 0.07 1.42 0.01 -0.1185 0.4858 1.7 0.5 --ratio 2:1 --json
  bushing-pin stability --mass 5000 --tilt 0.5deg --png top.png
  bushing-pin stability --legs retracted                  # on the wheels
  bushing-pin stability --workflow --png top.png          # + per state along the planned replacement

The bushing's mass and hook shares come from the scene (--scene); --mass and
--ratio override them. Exit status 1 when the rated-load rule (payload <= 85 %
of the tipping load at the worst tilt) or an effort limit fails.
"""


def tilt_grade(text: str) -> float:
    """A floor tilt as a grade (``1%``, ``0.01``) or an angle (``0.5deg``); returns the grade (-)."""
    try:
        return parse_grade(text)
    except InvalidParameter as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``stability`` subcommand."""
    p = sub.add_parser(
        "stability",
        help="statics: centre of mass, tip-over margins, tipping load, pad reactions, joint and cylinder loads",
        description=__doc__ + " Default configuration: the paper's FEA case (maximum arm length, boom parallel "
        "to the bushing axis) with the scene's bushing on the hooks.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "q",
        nargs="*",
        metavar="Q",
        help="configuration q1..q7 (m, rad; units accepted: 500mm, 30deg; within the limits)",
    )
    p.add_argument("--ratio", default=None, help="hook split LOWER:UPPER (default: from the bushing's centre of mass)")
    p.add_argument(
        "--mass",
        type=quantity("mass", 0.0, MASS_MAX),
        default=None,
        help=f"payload mass in kg, units accepted (1.7t; at most {MASS_MAX:g} kg; default: the scene's bushing)",
    )
    p.add_argument("--tilt", type=tilt_grade, default=0.01, help="floor tilt to allow for: 1%% (default), 0.5deg")
    p.add_argument(
        "--legs", choices=("deployed", "retracted"), default="deployed", help="support state (default deployed)"
    )
    p.add_argument("--g", type=pos_float, default=PAPER_G, help=f"gravity in m/s^2 (default {PAPER_G}, the paper's)")
    p.add_argument(
        "--safety-factor", type=pos_float, default=1.5, help="on the payload for efforts and cylinders (-, default 1.5)"
    )
    p.add_argument(
        "--floor-rating",
        type=quantity("pressure", 0.0, open_low=True),
        default=None,
        help="allowed ground pressure in Pa, units accepted (500kPa; default: the scene's)",
    )
    p.add_argument("--json", action="store_true", help="print JSON (SI units) instead of tables")
    p.add_argument("--png", type=Path, default=None, help="write a top view (supports, centre of mass) to this PNG")
    p.add_argument(
        "--workflow",
        action="store_true",
        help="also plan the replacement (no collision check) and give the statics per state; the PNG shows "
        "the centre-of-mass track",
    )
    add_model_options(p, simulates=False)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the statics at one configuration; exit 1 when a check fails."""
    check_outputs([("--png", args.png, (".png",))])
    from bushing_pin.load.fit import fea_configuration
    from bushing_pin.statics import Payload, Statics

    scene, arm = load_belief(args)
    if args.q and len(args.q) != arm.nq:
        raise InvalidParameter(f"give all {arm.nq} joint values q1..q{arm.nq} (m, rad), got {len(args.q)}")
    q = fea_configuration(arm) if not args.q else parse_joint_values(arm, args.q, "Q")
    q = arm.check_configuration(q, within_limits=True)
    payload = Payload.from_bushing(scene.bushing, args.ratio, args.mass)
    statics = Statics(arm, g=args.g)
    snap = statics.snapshot(
        q,
        payload,
        state=args.legs,
        tilt=args.tilt,
        floor_rating=args.floor_rating or scene.floor.rating,
        safety_factor=args.safety_factor,
    )
    report = snap.to_dict()
    along = None
    if args.workflow:
        from bushing_pin.statics import statics_along
        from bushing_pin.workflow.replacement import run_replacement

        plan = run_replacement(arm, scene, check=False).plan
        along = statics_along(statics, plan.segments, payload, state=args.legs, tilt=args.tilt)
        report["workflow"] = along.to_dict()
    if args.png is not None:
        from bushing_pin.statics.plots import snapshot_top_view_png

        track = None if along is None else along.com_track()
        png = snapshot_top_view_png(arm, statics, snap, payload, args.legs, track)
        atomic_write_bytes(args.png, png)
        report["png"] = str(args.png)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print("\n".join(stability_text(report, arm)))
        if along is not None:
            print("\n".join(along.table()))
            print("workflow: " + ("ok" if along.passes else f"REFUSED: {along.refusal}"))
    return 0 if snap.passes and (along is None or along.passes) else 1
