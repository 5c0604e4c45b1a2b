"""``bushing-pin urdf``: regenerate the URDF from the xacro template."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bushing_pin.cli._args import check_outputs, commit_outputs
from bushing_pin.description import URDF_NAME, default_output_path, is_stale, write_urdf
from bushing_pin.dimensions import ManipulatorSpec

EXAMPLES = """examples:
  bushing-pin urdf                      # write ./bushing_manipulator.urdf (urdf/ in a checkout)
  bushing-pin urdf --check              # exit 1 if the committed URDF is stale
  bushing-pin urdf -o arm.urdf --set h5=1.65 --set boom_translation.upper=2.4

names for --set: h1 h5 d5 d6 a7 d7 (m) and JOINT.lower|upper|velocity|effort
(m or rad, m/s or rad/s, N or N m) for the joints longitudinal_slide,
horizontal_slide, vertical_lift, turntable, luffing, boom_translation,
hook_telescope; supports leg_track leg_base pad_size pad_thickness wheel_track
wheel_base wheel_radius wheel_width tyre_contact_length (m); hydraulics
JOINT.bore|rod (m) and JOINT.count (every joint but the turntable),
pressure_rating (Pa), luffing_base_y luffing_base_z luffing_rod_end_y
luffing_rod_end_z (m).
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``urdf`` subcommand."""
    p = sub.add_parser(
        "urdf",
        help="regenerate the URDF from xacro/ (atomic write)",
        description=__doc__,
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "-o",
        "--output",
        type=Path,
        default=None,
        help=f"output file (default: urdf/{URDF_NAME} in a bushing-pin source checkout, else ./{URDF_NAME}; "
        "never the installed package's copy)",
    )
    p.add_argument(
        "--set",
        dest="assignments",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a dimension, support or cylinder (m), a joint limit (SI) or pressure_rating (Pa); repeatable",
    )
    p.add_argument(
        "--check", action="store_true", help="write nothing; exit 1 if the output file differs from a fresh rendering"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Render (or check) the URDF; returns the exit status."""
    spec = ManipulatorSpec().with_overrides(args.assignments)
    target = args.output or default_output_path()
    if args.check:
        again = (
            "bushing-pin urdf"
            + ("" if args.output is None else f" -o {target}")
            + "".join(f" --set {a}" for a in args.assignments)
        )
        if not Path(target).is_file():
            print(f"{target} does not exist: run `{again}` to write it", file=sys.stderr)
            return 1
        if is_stale(target, spec):
            print(f"{target} is stale: run `{again}` to regenerate it", file=sys.stderr)
            return 1
        print(f"{target} is up to date")
        return 0
    check_outputs([("-o", target, ())])
    path = write_urdf(target, spec)
    commit_outputs()
    print(f"wrote {path}")
    return 0
