"""``bushing-pin demo``: the main job (`scripts/run` with no arguments).

For now: regenerate the URDF and print the kinematics summary.
"""

from __future__ import annotations

import argparse

from bushing_pin.description import write_urdf
from bushing_pin.kinematics_summary import summarize
from bushing_pin.model import Manipulator


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``demo`` subcommand."""
    p = sub.add_parser("demo", help="the main job: regenerate the URDF and summarise the model",
                       description=__doc__ + "\nexample:\n  bushing-pin demo",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the demo."""
    path = write_urdf()
    print(f"[1/2] regenerated {path}")
    print("[2/2] kinematics summary")
    print(summarize(Manipulator.from_urdf(path)).to_text())
    return 0
