"""ISO 9283 Monte Carlo: the batched sampler vs a Pinocchio per-sample loop.

Run from the repository root: ``.venv/bin/python -m benchmarks.bench_load [--n 100000]``. Both compute the
attained hook_tcp positions for the same joint-noise samples plus the load deflection (compliance at the
commanded pose, mass spread), then AP/RP; the loop calls Pinocchio's FK + frame placement per sample.
Prints one Markdown table: median time per sample and the speed-up's median and range over
interleaved runs (:mod:`benchmarks._timing`).
"""

from __future__ import annotations

import argparse

import numpy as np
import pinocchio as pin

from benchmarks._results import add_write_option, interleaved_runs, published
from benchmarks._timing import RUNS, Case, interleaved, table
from bushing_pin import TOOL_FRAME, Manipulator
from bushing_pin.load.fit import default_stiffness
from bushing_pin.load.iso9283 import JointNoise, LoadSpread, MonteCarlo, pose_stats
from bushing_pin.load.loadcase import LoadCase
from bushing_pin.load.path import extraction_path


def main() -> None:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=100_000, help="samples of the batched run (default 100000)")
    parser.add_argument("--n-loop", type=int, default=20_000, help="samples of the Pinocchio loop (default 20000)")
    parser.add_argument("--runs", type=int, default=RUNS, help=f"interleaved runs (default {RUNS})")
    add_write_option(parser)
    args = parser.parse_args()
    with published("bench_load", write=args.write, runs=interleaved_runs(args.runs)):
        _run(args)


def _run(args: argparse.Namespace) -> None:

    arm = Manipulator.from_urdf()
    stiffness = default_stiffness(arm)
    q = extraction_path(arm, n=2).Q[0]
    load, noise, spread = LoadCase(), JointNoise.default(), LoadSpread(0.05, 0.05)
    mc = MonteCarlo(arm, stiffness)
    cols = mc._load_columns(q, load)
    model, data, fid = arm.model, arm.data, arm.frame_id(TOOL_FRAME)
    gen = np.random.default_rng(0)
    E = noise.sample(gen, args.n_loop)
    mass = load.total_force * (1 + 0.05 * gen.standard_normal(args.n_loop))
    share = np.clip(0.5 + 0.05 * gen.standard_normal(args.n_loop), 0, 1)
    p0 = mc.screws.fk(q)[:3, 3]

    def pin_loop() -> None:
        P = np.empty((args.n_loop, 3))
        for i in range(args.n_loop):
            pin.forwardKinematics(model, data, q + E[i])
            P[i] = pin.updateFramePlacement(model, data, fid).translation
            P[i] += mass[i] * share[i] * cols[0, :3] + mass[i] * (1 - share[i]) * cols[1, :3]
        pose_stats(P, p0)

    def batched() -> None:
        mc.pose(q, args.n, noise, load, spread, rng=0, progress=False)

    rows = interleaved(
        [
            Case("Pinocchio per-sample loop (FK + frame, deflection)", pin_loop, args.n_loop),
            Case("batched MonteCarlo.pose (fk_batch, chunks of 20000)", batched, args.n),
        ],
        args.runs,
    )
    print(table(rows, rows[0], unit="samples", item="sample"))
    st = mc.pose(q, args.n, noise, load, spread, rng=0, progress=False)
    print(
        f"\nISO 9283 pose Monte Carlo at the extraction start, hook_tcp: AP = {st.AP * 1e3:.4f} mm, "
        f"RP = {st.RP * 1e3:.4f} mm from {st.n:,} samples."
    )


if __name__ == "__main__":
    main()
