"""``bushing-pin simulate``: scan, fit, plan and collision-check the five states; optional static HTML."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bushing_pin.cli._args import check_outputs, commit_outputs, quantity, seed
from bushing_pin.cli._common import add_model_options, load_belief, load_world_of
from bushing_pin.io import atomic_write_text
from bushing_pin.workflow import WorkflowSettings
from bushing_pin.workflow.replacement import run_replacement
from bushing_pin.workflow.replacement_text import replacement_table

EXAMPLES = """examples:
  bushing-pin simulate                             # plan + collision check, table per state
  bushing-pin simulate --html workflow.html        # also write the animated, self-contained page
  bushing-pin simulate --json --hook-speed 0.01 --margin 0.01
  bushing-pin simulate --margin 0.06 --allow-collision --html refused.html   # a plan that breaks the margin
  # the calibrated model on the true robot: a campaign with a reflector on both hooks and on the scanner,
  # the scene in the tracker's frame (README, "World and belief")
  bushing-pin calibrate simulate --measurement pose --frame hook_tcp --frame upper_hook --frame lower_scanner \\
      --poses 50 --seed 1 -o campaign.csv --true-urdf true.urdf
  bushing-pin calibrate fit campaign.csv --frame hook_tcp --frame upper_hook --frame lower_scanner -o calibrated.urdf
  printf 'reference:\\n  frame: measurement_frame\\n' > tracker.yaml
  bushing-pin simulate --urdf calibrated.urdf --true-urdf true.urdf --scene tracker.yaml --json

