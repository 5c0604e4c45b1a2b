"""``bushing-pin calibrate landing``: does the hook meet the hoisting hole? (not a subcommand module).

Also holds the small argument helpers that every ``calibrate`` action shares.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from bushing_pin.calibration.identification import Chain, Noise
from bushing_pin.cli._args import check_outputs, commit_outputs
from bushing_pin.description import default_urdf_path
from bushing_pin.errors import InvalidParameter
from bushing_pin.io import atomic_write_json
from bushing_pin.io.structured import parse_fixed_joints
from bushing_pin.model import TOOL_FRAME, Manipulator
from bushing_pin.urdf_read import load_pin_model


def add_marker_options(p: argparse.ArgumentParser) -> None:
    """``--frame`` / ``--marker`` (repeatable, in order: numbered CSV columns follow it)."""
    p.add_argument(
        "--frame",
        dest="markers",
        action="append",
        default=None,
        metavar="FRAME",
        help=f"measured frame (a reflector on it), default {TOOL_FRAME}; repeat for several: "
        "--frame hook_tcp --frame upper_hook",
    )
    p.add_argument(
        "--marker",
        dest="markers",
        action="append",
        metavar="NAME=FRAME[@X,Y,Z]",
        help="a marker with an unknown offset attached to FRAME (nominal offset X,Y,Z in FRAME, m); "
        "repeatable, mixed with --frame in the order given (x1,y1,z1 is the first)",
    )


def chain_from_args(args: argparse.Namespace):
    """``(pin.Model, URDF path, Chain)`` of ``--urdf`` (any URDF) and the measured ``--frame``/``--marker``."""
    path = args.urdf if getattr(args, "urdf", None) is not None else default_urdf_path()
    model = load_pin_model(path)
    chain = Chain(model, args.markers or [TOOL_FRAME])
    return model, path, chain


def fixed_from_args(args: argparse.Namespace) -> dict[str, float]:
    """``--fixed-joints``: ``J=V,J=V`` or a YAML file ``{joint: value}`` (m, rad; :func:`parse_fixed_joints`)."""
    return parse_fixed_joints(getattr(args, "fixed_joints", None))


def noise_from_args(args: argparse.Namespace) -> Noise:
    """Measurement noise from ``--sigma`` (m) and ``--sigma-rot`` (rad)."""
    return Noise(sigma=args.sigma, sigma_rot=args.sigma_rot)


def run_landing(args: argparse.Namespace) -> int:
    """Calibrate (simulated or from files), then the landing report of the nominal and calibrated models."""
    from bushing_pin.calibration.landing import landing_study
    from bushing_pin.cli._reading import convention_from_args
    from bushing_pin.scene import load_scene

    check_outputs([("--report", args.report, (".json",))])
    if (args.campaign is None) != (args.true_urdf is None):
        raise InvalidParameter(
            "--campaign and --true-urdf go together (the measured data and the robot it "
            "measured); give both or neither (then both are simulated from --seed)"
        )
    _, _, chain = chain_from_args(args)
    arm = Manipulator(chain.model, str(args.urdf or default_urdf_path()))
    noise = noise_from_args(args)
    changes = {
        k: np.array(v)
        for k, v in (("point", args.bushing_point), ("direction", args.bushing_direction))
        if v is not None
    }
    bushing = load_scene(args.scene).bushing.with_changes(**changes)  # the scene's bushing, read in W
    study = landing_study(
        chain,
        arm,
        bushing,
        noise,
        seed=args.seed,
        measurement=args.measurement,
        poses=args.poses,
        campaign=args.campaign,
        true_urdf=args.true_urdf,
        units=args.units,
        fixed=fixed_from_args(args),
        convention=convention_from_args(args),
        positions=args.positions,
    )
    out = study.to_dict()
    if args.report is not None:
        atomic_write_json(args.report, out)
    commit_outputs()  # written before anything says so
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print("\n".join(study.lines()))
    if args.report is not None:
        print(f"wrote {args.report}")
    return 0
