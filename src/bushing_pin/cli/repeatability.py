"""``bushing-pin repeatability``: commanded vs loaded extraction tracks (paper Eq. 42-45), ISO 9283, compensation.

``--compensate`` identifies the compliances from a simulated campaign and checks the identification before
it compensates (:mod:`bushing_pin.load.elastic_checks`): a failed check is one line naming it and its figure,
exit status 3, nothing written; ``--accept-suspect`` turns it into a loud warning and puts the verdict in the
JSON (``elastic_calibration.identification.verdict``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bushing_pin.cli._args import (
    add_payload_options,
    check_outputs,
    commit_outputs,
    int_in,
    length,
    nonneg_float,
    quantity,
    seed,
)
from bushing_pin.cli._common import add_model_options, load_belief
from bushing_pin.errors import InvalidParameter
from bushing_pin.io import atomic_write_bytes, report_path
from bushing_pin.load.loadcase import LoadCase
from bushing_pin.load.repeatability_study import repeatability_study

EXAMPLES = """examples:
  bushing-pin repeatability
  bushing-pin repeatability --ratio 2:1 --png tracks.png --compensate
  bushing-pin repeatability --iso-samples 100000 --json > report.json
  bushing-pin repeatability --compensate --prior-spread 0 --accept-suspect   # plain least squares: refused without
"""


#: Documented maxima (memory and time stay bounded: 10,000 path samples take about a minute).
MAX_PATH_SAMPLES = 10_000
MAX_CONFIGS = 5_000
MAX_ISO_SAMPLES = 2_000_000  # 48 bytes each
MAX_ISO_PATH_SAMPLES = 2_000_000  # path samples x cycles, 24 bytes each
MAX_NOISE = 0.01  # m: a 10 mm measurement noise is no elastic calibration


def _arm_length(text: str) -> str | float:
    if text in ("max", "middle"):
        return text
    try:
        return length(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"expected 'max', 'middle' or a length (m, 1.2m, 1200mm), got {text!r}"
        ) from None


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``repeatability`` subcommand."""
    p = sub.add_parser(
        "repeatability",
        help="repeated-positioning error of the extraction under load (Eq. 42-45)",
        description=__doc__,
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--ratio",
        action="append",
        default=None,
        help="load split LOWER:UPPER; repeat for several (default: 1:1 and 2:1)",
    )
    add_payload_options(
        p, mass_default=None, mass_help="payload mass in kg (default: the scene's bushing mass, 1700 kg)"
    )
    p.add_argument(
        "--samples",
        type=int_in(2, MAX_PATH_SAMPLES),
        default=61,
        help=f"path samples over the insertion length, at most {MAX_PATH_SAMPLES:,} (default 61)",
    )
    p.add_argument(
        "--arm-length",
        type=_arm_length,
        default="max",
        help="start boom_translation: 'max' (default), 'middle' or a length (m; units accepted)",
    )
    p.add_argument("--png", type=Path, default=None, help="write the tracks/deviation plot to this PNG file")
    p.add_argument(
        "--compensate",
        action="store_true",
        help="simulate an elastic calibration campaign, identify, compensate and evaluate",
    )
    p.add_argument(
        "--noise",
        type=quantity("length", 0.0, MAX_NOISE),
        default=5e-5,
        help=f"measurement noise per coordinate, m (units accepted: 0.05mm; at most {MAX_NOISE * 1e3:g} mm; "
        "default 5e-5)",
    )
    p.add_argument(
        "--configs",
        type=int_in(1, MAX_CONFIGS),
        default=30,
        help=f"campaign configurations, at most {MAX_CONFIGS:,} (default 30)",
    )
    p.add_argument(
        "--prior-spread",
        type=nonneg_float,
        default=0.5,
        help="relative std of the prior compliances for the MAP estimate (-, default 0.5); 0 = plain least squares",
    )
    p.add_argument(
        "--accept-suspect",
        action="store_true",
        help="compensate with an identification that fails a self-check (a loud warning; the verdict is in the "
        "JSON) instead of exit 3",
    )
    p.add_argument(
        "--iso-samples",
        type=int_in(0, MAX_ISO_SAMPLES),
        default=0,
        help=f"ISO 9283 Monte Carlo samples at the start pose (0 = skip; 100000 take < 1 s; at most "
        f"{MAX_ISO_SAMPLES:,})",
    )
    p.add_argument(
        "--iso-cycles",
        type=int_in(2, MAX_ISO_PATH_SAMPLES),
        default=200,
        help=f"ISO 9283 path cycles per path sample (default 200; path samples x cycles at most "
        f"{MAX_ISO_PATH_SAMPLES:,})",
    )
    p.add_argument("--seed", type=seed, default=0, help="random seed (default 0)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bars")
    p.add_argument("--json", action="store_true", help="print JSON (SI units) instead of tables")
    add_model_options(p, simulates=False)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compute and print the repeatability report."""
    check_outputs([("--png", args.png, (".png",))])
    if args.iso_samples == 1:
        raise InvalidParameter("--iso-samples must be 0 (skip) or >= 2, got 1")
    if args.iso_samples and args.samples * args.iso_cycles > MAX_ISO_PATH_SAMPLES:
        raise InvalidParameter(
            f"--samples {args.samples} x --iso-cycles {args.iso_cycles} = {args.samples * args.iso_cycles:,} "
            f"ISO 9283 path samples; at most {MAX_ISO_PATH_SAMPLES:,}"
        )
    scene, arm = load_belief(args)
    mass = scene.bushing.mass if args.mass is None else args.mass
    ratios = args.ratio or ["1:1", "2:1"]
    loads = [LoadCase.from_ratio(r, mass, g=args.g, safety_factor=args.safety_factor) for r in ratios]
    study = repeatability_study(
        arm,
        scene.bushing,
        loads,
        samples=args.samples,
        arm_length=args.arm_length,
        compensate=args.compensate,
        configs=args.configs,
        noise=args.noise,
        prior_spread=None if args.prior_spread == 0 else args.prior_spread,
        accept_suspect=args.accept_suspect,
        iso_samples=args.iso_samples,
        iso_cycles=args.iso_cycles,
        seed=args.seed,
        progress=not args.no_progress,
    )
    if args.png is not None:
        atomic_write_bytes(args.png, study.png())
        commit_outputs()
    if args.json:
        out = study.to_dict()
        if args.png is not None:
            out["png"] = report_path(args.png)
        print(json.dumps(out, indent=2))
        return 0
    for line in study.text(arm):
        print(line)
    if args.png is not None:
        print(f"wrote {args.png}")
    return 0