A colliding plan (any two bodies closer than --margin) is refused: one line on
stderr naming the bodies, the state, the segment and the time, exit status 2.
So is a plan that breaks the rated-load rule (the bushing above 85 % of the
tipping load at a 1 % floor tilt) or needs more than a joint's effort limit
(naming the state, segment, time and the edge or joint; the bushing's mass is the
scene's, e.g. --scene heavy.yaml with "bushing: {mass: 6000}").
With --allow-collision it is reported, still written, and the exit status is 1.
--scene takes a YAML file holding only the keys it changes, e.g. "wall: {y: 4.5}"
(`bushing-pin info --scene` prints the packaged scene with every key).
The world (--true-urdf, default the model itself, and the scene) executes the commands and
is judged; the software acts on the model (--urdf) and its estimates only. The JSON's
landing_error_m gives each true hook's distance from its true hole at hook-up (m).
The scan goes through files as a real one does: the model plans the sweep's joints, the true robot
executes them and the profiler writes its profiles (scanner frame), the software reads both.
A campaign without a reflector on the scanner (lower_scanner) leaves the scanner's mount as
built: on the README's first calibration example (hook_tcp only, seed 1) the true hooks land
millimetres off (8.8 mm and 1.7 mm), and simulate cannot tell (it has no calibration record);
`bushing-pin commission` on that campaign says NO-GO and names the scanner first in reduce_first.
"""


#: Sanity ranges: the loaded hook moves at millimetres to centimetres per second; a plan slower than
#: 1 mm/s would be hours long. A page needs no frame finer than 0.05 s of plan time.
HOOK_SPEED_RANGE = (0.001, 0.5)
MAX_MARGIN = 0.5
MAX_NOISE = 0.05
MIN_FRAME_DT = 0.05


def add_plan_options(p: argparse.ArgumentParser) -> None:
    """Options shared by ``simulate`` and ``view``."""
    add_model_options(p, simulates=True)
    p.add_argument(
        "--hook-speed",
        type=quantity("speed", *HOOK_SPEED_RANGE),
        default=WorkflowSettings.hook_speed,
        help="hook speed limit under load (extraction, insertion, set-down), m/s; units accepted (20mm/s); "
        f"in [{HOOK_SPEED_RANGE[0] * 1e3:g} mm/s, {HOOK_SPEED_RANGE[1]:g} m/s] (default %(default)s)",
    )
    p.add_argument(
        "--margin",
        type=quantity("length", 0.0, MAX_MARGIN),
        default=0.005,
        help=f"required clearance between any two bodies, m; units accepted (5mm); at most {MAX_MARGIN:g} m "
        "(default %(default)s)",
    )
    p.add_argument(
        "--noise",
        type=quantity("length", 0.0, MAX_NOISE),
        default=0.0005,
        help=f"profiler range noise (1 sigma), m; units accepted (0.5mm); at most {MAX_NOISE * 1e3:g} mm "
        "(default %(default)s)",
    )
    p.add_argument("--seed", type=seed, default=0, help="seed of the scan noise, integer >= 0 (default %(default)s)")
    p.add_argument(
        "--frame-dt",
        type=quantity("time", MIN_FRAME_DT, 600.0),
        default=1.0,
        help=f"plan time per animation frame, s; units accepted (500ms); at least {MIN_FRAME_DT:g} s, and few enough "
        "for the page's frame limit (refused with the smallest allowed value; 30 frames/s; default %(default)s)",
    )
    p.add_argument(
        "--allow-collision",
        "--allow-collisions",
        dest="allow_collision",
        action="store_true",
        help="do not refuse a colliding, unstable or overloaded plan: report it and still show/write it",
    )
    p.add_argument(
        "--legs",
        choices=("deployed", "retracted"),
        default="deployed",
        help="balance legs deployed (on the pads, default) or retracted (on the wheels) for the statics",
    )


def plan_from_args(args: argparse.Namespace, progress=None) -> tuple:
    """``(arm, scene, run)`` from the parsed options.

    Raises:
        CollisionError: the plan collides and ``--allow-collision`` was not given.
        MalformedFile: a bad scene file.
    """
    scene, arm = load_belief(args)
    world = load_world_of(args, scene, arm)
    settings = WorkflowSettings(hook_speed=args.hook_speed)
    run = run_replacement(
        arm,
        scene,
        world=world,
        noise=args.noise,
        seed=args.seed,
        settings=settings,
        margin=args.margin,
        refuse=not args.allow_collision,
        progress=progress,
        supports=args.legs,
    )
    return arm, scene, run


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` subcommand."""
    p = sub.add_parser(
        "simulate",
        help="plan and collision-check the replacement workflow; --html writes a page",
        description=__doc__,
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_plan_options(p)
    p.add_argument(
        "--html", type=Path, default=None, help="write the animated static page to this file (its folder must exist)"
    )
    p.add_argument("--json", action="store_true", help="print the plan summary as JSON (SI units)")
    p.add_argument(
        "--budget",
        action="store_true",
        help="also the uncertainty budget and the GO / NO-GO of a commissioning simulated from --seed and the "
        "scene (position campaign, hand-eye, scan: as `bushing-pin budget --seed`); JSON keys budget, p_hit, decision",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Plan, check, print, optionally write the page."""
    check_outputs([("--html", args.html, (".html", ".htm"))])  # before any work: a bad path writes nothing
    arm, scene, result = plan_from_args(args)
    budget = None
    if args.budget:
        from bushing_pin.budget import CommissioningSettings, simulate_budget

        settings = CommissioningSettings(profiler_sigma=max(args.noise, 1e-6))
        budget = simulate_budget(arm, settings, scene, seed=args.seed)[0]
    if args.html is not None:
        from bushing_pin.viz import static_page

        atomic_write_text(args.html, static_page(arm, scene, result, frame_dt=args.frame_dt))
        commit_outputs()
    if args.json:
        out = result.to_dict()
        if budget is not None:
            from bushing_pin.io import jsonable

            out.update(jsonable(budget.to_dict()))
        print(json.dumps(out, indent=2))
    else:
        print(replacement_table(result))
        if budget is not None:
            print(budget.line())
        if args.html is not None:
            print(f"wrote {args.html}")
    if result.refused:
        print(f"bushing-pin simulate: the plan is refused: {result.refused}", file=sys.stderr)
        return 1
    return 0
