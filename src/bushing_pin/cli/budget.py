"""``bushing-pin budget``: the uncertainty budget of the hook-to-hole error and the GO / NO-GO at the hoisting holes.

Simulates a commissioning (a true robot drawn from --seed, a position campaign of both hooks and the
scanner, identification, the scanner's hand-eye on a tracker-measured sphere, the bushing scanned and
fitted, both hooks aimed), propagates its six sources of error to both hooks to first order (a
calibration, b hand-eye, c cylinder fit, d deflection model, e repeatability, f tracker) at the hook-up
and along the loaded extraction line, and compares the probability that each hook meets its hole (within
the scene's bushing.hole_clearance) with the required confidence. --trials N checks the prediction with
N end-to-end Monte Carlo commissionings over the cores, against the budget pooled over --worlds
commissionings (new worlds scan the bushing from slightly different profiles).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path

from bushing_pin.cli._args import LazyBar, check_outputs, commit_outputs, int_in, quantity, seed

EXAMPLES = """examples:
  bushing-pin budget                                  # table, bar chart data, GO / NO-GO (exit 1 on NO-GO)
  bushing-pin budget --png budget.png --json          # the bar chart; JSON: budget (m), p_hit, decision
  bushing-pin budget --trials 1000 --workers 2        # Monte Carlo check of the 95 % regions and the sigmas
  bushing-pin budget --profiler-noise 1mm --clearance 0.5mm --confidence 99.9%
  bushing-pin budget --scene hall.yaml                # the scene's bushing (hole_clearance) in the tracker frame
  bushing-pin budget --trials 10000 --scheduler tcp://10.0.0.5:8786   # the Monte Carlo on a Dask cluster
  bushing-pin budget sweep --profiler-noise 0.1mm:1mm:5 --clearance 0.5mm,1mm,2mm   # a design study

