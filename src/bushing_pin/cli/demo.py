"""``bushing-pin demo``: the main job, a whole simulated commissioning and replacement.

Runs :func:`bushing_pin.pipeline.run_pipeline`: renders the nominal URDF from the xacro (in
memory), draws a true robot (the world) and calibrates the model against it with a tracker
campaign of reflectors on both hooks and the lower scanner, places the scanner by its hand-eye
calibration on a tracker-measured sphere, lets the true robot scan the bushing at the
calibrated model's commands, fits it, aims both hooks with the calibrated model, checks the load
repeatability, plans and collision-checks the five states on the calibrated model, judges both
true hooks against the true holes (the nominal model alongside), and gives the uncertainty
budget and the GO / NO-GO. Writes a report folder: ``summary.json`` (SI units;
``landing_error_m`` holds each true hook's distance from its true hole at hook-up),
``nominal.urdf``, ``true.urdf``, ``calibrated.urdf``, PNG figures and ``workflow.html``. A step that
fails is recorded and the next steps go on with what there is; the exit status is 1 if
any step failed. The folder is complete or absent: it is built beside the target and
renamed into place at the end, with a hidden ``.bushing-pin-manifest.json`` listing every file
written (bytes, SHA-256). An existing folder is replaced only when it holds exactly such a
report, unchanged, and nothing else (checked at the start and again at the end): a folder
that is not, or that appears at --out while the demo runs, is left alone and the demo fails
with one line naming the first foreign file (run it again: the result is the seed's).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from bushing_pin.cli._args import seed

EXAMPLES = """examples:
  bushing-pin demo                      # everything, into report/
  bushing-pin demo --out /tmp/run1 --seed 3
  bushing-pin urdf -o arm.urdf && bushing-pin demo --quick --no-progress --urdf arm.urdf --out /tmp/run2
                                        # reduced sizes, a given URDF (no regeneration)

An input error (missing --urdf, bad --scene, --out whose parent folder does not
exist) is one line on stderr with exit status 2 before anything is written.
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``demo`` subcommand."""
    p = sub.add_parser(
        "demo",
        help="the main job: calibrate, scan, aim both hooks, load, plan + collision check, report folder",
        description=__doc__,
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("report"),
        help="report folder, created, or replaced only when it holds exactly an earlier report of this tool "
        "(the files its .bushing-pin-manifest.json lists, unchanged); its parent must exist (default report/)",
    )
    p.add_argument(
        "--urdf",
        type=Path,
        default=None,
        help="nominal URDF to start from instead of rendering the packaged xacro template",
    )
    p.add_argument(
        "--scene",
        type=Path,
        default=None,
        help="scene YAML (default: the packaged one, read in the tracker's frame measurement_frame)",
    )
    p.add_argument(
        "--seed", type=seed, default=0, help="seed of the true robot, the noise and the scan, integer >= 0 (default 0)"
    )
    p.add_argument("--quick", action="store_true", help="reduced sizes (smoke test): fewer poses and frames")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run every step, write the report folder; returns 1 if a step failed."""
    from tqdm import tqdm

    from bushing_pin.io import check_input_file
    from bushing_pin.pipeline import STEPS, PipelineOptions, run_pipeline, summary
    from bushing_pin.scene import load_scene

    # inputs and the output folder are checked before any step: a bad one is one line, exit 2, nothing written
    if args.urdf is not None:
        check_input_file(args.urdf, "--urdf")
    if args.scene is not None:
        load_scene(args.scene)
    staging = args.outputs.folder(args.out, "--out", marker="summary.json")
    options = PipelineOptions(seed=args.seed, quick=args.quick, urdf=args.urdf, scene=args.scene)
    bar = tqdm(total=len(STEPS), desc="demo", unit="step", file=sys.stderr, disable=args.no_progress, leave=False)

    def on_step(k: int, name: str, what: str, record) -> None:
        bar.update(1)
        tqdm.write(
            f"[{k}/{len(STEPS)}] {name}: {what}: {record.status[:160]} ({record.seconds:.1f} s)", file=sys.stdout
        )
        if record.result.headline:
            tqdm.write(f"      {record.result.headline}", file=sys.stdout)
        for file, data in record.result.files.items():
            target = staging / file
            if isinstance(data, str):
                target.write_text(data, encoding="utf-8")
            else:
                target.write_bytes(data)

    t0 = time.perf_counter()
    state, records = run_pipeline(options, on_step)
    bar.close()
    report = summary(state, records, time.perf_counter() - t0)
    _write_json(staging / "summary.json", report)
    args.outputs.commit()  # the folder appears complete, or not at all, before it is named
    written = ", ".join(f for f in report["files"] if f != "summary.json")
    print(f"report: {args.out}/summary.json ({written}) in {report['seconds']:.1f} s")
    return 1 if any(r.status.startswith("failed") for r in records) else 0


def _write_json(path: Path, obj: object) -> None:
    import json

    path.write_text(json.dumps(obj, indent=2, allow_nan=False) + "\n", encoding="utf-8")
