"""``bushing-pin calibrate``: geometric calibration (simulate a campaign, fit, choose poses, landing, scanner).

Measurement CSV: one column per URDF joint it has (m, rad), then per measured
marker x,y,z (m) for position or x,y,z,qx,qy,qz,qw / x,y,z,roll,pitch,yaw for
pose (several markers: x1,y1,z1,x2,... in --frame/--marker order, or
NAME.x,NAME.y,..., or a long file with a marker column), or i,j,distance (row
indices, m) for distance campaigns; '#' lines are comments.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from bushing_pin.calibration.files import ROOT_LINK
from bushing_pin.calibration.files import UNITS as CAMPAIGN_UNITS
from bushing_pin.calibration.identification import (
    INDICES,
    LOSSES,
    MAX_OUTLIER_FRACTION,
    MEASUREMENTS,
)
from bushing_pin.cli._args import (
    int_at_least,
    length,
    pos_float,
    quantity,
    renamed,
    seed,
)
from bushing_pin.cli._calibrate_fit import add_predict_at_option, add_session_frames_option, run_fit
from bushing_pin.cli._calibrate_landing import (
    add_marker_options,
    run_landing,
)
from bushing_pin.cli._calibrate_simulate import run_poses, run_simulate
from bushing_pin.cli._common import add_urdf_option
from bushing_pin.cli._reading import EXPORT_EXAMPLES, add_held_out_options, add_reading_options

#: Documented maxima: they keep memory and time bounded (a 100,000-pose campaign is a 15 MB CSV).
MAX_POSES = 100_000
MAX_CANDIDATES = 20_000
poses = int_at_least(1, "a number of poses", MAX_POSES)
candidates = int_at_least(1, "a number of candidates", MAX_CANDIDATES)
positions = int_at_least(1, "a number of hole positions", 1000)
folds = int_at_least(2, "a number of folds", MAX_POSES)
pos_length = quantity("length", 0.0, open_low=True)
nonneg_length = quantity("length", 0.0)
pos_angle = quantity("angle", 0.0, open_low=True)
nonneg_angle = quantity("angle", 0.0)
pos_time = quantity("time", 0.0, open_low=True)
_XML_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.-]*$")


def xml_name(text: str) -> str:
    """Type: a link name that a URDF can hold (an XML name: a letter or _, then letters, digits, _ . -)."""
    if not _XML_NAME.match(text):
        raise argparse.ArgumentTypeError(
            f"must be an XML name (a letter or _, then letters, digits, _ . -), got {text!r}"
        )
    return text


EXAMPLES = (
    """examples:
  bushing-pin calibrate simulate --measurement position --poses 50 --seed 1 -o campaign.csv \\
      --held-out held_out.csv --true-urdf true.urdf --truth truth.json
  bushing-pin calibrate fit campaign.csv -o calibrated.urdf --report report.json \\
      --held-out held_out.csv --png errors.png
  bushing-pin calibrate poses --measurement position --candidates 2000 --n 30 -o poses.csv
  bushing-pin calibrate simulate --configurations poses.csv --seed 1 -o selected_campaign.csv
  bushing-pin calibrate fit selected_campaign.csv --held-out held_out.csv
  bushing-pin calibrate landing --seed 1
  bushing-pin calibrate landing --campaign campaign.csv --true-urdf true.urdf --json
both hooks (a reflector on each):
  bushing-pin calibrate simulate --frame hook_tcp --frame upper_hook -o both.csv --true-urdf true.urdf
  bushing-pin calibrate fit both.csv --frame hook_tcp --frame upper_hook -o calibrated.urdf
  bushing-pin calibrate landing --frame hook_tcp --frame upper_hook --campaign both.csv --true-urdf true.urdf
the scanner's hand-eye (its placement from scans of a tracker-measured sphere):
  bushing-pin calibrate scanner simulate --urdf calibrated.urdf --true-urdf true.urdf -o p.csv --joints j.csv \
      --artefact sphere.json
  bushing-pin calibrate scanner fit p.csv --joints j.csv --artefact sphere.json --urdf calibrated.urdf -o cal2.urdf
