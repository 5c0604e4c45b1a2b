"""Collision checking of the replacement plan: certified (conservative advancement) vs dense brute force.

Run from the repo root: ``.venv/bin/python -m benchmarks.bench_collision``. Uses the committed URDF.
Prints the median time per plan sample and the speed-ups' median and range over interleaved runs
(:mod:`benchmarks._timing`; ``--runs``, default 5: the brute force takes a few seconds a run); nothing is asserted.
"""

from __future__ import annotations

import argparse

import numpy as np

from benchmarks._results import add_write_option, interleaved_runs, published
from benchmarks._timing import Case, interleaved, table
from bushing_pin.description import default_urdf_path
from bushing_pin.model import Manipulator
from bushing_pin.scene import load_scene
from bushing_pin.workflow.collision import CollisionChecker
from bushing_pin.workflow.replacement import run_replacement


def main() -> None:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=5, help="interleaved runs (default 5)")
    add_write_option(parser)
    args = parser.parse_args()
    with published("bench_collision", write=args.write, runs=interleaved_runs(args.runs)):
        _run(args)


def _run(args: argparse.Namespace) -> None:
    urdf = default_urdf_path()
    arm = Manipulator.from_urdf(urdf)
    scene = load_scene()
    run = run_replacement(arm, scene, check=False)
    plan = run.plan
    kf = plan.keyframes
    checker = CollisionChecker(arm, scene, q_hook=kf.hook, q_release=kf.release, urdf=urdf)
    n_samples = sum(len(s.t) for s in plan.segments)

    def certified() -> None:
        for s in plan.segments:
            checker.check_segment(s.state, s.label, s.t, s.q, s.bushing)

    # brute force: resample every segment so no link point moves more than 1 mm between samples
    dense = []
    for s in plan.segments:
        if len(s.q) < 2:
            continue
        step = max(checker._delta(a, b, checker._levers(a)).max() for a, b in zip(s.q[:-1], s.q[1:]))
        n = max(2, int(np.ceil(step / 1e-3)) * (len(s.q) - 1) + 1)
        dense.append((s.bushing, np.linspace(0, len(s.q) - 1, n), s.q))

    def brute() -> None:
        for mode, grid, q in dense:
            Q = np.stack([np.interp(grid, np.arange(len(q)), q[:, j]) for j in range(q.shape[1])], axis=1)
            for qk in Q:
                checker.distances(qk, mode)

    n_dense = sum(len(g) for _, g, _ in dense)
    one, cert, bf = interleaved(
        [
            Case(
                "distances at one configuration (all active pairs, x50)",
                lambda: [checker.distances(kf.hook, "carried") for _ in range(50)],
                50,
            ),
            Case(f"certified plan check ({n_samples} samples + bisections)", certified, n_samples),
            Case(f"dense brute force, 1 mm point step ({n_dense} samples)", brute, n_samples),
        ],
        args.runs,
        warmup=False,
    )
    print(table([one, cert, bf], reference=bf, unit="plan samples", item="plan sample"))
    print(
        f"\nThe default plan: {plan.duration:.0f} s of motion, {len(plan.segments)} segments, "
        f"{len(checker.pairs)} body pairs."
    )


if __name__ == "__main__":
    main()
