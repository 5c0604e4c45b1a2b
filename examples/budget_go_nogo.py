"""The uncertainty budget and the GO / NO-GO at the hoisting holes, for a simulated commissioning.

Run: ``python examples/budget_go_nogo.py [OUT_DIR]`` (default: a temporary folder; about 10 s). Writes
``budget.json`` and ``budget.png`` there and prints the budget table (RMS 3-D error per term, mm), the
probability that each hook meets its hole and the decision; then the same with a hole clearance of
0.05 mm, tighter than the hooks' error, which must be NO-GO.
"""

from __future__ import annotations

from _out import output_folder

from bushing_pin.budget import budget_of, simulate_budget
from bushing_pin.io import atomic_write_bytes, atomic_write_json, jsonable


def main() -> int:
    """Budget at the scene's clearance (1 mm) and at 0.05 mm; exit 1 unless GO then NO-GO."""
    # the world of seed 0: true robot, campaign, hand-eye, scan, fit, both hooks aimed
    budget, commissioning, _ = simulate_budget(seed=0)
    print(budget.table())
    print(budget.line())
    with output_folder() as out:
        atomic_write_json(out / "budget.json", jsonable(budget.to_dict()))
        atomic_write_bytes(out / "budget.png", budget.png())
        print(f"wrote {out / 'budget.json'}, {out / 'budget.png'}")
    tight = budget_of(commissioning, 5e-5, budget.confidence)  # the same commissioning, a tighter hole
    print(f"with a 0.05 mm clearance: {tight.decision}, P(both hooks) = {100 * tight.p_both:.1f} %")
    return 0 if budget.decision == "GO" and tight.decision == "NO-GO" else 1


if __name__ == "__main__":
    raise SystemExit(main())
