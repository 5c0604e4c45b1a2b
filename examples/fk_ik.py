"""Forward and inverse kinematics: a random posture's hook pose, solved back by the closed-form IK.

Run: ``python examples/fk_ik.py`` (writes nothing). Prints the target, the IK's joint values and the
round-trip error of the hook position (m) and boom direction (rad); both must be below 1e-9.
"""

from __future__ import annotations

import numpy as np

from bushing_pin import TOOL_FRAME, Manipulator, ScrewModel
from bushing_pin.ik import solve


def main() -> int:
    """FK of 1000 random postures (batched and Pinocchio), IK of each hook pose, the worst round trip."""
    arm = Manipulator.from_urdf()
    rng = np.random.default_rng(7)
    Q = arm.random_configuration(rng, 1000)  # (1000, 7) m / rad, within the limits
    poe = ScrewModel.from_pinocchio(arm.model, TOOL_FRAME)
    R, p = poe.fk_batch(Q)  # batched FK: (N, 3, 3), (N, 3)
    oM = arm.frame_placement(Q[0], TOOL_FRAME)
    print(f"hook at q[0]: {np.round(oM.translation, 4)} m, boom {np.round(oM.rotation[:, 1], 4)}")
    print(f"batched FK vs Pinocchio at q[0]: {np.linalg.norm(p[0] - oM.translation):.1e} m")
    worst_p = worst_b = 0.0
    for k in range(len(Q)):
        sol = solve(arm, p[k], R[k][:, 1], fix={"hook_telescope": float(Q[k, 6])})
        back = arm.frame_placement(sol.q, TOOL_FRAME)
        worst_p = max(worst_p, float(np.linalg.norm(back.translation - p[k])))
        # the angle between two unit vectors from their difference (arccos loses half the digits near 0)
        worst_b = max(worst_b, 2.0 * float(np.arcsin(np.linalg.norm(back.rotation[:, 1] - R[k][:, 1]) / 2.0)))
    print(f"IK round trip over {len(Q)} targets: worst position error {worst_p:.1e} m, direction {worst_b:.1e} rad")
    return 0 if worst_p < 1e-9 and worst_b < 1e-9 else 1


if __name__ == "__main__":
    raise SystemExit(main())
