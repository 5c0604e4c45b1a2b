"""``bushing-pin calibrate simulate`` and ``poses``: synthetic campaigns, pose choice (not a command module).

The parser is in :mod:`bushing_pin.cli.calibrate`; ``simulate`` draws a true robot and measures a
campaign of it, ``poses`` chooses the configurations of a campaign.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from tqdm import tqdm

from bushing_pin.calibration.campaign_simulation import simulate_calibration, simulation_configurations, spreads_of
from bushing_pin.calibration.files import ROOT_LINK, write_campaign, write_configurations
from bushing_pin.calibration.identification import MAX_OUTLIER_FRACTION, pose_study_text, study_poses, true_robot
from bushing_pin.cli._args import (
    LazyBar,
    check_outputs,
    commit_outputs,
)
from bushing_pin.cli._calibrate_landing import (
    chain_from_args,
    noise_from_args,
)
from bushing_pin.errors import InvalidParameter
from bushing_pin.io import atomic_write_json, atomic_write_text

#: Documented maxima: they keep memory and time bounded (a 100,000-pose campaign is a 15 MB CSV).


def run_simulate(args: argparse.Namespace) -> int:
    """Simulate a campaign; every file is written only once all of them are computed."""
    check_outputs(
        [
            ("-o", args.output, (".csv",)),
            ("--held-out", args.held_out, (".csv",)),
            ("--true-urdf", args.true_urdf, (".urdf",)),
            ("--truth", args.truth, (".json",)),
        ]
    )
    if not 0 <= args.outliers <= MAX_OUTLIER_FRACTION:
        raise InvalidParameter(
            f"--outliers must be in [0, {MAX_OUTLIER_FRACTION}] (calibrate fit refuses more than a third of the "
            f"measurements gross), got {args.outliers}"
        )
    model, urdf_path, chain = chain_from_args(args)
    spreads = spreads_of(args.spread, args.spread_rot, args.frame_spread, args.frame_spread_rot)
    robot = true_robot(chain, spreads, args.seed)
    rng = np.random.default_rng(args.seed + 1)
    Q = simulation_configurations(chain, rng, args.poses, args.configurations)
    with tqdm(
        total=len(Q), desc="measuring", unit="pose", file=sys.stderr, disable=args.no_progress or len(Q) <= 2000
    ) as bar:
        sim = simulate_calibration(
            chain,
            robot,
            Q,
            rng,
            measurement=args.measurement,
            noise=noise_from_args(args),
            outliers=args.outliers,
            outlier_size=args.outlier_size,
            held_out_poses=None if args.held_out is None else args.held_out_poses,
            urdf=None if args.true_urdf is None else urdf_path,
            seed=args.seed,
            progress=bar.update,
        )
    campaign, held, kind, true_urdf = sim.campaign, sim.held, args.measurement, sim.true_urdf
    markers = ",".join(chain.marker_names)
    comment = (
        f"bushing-pin calibrate simulate: measurement={args.measurement} seed={args.seed} "
        f"sigma_m={args.sigma} sigma_rot_rad={args.sigma_rot} outliers={args.outliers} markers={markers}"
    )
    # everything is computed: write
    write_campaign(args.output, campaign, model, comment)
    wrote = [
        f"wrote {args.output}: {campaign.n_measurements} {args.measurement} measurements of {markers} at "
        f"{campaign.n_configurations} configurations (sigma {args.sigma * 1e3:.3f} mm)"
    ]
    if held is not None:
        write_campaign(
            args.held_out,
            held,
            model,
            f"noise-free true {kind} measurements at held-out configurations, seed={args.seed}, markers={markers}",
        )
        wrote.append(f"wrote {args.held_out}: {held.n_measurements} noise-free held-out {kind} measurements")
    if true_urdf is not None:
        atomic_write_text(args.true_urdf, true_urdf)
        wrote.append(f"wrote {args.true_urdf} (true robot; root link {ROOT_LINK})")
    if args.truth is not None:
        atomic_write_json(args.truth, robot.to_dict())
        wrote.append(f"wrote {args.truth} (true parameters, SI)")
    commit_outputs()  # every file or none, before anything says so
    print("\n".join(wrote))
    return 0


def run_poses(args: argparse.Namespace) -> int:
    """Choose poses, write them, print the comparison.

    The study: :func:`bushing_pin.calibration.identification.pose_study.study_poses`.
    """
    check_outputs([("-o", args.output, (".csv",))])
    model, path, chain = chain_from_args(args)
    admissible = None
    if args.scene is not None:  # configurations the robot can take in the hall (joint values, any root frame)
        from bushing_pin.model import Manipulator
        from bushing_pin.scene import load_scene
        from bushing_pin.workflow.admissible import collision_free

        arm, scene = Manipulator.from_urdf(path), load_scene(args.scene)

        def admissible(Q):
            return collision_free(arm, scene, Q)

    with LazyBar(args.no_progress, total=args.n, desc=f"selecting ({args.index})", unit="pose") as bar:
        study = study_poses(
            chain,
            args.measurement,
            noise_from_args(args),
            n=args.n,
            compare=args.compare,
            candidates=args.candidates,
            index=args.index,
            rng=args.seed,
            progress=bar.update,
            admissible=admissible,
        )
    out = study.to_dict()
    out["scene"] = None if args.scene is None else str(args.scene)
    if args.output is not None:
        Q = study.chosen_configurations
        what = (
            f"{len(Q)} configurations of {args.n} chosen distance pairs ({args.index})"
            if args.measurement == "distance"
            else f"{args.n} configurations chosen by {args.index} from {len(study.Q)} candidates"
        ) + ("" if args.scene is None else f", collision-free in {args.scene}")
        write_configurations(args.output, model, Q, comment=what)
        out["output"] = str(args.output)
    commit_outputs()  # written before anything says so
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    for line in pose_study_text(study, args.measurement, args.index, args.n, args.compare):
        print(line)
    if args.output is not None:
        print(f"wrote {args.output}")
    return 0
