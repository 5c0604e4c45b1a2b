"""Inverse kinematics: closed form (single, batched) vs numeric IK vs Pinocchio-only loops vs pink.

Run from the repository root: ``.venv/bin/python -m benchmarks.bench_ik [--runs 7] [--n-peer 50]``.
Targets come from random configurations within the joint limits (so they are reachable). Every
solver is a :class:`Solver` in :func:`solvers` (a name, a one-target solve returning
``(q, iterations, converged)``, the targets it gets, a note): add a row by appending one. Every
timed row is measured over ``--runs`` interleaved runs (:mod:`benchmarks._timing`); the table
prints the median time per solve and the median and range of each speed-up relative to this
package's numeric IK. A second table gives the iterations, convergence and how many answers
respect the joint limits.

Rows and their configuration (each peer as its documentation sets it up):

* closed form, single call: :func:`bushing_pin.ik.solve` (validation, both branches, exact
  interval, redundancy policy; the FK residual is lazy, timed separately in "+ residual");
* closed form, batched: :func:`bushing_pin.ik.solve_batch`;
* numeric IK: :class:`bushing_pin.ik.NumericIk` (LM on the 5-D task, box limits, null-space
  posture, tolerance 1e-10 m / rad; its documented default start, the revolute seed grid, is inside
  the timing; called on validated arrays, while the closed form's row includes validation);
* Pinocchio DLS, 5-D task: the plain damped-least-squares loop (full steps, damping 1e-12) on the
  same residual as ours (position + boom direction), Pinocchio FK and Jacobians, **no joint limits**;
* Pinocchio example: the loop of Pinocchio's ``examples/inverse-kinematics.py`` (SE3 target, log6
  error, Jlog6, ``DT = 1e-1``, ``damp = 1e-12``, ``eps = 1e-4``), and the same with ``DT = 1``,
  ``eps = 1e-10``; **no joint limits**;
* pink (``pin-pink``): a ``FrameTask`` on ``hook_tcp`` (SE3 target, gain 1), ``ConfigurationLimit``
  only (the model's velocity limits would cap a step at 0.05 m: pink is a differential IK),
  ``Configuration.integrate_inplace`` as in pink's examples, with the QP backends its examples pick
  first (``daqp``, ``quadprog``; tolerance 1e-10) and, as a footnote, ``cvxopt`` (its accuracy floor
  is about 1e-7 here, hence tolerance 1e-6).

The Pinocchio and pink loops start from the middle of the joint limits.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from benchmarks._results import Results, add_write_option, interleaved_runs, published
from benchmarks._timing import RUNS, Case, interleaved, table
from bushing_pin import TOOL_FRAME, Manipulator, ScrewModel
from bushing_pin.ik import NumericIk, solve, solve_batch

Answer = tuple[np.ndarray, int, bool]  # q, iterations, converged


@dataclass(frozen=True)
class Problem:
    """The shared targets: ``P`` (N, 3) positions, ``B`` (N, 3) boom directions, ``R`` (N, 3, 3) rotations."""

    arm: Manipulator
    P: np.ndarray
    B: np.ndarray
    R: np.ndarray

    @property
    def q_mid(self) -> np.ndarray:
        """Middle of the joint limits (m, rad): the start of the peers."""
        return 0.5 * (self.arm.lower + self.arm.upper)

    def se3(self, i: int) -> pin.SE3:
        """Target ``i`` as a full placement."""
        return pin.SE3(self.R[i], self.P[i])


@dataclass(frozen=True)
class Solver:
    """One row: ``solve(i)`` solves target ``i`` of the problem; ``n`` targets; iteration stats if iterative."""

    name: str
    solve: Callable[[int], object]
    n: int
    iterative: bool = True
    note: str = ""


def pinocchio_example(model, data, fid, oMdes, q0, dt, eps, it_max=1000, damp=1e-12) -> Answer:
    """Pinocchio's ``examples/inverse-kinematics.py`` loop on a frame (SE3 target, no joint limits)."""
    q = q0.copy()
    for i in range(it_max):
        pin.framesForwardKinematics(model, data, q)
        iMd = data.oMf[fid].actInv(oMdes)
        err = pin.log(iMd).vector
        if np.linalg.norm(err) < eps:
            return q, i, True
        J = pin.computeFrameJacobian(model, data, q, fid)  # LOCAL
        J = -np.dot(pin.Jlog6(iMd.inverse()), J)
        v = -J.T.dot(np.linalg.solve(J.dot(J.T) + damp * np.eye(6), err))
        q = pin.integrate(model, q, v * dt)
    return q, it_max, False