The JSON's "budget" holds each term's RMS 3-D error per hook at the hook-up (m) and every station,
"p_hit" the probability per hook, "decision" GO or NO-GO, "reduce_first" the term to reduce first.
"""


def _share(what: str, example: str, low: float, high: float, low_included: bool) -> Callable[[str], float]:
    """Argument type: ``99.7%`` or ``0.997``, a number in ``[low, high)`` (``(low, high)`` unless ``low_included``)."""

    def parse(text: str) -> float:
        t = text.strip()
        try:
            value = float(t[:-1]) / 100.0 if t.endswith("%") else float(t)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {what} ({example})") from None
        if not ((low <= value if low_included else low < value) and value < high):
            bracket = "[" if low_included else "("
            raise argparse.ArgumentTypeError(
                f"must be in {bracket}{low:g}, {high:g}) or {bracket}{100 * low:g} %, {100 * high:g} %), got {text}"
            )
        return value

    parse.__name__ = what.split()[-1]  # argparse names the type in its messages
    return parse


_confidence = _share("a probability", "0.997 or 99.7%", 0.0, 1.0, low_included=False)
_fraction = _share("a fraction", "0.01 or 1%", 0.0, 0.5, low_included=True)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``budget`` subcommand."""
    p = sub.add_parser(
        "budget",
        help="uncertainty budget of the hook-to-hole error, Monte Carlo check, GO / NO-GO",
        description=__doc__,
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--urdf",
        type=Path,
        default=None,
        help="the nominal URDF (default: the committed one)",
    )
    p.add_argument(
        "--scene",
        type=Path,
        default=None,
        help="scene YAML (read in the tracker frame; default the packaged one)",
    )
    p.add_argument("--seed", type=seed, default=0, help="seed of the simulated world (default 0)")
    p.add_argument(
        "--trials",
        type=int_in(0, 100_000),
        default=0,
        help="Monte Carlo trials (default 0: none)",
    )
    p.add_argument(
        "--worlds",
        type=int_in(1, 1000),
        default=16,
        help="commissionings (seeds 0 ..) pooled into the prediction the Monte Carlo checks (default 16)",
    )
    p.add_argument(
        "--workers",
        type=int_in(1, 64),
        default=None,
        help="Monte Carlo processes (default: every core)",
    )
    p.add_argument(
        "--clearance",
        type=quantity("length", 0.0, 0.1, open_low=True),
        default=None,
        help="the hoisting hole's clearance (length; default the scene's bushing.hole_clearance)",
    )
    p.add_argument(
        "--confidence",
        type=_confidence,
        default=0.997,
        help="required probability, 0.997 or 99.7%% (default 99.7%%)",
    )
    p.add_argument(
        "--profiler-noise",
        type=quantity("length", 0.0, 0.05, open_low=True),
        default=5e-4,
        help="profiler range noise, 1 sigma (default 0.5mm)",
    )
    p.add_argument(
        "--tracker-sigma",
        type=quantity("length", 0.0, 0.01, open_low=True),
        default=5e-5,
        help="laser tracker noise per axis (default 0.05mm)",
    )
    p.add_argument(
        "--fea-uncertainty",
        type=_fraction,
        default=0.01,
        help="relative 1-sigma error of each FEA figure, 0.01 or 1%% (default 1%%)",
    )
    p.add_argument("--json", action="store_true", help="print the report as JSON (SI)")
    p.add_argument("--png", type=Path, default=None, help="write the bar chart (PNG)")
    p.add_argument("--report", type=Path, default=None, help="write the JSON report to this file")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="DIR",
        help="recompute the budget of a commissioning (`bushing-pin commission -o DIR`) from its record.json, "
        "e.g. with another --clearance or --confidence (its inputs must be unchanged: SHA-256)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the Monte Carlo on the Dask cluster of this scheduler (tcp://HOST:8786; needs bushing-pin[cluster])",
    )
    p.set_defaults(func=run)
    from bushing_pin.cli._budget_sweep import add_parser

    actions = p.add_subparsers(dest="budget_command", metavar="ACTION", parser_class=type(p), required=False)
    add_parser(actions, type(p))


def run(args: argparse.Namespace) -> int:
    """Budget, optional Monte Carlo, print, write; exit status 1 on NO-GO."""
    check_outputs([("--png", args.png, (".png",)), ("--report", args.report, (".json",))])
    if args.record is not None:  # the budget of a measured commissioning, not a simulated one
        from bushing_pin.cli.commission import run_budget_record

        return run_budget_record(args)
    from bushing_pin.budget import CommissioningSettings
    from bushing_pin.budget.report_text import validation_text
    from bushing_pin.budget.study import budget_study
    from bushing_pin.io import atomic_write_bytes, atomic_write_json, jsonable

    settings = CommissioningSettings(
        tracker_sigma=args.tracker_sigma,
        profiler_sigma=args.profiler_noise,
        fea_uncertainty=args.fea_uncertainty,
    )
    with LazyBar(args.no_progress, total=args.trials, desc="Monte Carlo", unit="trial") as bar:
        study = budget_study(
            settings,
            urdf=args.urdf,
            scene=args.scene,
            seed=args.seed,
            clearance=args.clearance,
            confidence=args.confidence,
            trials=args.trials,
            worlds=args.worlds,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=bar.update,
        )
    budget, report = study.budget, study.report
    if args.png is not None:
        atomic_write_bytes(args.png, budget.png())
    if args.report is not None:
        atomic_write_json(args.report, jsonable(report))
    commit_outputs()
    if args.json:
        print(json.dumps(jsonable(report), indent=2))
    else:
        print(budget.table())
        if study.validation is not None:
            print("\n".join(validation_text(study.validation, report["monte_carlo"], args.worlds)))
        print(budget.line())
        for path in (args.png, args.report):
            if path is not None:
                print(f"wrote {path}")
    return 0 if budget.decision == "GO" else 1
