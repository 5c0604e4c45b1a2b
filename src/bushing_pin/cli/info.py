"""``bushing-pin info``: a kinematics summary of the model, or the packaged scene (``--scene``)."""

from __future__ import annotations

import argparse
import json
import sys

from bushing_pin.cli._common import add_urdf_option, load_manipulator
from bushing_pin.kinematics_summary import summarize


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``info`` subcommand."""
    p = sub.add_parser(
        "info",
        help="joint table, screws and tool frame of the model",
        description=__doc__
        + "\n\nexamples:\n  bushing-pin info --json\n"
        + "  bushing-pin info --scene > hall.yaml   # every scene key, to edit",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--json", action="store_true", help="print JSON (SI units)")
    p.add_argument(
        "--scene",
        action="store_true",
        help="print the packaged scene YAML (every key, SI units) instead: the defaults a --scene file changes",
    )
    add_urdf_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the summary (or the packaged scene)."""
    if args.scene:
        from bushing_pin.scene import DEFAULT_SCENE_PATH

        sys.stdout.write(DEFAULT_SCENE_PATH.read_text(encoding="utf-8"))
        return 0
    summary = summarize(load_manipulator(args))
    if args.json:
        print(json.dumps(summary.to_dict(), indent=2))
        return 0
    print(summary.to_text())
    return 0
