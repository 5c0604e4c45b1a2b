"""Text of the simulated replacement (:class:`~bushing_pin.workflow.replacement.ReplacementRun`) for people."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from bushing_pin.workflow.replacement import ReplacementRun


def replacement_table(run: ReplacementRun) -> str:
    """The ``simulate`` summary: the scan, the true hooks' landing, per state duration and clearance.

    Args:
        run: the simulated replacement (durations in s, clearances and errors in m; printed in s and mm).

    Returns:
        The lines joined by newlines: per state its duration (s), minimum clearance (mm) and closest pair,
        then the plan's speeds and the statics per state.
    """
    plan = run.plan
    lines = [
        f"model {run.model}; true robot {run.true_robot}",
        f"scan: {run.scan_summary['effective_profiles']}/{run.scan_summary['profiles']} effective profiles, "
        f"{run.scan_summary['points']} points; fitted axis {run.axis_error_deg:.4f} deg from the true one",
        "true hooks at hook-up, distance from their true holes: "
        + ", ".join(f"{k} {v * 1e3:.4f} mm" for k, v in run.landing_error.items())
        + (f"; boom {run.hook_up.boom_angle * 1e3:.4f} mrad off the true axis" if run.hook_up else ""),
        f"{'state':15s} {'time s':>8s} {'min clearance mm':>17s}  closest pair (segment)",
    ]
    for s in plan.states:
        clear = f"{s.min_clearance * 1e3:17.1f}" if s.min_clearance is not None else f"{'-':>17s}"
        pair = f"{s.pair[0]} / {s.pair[1]} ({s.label})" if s.pair else "not checked"
        lines.append(f"{s.state:15s} {s.duration:8.1f} {clear}  {pair}")
    lines.append(
        f"total {plan.duration:.1f} s; margin {plan.margin * 1e3:.1f} mm; largest certified point step "
        f"{plan.max_point_step * 1e3:.1f} mm; joint speed <= {plan.max_joint_speed_ratio:.3f} x limit; "
        f"loaded hook on its lines <= {plan.max_hook_speed_lines * 1e3:.1f} mm/s "
        f"(limit {plan.settings.hook_speed * 1e3:.1f}), while carried <= "
        f"{plan.max_hook_speed_loaded * 1e3:.1f} mm/s (limit {plan.settings.carry_speed * 1e3:.1f})"
    )
    lines.append(
        f"after the coarse positioning the nearest boom body is {plan.boom_clearance_at_scan * 1e3:.0f} mm "
        "from the porcelain (paper: about 0.5 m lateral distance)"
    )
    if run.statics is not None:
        lines += run.statics.table()
    if run.refused:
        lines.append(f"REFUSED: {run.refused}")
    return "\n".join(lines)