def pinocchio_dls_5d(model, data, fid, p_t, b_t, q0, tol=1e-10, it_max=100, damp=1e-12) -> Answer:
    """Plain damped least squares on the 5-D task (position + boom direction), full steps, no joint limits."""
    q = q0.copy()
    for i in range(it_max):
        J6 = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        oMf = pin.updateFramePlacement(model, data, fid)
        b = oMf.rotation[:, 1]
        ep = p_t - oMf.translation
        w = _cross(b, b_t)  # rotation that turns b towards b_t (|w| = sin angle)
        angle = np.arctan2(np.linalg.norm(w), b @ b_t)
        if np.linalg.norm(ep) < tol and angle < tol:
            return q, i, True
        t1 = _cross(b, np.array([1.0, 0.0, 0.0] if abs(b[0]) < 0.9 else [0.0, 1.0, 0.0]))
        t1 /= np.linalg.norm(t1)
        T = np.vstack([t1, _cross(b, t1)])
        scale = angle / max(np.linalg.norm(w), 1e-300)
        J = np.vstack([J6[:3], T @ J6[3:]])
        e = np.concatenate([ep, scale * (T @ w)])
        q = q + J.T @ np.linalg.solve(J @ J.T + damp * np.eye(5), e)
    return q, it_max, False


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` for 3-vectors (numpy.cross costs ~15 us per call, more than the Jacobian)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def pink_solver(model, qp: str, tol: float, it_max: int = 100) -> Callable[[pin.SE3, np.ndarray], Answer]:
    """pink ``FrameTask`` loop with QP backend ``qp``; raises ImportError when pink or the backend is missing."""
    import pink
    import qpsolvers
    from pink.limits import ConfigurationLimit
    from pink.tasks import FrameTask

    if qp not in qpsolvers.available_solvers:
        raise ImportError(f"QP backend {qp!r} not installed (have {qpsolvers.available_solvers})")
    data = model.createData()
    limits = [ConfigurationLimit(model, config_limit_gain=1.0)]
    task = FrameTask(TOOL_FRAME, position_cost=1.0, orientation_cost=1.0, lm_damping=0.0, gain=1.0)

    def run(oMdes: pin.SE3, q0: np.ndarray) -> Answer:
        conf = pink.Configuration(model, data, q0)
        task.set_target(oMdes)
        for i in range(it_max):
            if np.linalg.norm(task.compute_error(conf)) < tol:
                return conf.q, i, True
            v = pink.solve_ik(conf, [task], dt=1.0, solver=qp, damping=1e-12, limits=limits)
            conf.integrate_inplace(v, 1.0)
        return conf.q, it_max, False

    return run


def solvers(pb: Problem, n_single: int, n_peer: int, with_pink: bool = True) -> tuple[list[Solver], list[str]]:
    """Every row of the benchmark, and notes on peers that are not installed."""
    arm, P, B = pb.arm, pb.P, pb.B
    model = arm.model
    data = model.createData()
    fid = arm.frame_id(TOOL_FRAME)
    numeric = NumericIk(arm)
    q_mid = pb.q_mid
    rows = [
        Solver("closed form, single call (`solve`)", lambda i: solve(arm, P[i], B[i]), n_single, iterative=False),
        Solver(
            "closed form, single call + residual (`solve(...).position_error`, Pinocchio FK)",
            lambda i: solve(arm, P[i], B[i]).position_error,
            n_single,
            iterative=False,
        ),
        Solver(
            "numeric IK (`NumericIk`, LM, 5-D task, limits), tol 1e-10",
            lambda i: _answer(numeric.solve(P[i], B[i])),
            n_single,
        ),
        Solver(
            "Pinocchio plain DLS, 5-D task, tol 1e-10 (ignores limits)",
            lambda i: pinocchio_dls_5d(model, data, fid, P[i], B[i], q_mid),
            n_peer,
        ),
        Solver(
            "Pinocchio example loop, DT = 0.1, eps = 1e-4 (SE3, ignores limits)",
            lambda i: pinocchio_example(model, data, fid, pb.se3(i), q_mid, 0.1, 1e-4),
            n_peer,
        ),
        Solver(
            "Pinocchio example loop, DT = 1, eps = 1e-10 (SE3, ignores limits)",
            lambda i: pinocchio_example(model, data, fid, pb.se3(i), q_mid, 1.0, 1e-10),
            n_peer,
        ),
    ]
    notes = []
    if with_pink:
        for qp, tol in (("daqp", 1e-10), ("quadprog", 1e-10), ("cvxopt", 1e-6)):
            try:
                run = pink_solver(model, qp, tol)
            except ImportError as exc:
                notes.append(f"pink + {qp} skipped: {exc}")
                continue
            rows.append(Solver(f"pink FrameTask + {qp}, tol {tol:g}", lambda i, run=run: run(pb.se3(i), q_mid), n_peer))
    return rows, notes


def _answer(res) -> Answer:
    return res.q, res.iterations, res.converged


def _stats(s: Solver, answers: list[Answer], arm: Manipulator) -> str:
    its = np.array([a[1] for a in answers])
    ok = np.array([a[2] for a in answers])
    Q = np.array([a[0] for a in answers])
    excess = np.maximum(arm.lower - Q, Q - arm.upper).max(axis=1)
    inside = excess <= 1e-12
    return (
        f"| {s.name} | {len(answers)} | {np.median(its):.0f} | {its.mean():.2f} | {np.percentile(its, 90):.0f} | "
        f"{its.max()} | {100 * ok.mean():.1f} % | {100 * inside.mean():.1f} % | {max(excess.max(), 0.0):.1e} |"
    )


def main() -> None:
    """Run the benchmark and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n-batch", type=int, default=200_000, help="targets in the batched solve")
    parser.add_argument("--n-single", type=int, default=1000, help="targets of the closed form and the numeric IK")
    parser.add_argument("--n-peer", type=int, default=50, help="targets of the Pinocchio loops and pink")
    parser.add_argument("--runs", type=int, default=RUNS, help=f"interleaved runs (default {RUNS})")
    parser.add_argument("--no-pink", action="store_true", help="skip pink")
    add_write_option(parser)
    args = parser.parse_args()
    runs = interleaved_runs(args.runs)
    with published("bench_ik", write=args.write, runs=runs, peers=PEERS) as res:
        _run(args, res)


#: The peers' distributions (the ``bench-ik`` extra), named with their versions in the header.
PEERS = ("pin-pink", "qpsolvers", "daqp", "quadprog", "cvxopt")


def _run(args: argparse.Namespace, res: Results) -> None:

    arm = Manipulator.from_urdf()
    n_all = max(args.n_batch, args.n_single, args.n_peer)
    Q = arm.random_configuration(np.random.default_rng(1), n_all)
    R, P = ScrewModel.from_pinocchio(arm.model, TOOL_FRAME).fk_batch(Q)
    pb = Problem(arm, P, R[:, :, 1].copy(), R)
    rows, notes = solvers(pb, args.n_single, args.n_peer, not args.no_pink)

    nb, B = args.n_batch, pb.B
    cases = [Case(s.name, lambda s=s: [s.solve(i) for i in range(s.n)], s.n) for s in rows]
    cases.insert(
        2, Case(f"closed form, batched (`solve_batch`, N = {nb:,})", lambda: solve_batch(arm, P[:nb], B[:nb]), nb)
    )
    timings = interleaved(cases, args.runs)
    reference = next(t for t in timings if t.name.startswith("numeric IK"))

    print(table(timings, reference, unit="solves", item="solve"))
    print(
        "\nTargets from random configurations; the iterative peers start at the middle of the limits; rows are "
        "`Solver` entries in `benchmarks/bench_ik.py`."
    )
    res.section("iterations")
    print(
        "\n| solver | targets | median iterations | mean | 90th percentile | max | converged | "
        "within joint limits (1e-12) | largest limit excess (m or rad) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for s in rows:
        if s.iterative:
            print(_stats(s, [s.solve(i) for i in range(s.n)], arm))
    numeric = NumericIk(arm)
    jitter = np.random.default_rng(2).normal(0.0, 0.02, (args.n_single, 7))
    warm = np.clip(Q[: args.n_single] + jitter, arm.lower, arm.upper)
    warm_s = Solver("numeric IK, warm start (q + N(0, 0.02))", None, args.n_single)
    print(_stats(warm_s, [_answer(numeric.solve(P[i], B[i], q0=warm[i])) for i in range(args.n_single)], arm))
    hist = np.bincount([numeric.solve(P[i], B[i]).iterations for i in range(args.n_single)])
    print("\nNumeric IK iterations over the cold starts: " + ", ".join(f"{k}: {c}" for k, c in enumerate(hist) if c))
    for n in notes:
        print(f"\n{n}")


if __name__ == "__main__":
    main()
