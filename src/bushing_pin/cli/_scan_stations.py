"""``bushing-pin scan stations``: the bushing scan as joint values, for the real machine (not a command module).

The model (``--urdf``, nominal or calibrated) coarse-positions the arm over the scene's bushing
(``--scene``: where the bushing was measured, in its reference frame) exactly as ``scan`` and
``simulate`` do, then ``boom_translation`` advances by ``--spacing`` per profile. The joints file has
one row per profile, a column per joint (m, rad), in the format of ``calibrate scanner stations``:
row 0 is the coarse position (the first profile), row k is profile k. A real scan taken at these rows
gives the profiles file that goes with it (``x,y,z,profile`` in the scanner frame, profile k at row k).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bushing_pin.cli._args import check_outputs, commit_outputs
from bushing_pin.cli._common import add_model_options, load_belief
from bushing_pin.errors import InvalidParameter

EXAMPLES = """examples:
  bushing-pin scan stations -o bushing_joints.csv                      # the paper's sweep, nominal model
  bushing-pin scan stations --profiles 20 --spacing 30mm -o bushing_joints.csv --json
  bushing-pin calibrate simulate --frame hook_tcp --frame upper_hook --frame lower_scanner --poses 50 \\
      --seed 1 -o campaign.csv --true-urdf true.urdf
  bushing-pin calibrate fit campaign.csv --frame hook_tcp --frame upper_hook --frame lower_scanner \\
      -o calibrated.urdf
  bushing-pin scan stations --urdf calibrated.urdf -o bushing_joints.csv   # planned on the calibrated model

--scene takes the scene YAML of `scan` and `simulate` (the bushing's place in its reference frame);
lengths accept units (30mm), angles too (0.5deg).
"""


def register_stations(scan: argparse.ArgumentParser) -> None:
    """Add ``scan stations`` under the ``scan`` parser (whose own run stays ``bushing-pin scan [options]``)."""
    from bushing_pin.cli.scan import add_sweep_options

    sub = scan.add_subparsers(dest="scan_action", metavar="ACTION", parser_class=type(scan))
    p = sub.add_parser(
        "stations",
        help="the bushing sweep as joint values (one row per profile) for a real scan",
        description=(__doc__ or "").replace(" (not a command module)", ""),
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_sweep_options(p)
    add_model_options(p, simulates=False)
    p.add_argument("-o", "--output", type=Path, required=True, help="joints CSV to write (one row per profile; m, rad)")
    p.add_argument("--json", action="store_true", help="print the sweep as JSON (SI) instead of a summary")
    own = {a.dest for a in p._actions}
    # an option of `scan` itself given before `stations` (bushing-pin scan --noise 1mm stations ...) does nothing
    # here: it is refused (its flag and default are kept to tell it was given)
    foreign = {a.dest: (a.option_strings[0], a.default) for a in scan._actions if a.option_strings}
    p.set_defaults(func=run_stations, scan_only={k: v for k, v in foreign.items() if k not in own})


def _refuse_scan_options(args: argparse.Namespace) -> None:
    """A ``scan`` option given before ``stations`` would be silently ignored: refuse it, naming it."""
    for dest, (flag, default) in args.scan_only.items():
        if getattr(args, dest, default) != default:
            raise InvalidParameter(
                f"{flag} is an option of `bushing-pin scan`, not of `scan stations` (give the sweep's options "
                "after `stations`)"
            )


def run_stations(args: argparse.Namespace) -> int:
    """Plan the sweep on the model and write its joints; returns the exit status."""
    from bushing_pin.calibration.files import write_configurations
    from bushing_pin.cli.scan import sweep_settings_of
    from bushing_pin.scan.sweep_joints import sweep_joints

    _refuse_scan_options(args)
    check_outputs([("-o", args.output, (".csv",))])
    scene, arm = load_belief(args)
    sweep = sweep_joints(arm, scene, sweep_settings_of(args))
    write_configurations(args.output, arm.model, sweep.Q, comment=sweep.comment)
    commit_outputs()  # written before anything says so
    if args.json:
        print(json.dumps(sweep.to_dict(str(args.output)), indent=2))
        return 0
    print("\n".join(sweep.lines()))
    print(f"wrote {args.output} ({len(sweep.Q)} profiles)")
    return 0
