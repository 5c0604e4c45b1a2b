"""Batched statics over a trajectory vs the per-sample Pinocchio loop a user would write.

Run from the repository root: ``.venv/bin/python -m benchmarks.bench_statics [--n 10000]``. Both compute,
for every sample of a 10,000-sample trajectory (straight joint moves through seeded random
configurations) with the 1700 kg bushing on the hooks: the whole-machine centre of mass (fixed base
included), the static stability margin on the pads and the static joint efforts with the payload as
external forces at the hooks.

* **Pinocchio loop** (the peer, in its best documented configuration): per sample
  ``framesForwardKinematics`` (hook positions for ``fext``), ``computeStaticTorque(model, data, q, fext)``,
  ``centerOfMass(model, data, q, False)`` (no subtree centres) plus the base, and the margin to the four
  edges with NumPy.
* **Statics.evaluate** (this package): the batched FK kernel per joint and NumPy over the samples; it also
  gives the tilted margin, the force-angle measure, the tipping load, support reactions and cylinder loads.
* **batched kernel only**: centre of mass, margin and efforts from the same batched body kinematics,
  without the rest of ``evaluate``.

Both are checked to agree before timing. Prints one Markdown table: median time per sample and the
speed-up's median and range over interleaved runs (:mod:`benchmarks._timing`).
"""

from __future__ import annotations

import argparse

import numpy as np
import pinocchio as pin

from benchmarks._results import add_write_option, interleaved_runs, published
from benchmarks._timing import RUNS, Case, interleaved, table
from bushing_pin import Manipulator
from bushing_pin.scene import load_scene
from bushing_pin.statics import Payload, Statics


def trajectory(arm: Manipulator, n: int, waypoints: int = 11, seed: int = 0) -> np.ndarray:
    """``(n, nq)`` straight joint moves through ``waypoints`` seeded random configurations."""
    W = arm.random_configuration(seed, waypoints)
    s = np.linspace(0.0, waypoints - 1, n)
    return np.stack([np.interp(s, np.arange(waypoints), W[:, j]) for j in range(arm.nq)], axis=1)


def main() -> None:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=10_000, help="trajectory samples (default 10000)")
    parser.add_argument("--runs", type=int, default=RUNS, help=f"interleaved runs (default {RUNS})")
    add_write_option(parser)
    args = parser.parse_args()
    with published("bench_statics", write=args.write, runs=interleaved_runs(args.runs)):
        _run(args)


def _run(args: argparse.Namespace) -> None:

    arm = Manipulator.from_urdf()
    statics = Statics(arm)
    payload = Payload.from_bushing(load_scene().bushing)
    Q = trajectory(arm, args.n)
    forces = payload.hook_forces(statics.g, 1.5)
    polygon = statics.supports["deployed"].polygon()
    model = statics.efforts.model  # g = 10 m/s^2 like Statics
    data = model.createData()
    hooks = [arm.frame_id(h) for h in statics.efforts.hooks]
    joints = statics.efforts.hook_joints
    base = model.inertias[0]
    M = statics.mass.total_mass
    m_pay = payload.mass
    shares = payload.shares

    normals = polygon.normals  # edge lines n . x <= n . v, precomputed once
    offsets = np.einsum("ka,ka->k", normals, polygon.vertices)
    zero = pin.Force.Zero()
    no_moment = np.zeros(3)
    placements = {fid: model.frames[fid].placement for fid in hooks}
    base_moment = base.mass * base.lever

    def pin_loop() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        com = np.empty((len(Q), 3))
        tau = np.empty_like(Q)
        margin = np.empty(len(Q))
        for k, q in enumerate(Q):
            pin.framesForwardKinematics(model, data, q)
            fext = [zero] * model.njoints  # the same zero force everywhere but at the hooks' joints
            suspension = np.zeros(3)
            for fid, j, f, w in zip(hooks, joints, forces, shares):
                oMf = data.oMf[fid]
                local = pin.Force(oMf.rotation.T @ f, no_moment)  # the hook force in the hook frame
                fext[j] = fext[j] + placements[fid].act(local)  # ... in its joint's frame (Pinocchio's fext)
                suspension += w * oMf.translation
            tau[k] = pin.computeStaticTorque(model, data, q, fext)
            c = pin.centerOfMass(model, data, q, False)
            com[k] = (data.mass[0] * c + base_moment) / M
            effective = (M * com[k] + m_pay * suspension) / (M + m_pay)
            margin[k] = (offsets - normals @ effective[:2]).min()
        return com, tau, margin

    def evaluate() -> object:
        return statics.evaluate(Q, payload)

    def kernel() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        kin = statics.mass.kinematics(Q)
        h = statics.hooks(Q)
        com = np.einsum("j,nja->na", statics.mass.masses, kin.com) / M
        effective = (M * com + m_pay * payload.suspension_point(h)) / (M + m_pay)
        margin = polygon.edge_distances(effective[:, :2]).min(axis=1)
        tau = statics.efforts.static_batch(kin, statics.mass.masses, h, forces)
        return com, tau, margin

    ref, fast, full = pin_loop(), kernel(), evaluate()
    for a, b in zip(ref, fast):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(ref[2], full.stability.margin, atol=1e-9)
    np.testing.assert_allclose(ref[1], full.efforts, rtol=1e-9, atol=1e-6)

    rows = interleaved(
        [
            Case(
                "Pinocchio per-sample loop (FK, computeStaticTorque + fext, centerOfMass + base, margin)",
                pin_loop,
                len(Q),
            ),
            Case("batched kernel: centre of mass, margin, efforts", kernel, len(Q)),
            Case("Statics.evaluate (+ tilt, force angle, tipping load, reactions, cylinders)", evaluate, len(Q)),
        ],
        args.runs,
    )
    print(table(rows, rows[0], unit="samples", item="sample"))
    print(
        f"\nStatics along a {len(Q):,}-sample trajectory, 1700 kg on the hooks: centre of mass with the fixed base, "
        "stability margin on the pads, static joint efforts with the payload as `fext`; the loop and the batched "
        "kernel agree to 1e-9 before timing."
    )


if __name__ == "__main__":
    main()
