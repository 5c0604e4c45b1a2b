"""The replacement plan: scan and fit the bushing, plan and collision-check the five states, check the statics.

Run: ``python examples/replacement_plan.py [OUT_DIR]`` (default: a temporary folder; about 15 s). Writes
``plan.json`` (the plan's JSON summary, SI) there and prints per state its duration (s), least clearance
(mm) and least tip-over margin (m), then where both true hooks land at the hook-up (mm).
"""

from __future__ import annotations

from _out import output_folder

from bushing_pin import Manipulator
from bushing_pin.io import atomic_write_json, jsonable
from bushing_pin.scene import load_scene
from bushing_pin.workflow import run_replacement


def main() -> int:
    """Plan on the nominal model (a perfect world), print the table; exit 1 if refused or a hook misses 1 mm."""
    run = run_replacement(Manipulator.from_urdf(), load_scene(), seed=0)
    summary = run.to_dict()
    with output_folder() as out:
        atomic_write_json(out / "plan.json", jsonable(summary))
        print(f"wrote {out / 'plan.json'}")
    margins = {s.state: s.min_margin[0] for s in run.statics.states} if run.statics is not None else {}
    print(f"{'state':<16}{'duration':>10}{'min clearance':>15}{'min margin':>12}")
    for state in summary["plan"]["states"]:
        clearance = state["min_clearance_m"]
        margin = margins.get(state["state"])
        print(
            f"{state['state']:<16}{state['duration_s']:>8.1f} s"
            + (f"{1e3 * clearance:>12.1f} mm" if clearance is not None else f"{'-':>15}")
            + (f"{margin:>10.3f} m" if margin is not None else f"{'-':>12}")
        )
    landing = run.landing_error
    print(
        f"total {run.plan.duration:.0f} s; true hooks at the hook-up: "
        + ", ".join(f"{hook} {1e3 * err:.4f} mm" for hook, err in landing.items())
    )
    return 0 if run.refused is None and max(landing.values()) < 1e-3 else 1


if __name__ == "__main__":
    raise SystemExit(main())
