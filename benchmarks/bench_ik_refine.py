"""IK on a calibrated model: closed-form seed + Newton refinement vs the numeric IK from scratch.

Run from the repository root: ``.venv/bin/python -m benchmarks.bench_ik_refine [--runs 7] [--n 300]``.

The calibrated model is a perturbed copy of the committed URDF written as ``calibrate fit`` writes
it (root ``measurement_frame``, every joint placement and both hooks moved by the calibration's
millimetres / milliradians). Targets are the FK of random configurations of that model (reachable
by construction). Rows, interleaved over ``--runs`` runs (median time, median and range of the
speed-up relative to the numeric IK):

* closed form on the nominal model (the floor: no refinement needed);
* closed form + refinement on the calibrated model (:func:`bushing_pin.ik.solve`), 2-3 Newton steps
  to 1e-10 m / rad;
* the same batched (:func:`bushing_pin.ik.solve_batch`: batched seed, batched Newton on the POE
  Jacobians);
* both hooks on their targets (:func:`bushing_pin.ik.solve_hooks`, 6-D Newton);
* this package's numeric IK from scratch (:class:`bushing_pin.ik.NumericIk`: LM with limits, its
  default revolute seed grid) on the calibrated model, tolerance 1e-10.
"""

from __future__ import annotations

import argparse

import numpy as np

from benchmarks._results import add_write_option, interleaved_runs, published
from benchmarks._timing import RUNS, Case, interleaved, table
from bushing_pin import TOOL_FRAME, Manipulator, ScrewModel
from bushing_pin.calibration import Chain, Spreads, true_robot
from bushing_pin.calibration.files.export import calibrated_urdf
from bushing_pin.ik import NumericIk, hook_positions, solve, solve_batch, solve_hooks


def calibrated_model(arm: Manipulator, seed: int = 5) -> Manipulator:
    """A perturbed copy of ``arm``, as a calibration writes it (tracker root)."""
    chain = Chain.from_manipulator(arm, [TOOL_FRAME, "upper_hook"])
    robot = true_robot(chain, Spreads(), seed)
    return Manipulator.from_xml(calibrated_urdf(arm.urdf_xml, chain, robot.layout, robot.x), "calibrated (seed 5)")


def main() -> None:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=RUNS, help=f"interleaved runs (default {RUNS})")
    ap.add_argument("--n", type=int, default=300, help="targets per scalar row (default 300)")
    ap.add_argument("--n-batch", type=int, default=20_000, help="targets of the batched row (default 20000)")
    add_write_option(ap)
    args = ap.parse_args()
    with published("bench_ik_refine", write=args.write, runs=interleaved_runs(args.runs)):
        _run(args)


def _run(args: argparse.Namespace) -> None:
    nominal = Manipulator.from_urdf()
    cal = calibrated_model(nominal)
    rng = np.random.default_rng(0)
    Qn, Qc = nominal.random_configuration(rng, args.n_batch), cal.random_configuration(rng, args.n_batch)
    Rn, Pn = ScrewModel.from_pinocchio(nominal.model, TOOL_FRAME).fk_batch(Qn)
    Rc, Pc = ScrewModel.from_pinocchio(cal.model, TOOL_FRAME).fk_batch(Qc)
    Bn, Bc = Rn[:, :, 1].copy(), Rc[:, :, 1].copy()
    hooks = [hook_positions(cal, q) for q in Qc[: args.n]]
    numeric = NumericIk(cal)
    n = args.n

    def each(fn):
        return lambda: [fn(i) for i in range(n)]

    cases = [
        Case("closed form, nominal model (`solve`)", each(lambda i: solve(nominal, Pn[i], Bn[i])), n),
        Case("closed form + refinement, calibrated model (`solve`)", each(lambda i: solve(cal, Pc[i], Bc[i])), n),
        Case(
            f"closed form + refinement, batched (`solve_batch`, N = {args.n_batch})",
            lambda: solve_batch(cal, Pc, Bc),
            args.n_batch,
        ),
        Case(
            "both hooks, closed form + 6-D refinement (`solve_hooks`)",
            each(lambda i: solve_hooks(cal, hooks[i]["hook_tcp"], hooks[i]["upper_hook"])),
            n,
        ),
        Case("numeric IK from scratch, calibrated model (`NumericIk`)", each(lambda i: numeric.solve(Pc[i], Bc[i])), n),
    ]
    rows = interleaved(cases, args.runs)
    print(table(rows, rows[-1], unit="solves", item="solve"))
    its = np.array([solve(cal, Pc[i], Bc[i]).refine_iterations for i in range(n)])
    res = solve_batch(cal, Pc, Bc, check=True)
    print(
        "\nA calibrated model of the committed URDF, targets from its own FK; refinement iterations over "
        f"{n} targets: "
        + ", ".join(f"{k}: {c}" for k, c in zip(*np.unique(its, return_counts=True)))
        + f"; batched: {res.reachable.sum()}/{len(res.reachable)} solved, largest residual "
        f"{np.nanmax(res.position_error):.1e} m, {np.nanmax(res.direction_error):.1e} rad"
    )


if __name__ == "__main__":
    main()