"""
    + "\n"  # a block of its own: it reads a controller's file, not one the examples above write
    + EXPORT_EXAMPLES
)


#: ``--scene`` of the commands that plan what a real campaign executes (calibrate poses, scanner stations).
SCENE_HELP = (
    "scene YAML (m, in its reference frame; `bushing-pin info --scene` prints the packaged one): keep only "
    "configurations at least 5 mm from the hall, the installed bushing and the robot itself (default: no "
    "hall, every configuration within the joint limits)"
)


def _common(p: argparse.ArgumentParser, estimated: bool = False) -> None:
    """``--urdf``, the markers, the noise (``estimated``: by default from the data) and ``--no-progress``."""
    add_urdf_option(p)
    add_marker_options(p)
    p.add_argument(
        "--sigma",
        type=pos_length,
        default=None if estimated else 5e-5,
        help="position noise per axis and distance noise, m or with a unit ("
        + (
            "default: estimated from the campaign's residuals, robustly, and reported; a stated sigma that the "
            "residuals contradict is a warning naming the likely one)"
            if estimated
            else "default 5e-5 = 0.05mm)"
        ),
    )
    p.add_argument(
        "--sigma-rot",
        type=pos_angle,
        default=None if estimated else 1e-4,
        help="orientation noise per axis for pose data, rad or with a unit ("
        + ("default: estimated like --sigma)" if estimated else "default 1e-4 = 0.1mrad)"),
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")


def _reading(p: argparse.ArgumentParser) -> None:
    """Options of commands that read campaign files (:mod:`bushing_pin.cli._reading`, shared with commission)."""
    add_reading_options(p)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``calibrate`` and its subcommands."""
    p = sub.add_parser(
        "calibrate",
        help="geometric calibration: simulate, fit, choose poses",
        description=__doc__,
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    csub = p.add_subparsers(dest="calibrate_command", metavar="ACTION", parser_class=type(p))
    csub.required = True
    fmt = argparse.RawDescriptionHelpFormatter

    s = csub.add_parser(
        "simulate",
        help="draw a true robot and simulate a measurement campaign (CSV)",
        description="Draw a true robot from seeded spreads and measure it.",
        epilog=EXAMPLES,
        formatter_class=fmt,
    )
    s.add_argument("--measurement", choices=MEASUREMENTS, default="position", help="what is measured")
    s.add_argument(
        "--poses",
        type=poses,
        default=50,
        help=f"random configurations within limits (default 50, at most {MAX_POSES:,})",
    )
    s.add_argument(
        "--configurations",
        type=Path,
        default=None,
        help="CSV of configurations (joint columns, m/rad) instead of random ones",
    )
    s.add_argument("--seed", type=seed, default=0, help="seed of the true robot, poses and noise")
    s.add_argument(
        "--outliers",
        type=quantity("number", 0.0, MAX_OUTLIER_FRACTION),
        default=0.0,
        help="fraction of the measurements replaced by gross errors (exactly that many), 0..0.3: what calibrate "
        "fit's gross-error screen handles (it refuses more than a third)",
    )
    s.add_argument("--outlier-size", type=pos_length, default=2e-3, help="gross error size, m (default 2e-3 = 2mm)")
    s.add_argument(
        "--spread",
        type=nonneg_length,
        default=1e-3,
        help="joint placement and prismatic offset error spread, m or with a unit (default 1mm)",
    )
    s.add_argument(
        "--spread-rot",
        type=nonneg_angle,
        default=2e-3,
        help="joint placement and revolute offset error spread, rad or with a unit (default 2mrad)",
    )
    s.add_argument(
        "--frame-spread",
        type=nonneg_length,
        default=5e-3,
        help="base and tool frame spread, m or with a unit (default 5mm)",
    )
    s.add_argument(
        "--frame-spread-rot",
        type=nonneg_angle,
        default=5e-3,
        help="base and tool frame spread, rad or with a unit (default 5mrad)",
    )
    renamed(s, "--spread (a length: 1mm)", "--spread-m")
    renamed(s, "--spread-rot (an angle: 2mrad)", "--spread-rad")
    renamed(s, "--frame-spread (a length: 5mm)", "--frame-spread-m")
    renamed(s, "--frame-spread-rot (an angle: 5mrad)", "--frame-spread-rad")
    s.add_argument("-o", "--output", type=Path, required=True, help="campaign CSV to write")
    s.add_argument(
        "--held-out",
        type=Path,
        default=None,
        help="also write noise-free true measurements at held-out configurations (CSV)",
    )
    s.add_argument(
        "--held-out-poses",
        type=poses,
        default=200,
        help=f"held-out configurations (default 200, at most {MAX_POSES:,})",
    )
    s.add_argument("--true-urdf", type=Path, default=None, help="write the true robot as a URDF")
    s.add_argument("--truth", type=Path, default=None, help="write the true parameters as JSON (SI)")
    _common(s)
    s.set_defaults(func=run_simulate)

    f = csub.add_parser(
        "fit",
        help="identify the base parameters and write the calibrated URDF",
        description="Identify, validate, export.",
        epilog=EXAMPLES,
        formatter_class=fmt,
    )
    f.add_argument(
        "measurements",
        type=Path,
        nargs="+",
        metavar="CAMPAIGN.csv",
        help="campaign CSV (position, pose or distance); several files: one tracker session each (labelled by "
        "the file's stem, or stem:label by its own session column), all of one layout and unit",
    )
    f.add_argument("-o", "--output", type=Path, default=None, help="calibrated URDF to write")
    f.add_argument("--report", type=Path, default=None, help="JSON report to write (SI units)")
    f.add_argument(
        "--held-out",
        type=Path,
        nargs="+",
        default=None,
        metavar="HELD_OUT.csv",
        help="held-out measurement CSV to validate against (points, or distances for distance data); several "
        "files: one tracker session each when --held-out-registration fits their frames",
    )
    f.add_argument(
        "--held-out-units",
        choices=tuple(CAMPAIGN_UNITS),
        default=None,
        help="unit of positions and distances in the held-out CSV (default: the unit its header states, "
        "'# units: mm', else m; --units applies to the campaign only)",
    )
    add_held_out_options(f)  # --held-out-registration, --registration-fraction
    add_session_frames_option(f)
    f.add_argument(
        "--accept-suspect",
        action="store_true",
        help="a failed self-check (a campaign that looks like another unit, variance factor, standard errors, "
        "residual structure) warns and goes into the report instead of refusing (exit 3)",
    )
    f.add_argument(
        "--png",
        type=Path,
        default=None,
        metavar="FILE",
        help="PNG of held-out errors before/after (needs --held-out), or with --cv of every candidate's CV errors",
    )
    renamed(f, "--png", "--plot")
    f.add_argument(
        "--joints",
        type=Path,
        default=None,
        help="the controller's joint log (CSV: pose or time, joint columns); the campaign CSV is then the tracker "
        "export (pose or time, marker columns) and each measurement gets the joints of its posture",
    )
    f.add_argument("--join", choices=("pose", "time"), default=None, help="join key (default: pose if both have it)")
    f.add_argument(
        "--join-tolerance", type=pos_time, default=0.05, help="largest time difference when joining by time, s"
    )
    f.add_argument(
        "--cv",
        type=folds,
        default=None,
        metavar="K",
        help="choose the model by K-fold cross-validation over the configurations (K = poses: leave-one-out)",
    )
    f.add_argument(
        "--cv-rule",
        choices=("one_se", "min"),
        default="one_se",
        help="one_se: fewest parameters within one standard error of the best (default); min: the best",
    )
    f.add_argument(
        "--candidate",
        action="append",
        default=[],
        metavar="NAME=PATTERN[,PATTERN]",
        help="an extra candidate model: the frames and the joint parameters matching the patterns "
        "(e.g. wrist=arm_6*,arm_7*); repeatable",
    )
    f.add_argument(
        "--map",
        action="store_true",
        help="with --cv, also the full model with a Gaussian prior on the joint errors (strength chosen by CV)",
    )
    f.add_argument("--loss", choices=LOSSES, default="linear", help="robust loss (default linear)")
    f.add_argument("--f-scale", type=pos_float, default=3.0, help="robust loss knee, in sigmas (default 3)")
    f.add_argument(
        "--root-link",
        type=xml_name,
        default=ROOT_LINK,
        help=f"name of the measurement-frame root link (default {ROOT_LINK})",
    )
    f.add_argument("--json", action="store_true", help="print the report as JSON (SI)")
    _common(f, estimated=True)
    _reading(f)
    add_predict_at_option(f)
    f.set_defaults(func=run_fit)

    q = csub.add_parser(
        "poses",
        help="choose calibration poses by an observability index",
        description="Greedy + exchange pose selection from random candidates.",
        epilog=EXAMPLES,
        formatter_class=fmt,
    )
    q.add_argument("--measurement", choices=MEASUREMENTS, default="position", help="what will be measured")
    q.add_argument(
        "--candidates",
        type=candidates,
        default=2000,
        help=f"random candidate configurations (default 2000, at most {MAX_CANDIDATES:,})",
    )
    q.add_argument("--n", type=candidates, default=30, help="poses (pairs for distance) to choose (default 30)")
    q.add_argument(
        "--index",
        choices=INDICES,
        default="O1",
        help="O1 det^(1/m)/sqrt(N), O2 1/cond, O3 s_min, O4 noise amplification (default O1)",
    )
    q.add_argument(
        "--compare", type=candidates, default=50, help="random campaign size to compare the accuracy with (default 50)"
    )
    q.add_argument("--seed", type=seed, default=0, help="seed of the candidates")
    q.add_argument("-o", "--output", type=Path, default=None, help="CSV of the chosen configurations")
    q.add_argument("--json", action="store_true", help="print JSON (SI)")
    q.add_argument("--scene", type=Path, default=None, help=SCENE_HELP)
    _common(q)
    q.set_defaults(func=run_poses)

    g = csub.add_parser(
        "landing",
        help="does the hook meet the hoisting hole? nominal vs calibrated IK on the true robot",
        description="Calibrate, then aim both hooks at the bushing's hoisting holes (given "
        "in the measurement frame) with the nominal and the calibrated model, command the true robot "
        "and report where its hooks land, along the extraction line.",
        epilog=EXAMPLES,
        formatter_class=fmt,
    )
    g.add_argument(
        "--seed", type=seed, default=0, help="seed of the simulated true robot, poses and noise (as calibrate simulate)"
    )
    g.add_argument("--measurement", choices=("position", "pose"), default="position", help="simulated campaign type")
    g.add_argument("--poses", type=poses, default=50, help="simulated training configurations (default 50)")
    g.add_argument(
        "--campaign", type=Path, default=None, help="use this campaign CSV instead of simulating (needs --true-urdf)"
    )
    g.add_argument(
        "--true-urdf",
        type=Path,
        default=None,
        help="the true robot (URDF in the measurement frame, e.g. from calibrate simulate --true-urdf)",
    )
    g.add_argument(
        "--positions",
        type=positions,
        default=5,
        help="hole positions from installed (0) to extracted (-insertion depth) (default 5)",
    )
    g.add_argument(
        "--bushing-point",
        type=length,
        nargs=3,
        default=None,
        metavar=("X", "Y", "Z"),
        help="bushing axis point in the measurement frame, m (default: the scene's)",
    )
    g.add_argument(
        "--bushing-direction",
        type=float,
        nargs=3,
        default=None,
        metavar=("BX", "BY", "BZ"),
        help="bushing axis direction (tip -> transformer) in the measurement frame (default: the scene's)",
    )
    g.add_argument(
        "--scene",
        type=Path,
        default=None,
        help="scene YAML whose bushing (axis, holes) is read in the measurement frame (default: the packaged one)",
    )
    g.add_argument("--report", type=Path, default=None, help="JSON report to write (SI units)")
    g.add_argument("--json", action="store_true", help="print the report as JSON (SI)")
    _common(g)
    _reading(g)
    g.set_defaults(func=run_landing)

    from bushing_pin.cli._calibrate_scanner import register_scanner

    register_scanner(csub, type(p))
