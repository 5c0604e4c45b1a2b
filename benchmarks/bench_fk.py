"""Forward kinematics of the tool pose: Pinocchio loops, a plain NumPy closed form, the POE model.

Run from the repository root: ``.venv/bin/python -m benchmarks.bench_fk [--n 100000] [--runs 7]``.
Every method computes the tool placement (rotation and position of ``hook_tcp``) of the same
random configurations. Ratios are relative to the Pinocchio loop a user would write first (FK +
frame placement, R and p copied into preallocated arrays), as median and range over interleaved
runs (:mod:`benchmarks._timing`). The Python loops:

* **R, p copied**: ``forwardKinematics`` + ``updateFramePlacement``, rotation and translation
  copied into ``(N, 3, 3)`` / ``(N, 3)`` arrays (the reference);
* **SE3 kept**: the same two calls, the placement kept as a ``pin.SE3`` copy in a list (no NumPy
  conversion);
* **one Pinocchio call per configuration** (``framesForwardKinematics``, nothing read back): the
  floor of any Python loop over Pinocchio;

and the vectorised methods over all N configurations at once:

* **NumPy closed form**: the corrected Eq. 16-18 (``R = Rz(theta4) Rx(theta5)``, ERRATA 3-4) with
  the dimensions read from the model, what a user who knows this arm would write in NumPy;
* **POE ``fk_batch``**: this package's batched product of exponentials, generic in the screws.
"""

from __future__ import annotations

import argparse

import numpy as np
import pinocchio as pin

from benchmarks._results import add_write_option, interleaved_runs, published
from benchmarks._timing import RUNS, Case, interleaved, table
from bushing_pin import TOOL_FRAME, Manipulator, ScrewModel


def closed_form(arm: Manipulator):
    """The arm's tool pose in closed form (NumPy, batched): ``Q (N, 7) -> (R (N, 3, 3), p (N, 3))``."""
    dims = arm.dimensions()
    H, d5, a7, k = dims.h1 + dims.h5, dims.d5, dims.a7, dims.d6 - dims.d7
    i = {n: arm.joint_index(n) for n in arm.joint_names}
    i1, i2, i3 = i["longitudinal_slide"], i["horizontal_slide"], i["vertical_lift"]
    i4, i5, i6, i7 = i["turntable"], i["luffing"], i["boom_translation"], i["hook_telescope"]

    def fk(Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c4, s4, c5, s5 = np.cos(Q[:, i4]), np.sin(Q[:, i4]), np.cos(Q[:, i5]), np.sin(Q[:, i5])
        R = np.empty((len(Q), 3, 3))
        R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = c4, -s4 * c5, s4 * s5
        R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = s4, c4 * c5, -c4 * s5
        R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = 0.0, s5, c5
        L = k + Q[:, i6] - Q[:, i7]
        p = np.empty((len(Q), 3))
        p[:, 0] = Q[:, i2] - a7 * c4 + d5 * s4 + L * R[:, 0, 1]
        p[:, 1] = Q[:, i1] - a7 * s4 - d5 * c4 + L * R[:, 1, 1]
        p[:, 2] = Q[:, i3] + H + L * s5
        return R, p

    return fk


def main() -> None:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=100_000, help="configurations of the vectorised methods")
    parser.add_argument("--n-loop", type=int, default=20_000, help="configurations of the Python loops")
    parser.add_argument("--runs", type=int, default=RUNS, help=f"interleaved runs (default {RUNS})")
    add_write_option(parser)
    args = parser.parse_args()
    with published("bench_fk", write=args.write, runs=interleaved_runs(args.runs)):
        _run(args)


def _run(args: argparse.Namespace) -> None:

    arm = Manipulator.from_urdf()
    model, data = arm.model, arm.data
    fid = arm.frame_id(TOOL_FRAME)
    poe = ScrewModel.from_pinocchio(model, TOOL_FRAME)
    cf = closed_form(arm)
    Q = arm.random_configuration(0, args.n)
    Ql = Q[: args.n_loop]
    R_out = np.empty((len(Ql), 3, 3))
    p_out = np.empty((len(Ql), 3))

    def pin_copied() -> None:
        for i, q in enumerate(Ql):
            pin.forwardKinematics(model, data, q)
            oMf = pin.updateFramePlacement(model, data, fid)
            R_out[i] = oMf.rotation
            p_out[i] = oMf.translation

    def pin_se3() -> list[pin.SE3]:
        out = []
        for q in Ql:
            pin.forwardKinematics(model, data, q)
            out.append(pin.SE3(pin.updateFramePlacement(model, data, fid)))
        return out

    def pin_one_call() -> None:
        for q in Ql:
            pin.framesForwardKinematics(model, data, q)

    nl, n = len(Ql), args.n
    rows = interleaved(
        [
            Case("Pinocchio loop, FK + frame placement, R and p copied into arrays", pin_copied, nl),
            Case("Pinocchio loop, the same, `pin.SE3` kept in a list", pin_se3, nl),
            Case(
                "Pinocchio loop, one call per configuration (`framesForwardKinematics`, nothing read)", pin_one_call, nl
            ),
            Case(f"plain NumPy closed form (corrected Eq. 16-18), N = {n:,}", lambda: cf(Q), n),
            Case(f"**POE batched `fk_batch`, N = {n:,}**", lambda: poe.fk_batch(Q), n),
        ],
        args.runs,
    )
    pin_copied()
    se3 = pin_se3()
    checks = {"POE": poe.fk_batch(Ql), "closed form": cf(Ql)}
    errs = {k: max(np.abs(R - R_out).max(), np.abs(p - p_out).max()) for k, (R, p) in checks.items()}
    errs["SE3 kept"] = max(np.abs(se3[-1].translation - p_out[-1]).max(), np.abs(se3[-1].rotation - R_out[-1]).max())
    print(table(rows, rows[0], item="configuration"))
    print(
        f"\nThe tool pose (rotation and position) of `{TOOL_FRAME}` of the same random configurations; largest "
        "difference to the Pinocchio loop: " + ", ".join(f"{k} {v:.1e}" for k, v in errs.items()) + "."
    )


if __name__ == "__main__":
    main()
