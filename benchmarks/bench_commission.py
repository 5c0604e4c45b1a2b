"""Wall time of ``commission`` from measured files, per stage (goal: <= 10 s on the 2-core machine).

Run from the repository root: ``.venv/bin/python -m benchmarks.bench_commission [--runs 5] [--seed 1]``. The
simulated world of ``--seed`` writes the measured files once (:mod:`bushing_pin.commission.world_files`: a
50-pose campaign of both hooks and the scanner, the sphere's hand-eye profiles, the bushing's 39 profiles);
then ``commission`` reads them, interleaved (:mod:`benchmarks._timing`), ``--runs`` times each way:

* as shipped: the coarse-to-fine collision check (:mod:`bushing_pin.workflow.sweep`);
* with the dense check of every sample (``CollisionChecker._check_dense``, the check before; the same
  certificate and closest approaches, 5-10 x more distance queries).

Prints the median wall time of each with the ratio's median and range over the paired runs, then the stages
(calibration, hand-eye, cylinder fit, budget, plan with its collision check and statics, files and the report
page) from a profile of one extra run. Nothing asserts a time.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import tempfile
import time
from unittest import mock

import numpy as np

from benchmarks._timing import RUNS, Case, fmt, fmt_ratio, interleaved, machine, speedup
from bushing_pin.commission import CampaignOptions, CommissionInputs, commission
from bushing_pin.commission.world_files import write_world_files
from bushing_pin.workflow.collision import CollisionChecker

#: ``(stage, function whose cumulative time it is)``.
STAGES = (
    ("calibration (fit_campaign)", "fit_campaign"),
    ("hand-eye (fit_scanner)", "fit_scanner"),
    ("cylinder fit", "fit_cylinder"),
    ("budget", "measured_budget"),
    ("plan: five states, collision check, statics", "plan_commissioning"),
    ("  of which the collision check", "check_segment"),
    ("  of which the loaded lines (sag compensation)", "line_path"),
    ("trajectory CSV + MCAP, figures", "output_files"),
    ("report page (residuals figure, 3-D page)", "report_files"),
)


def _dense(checker, state, label, t, q, mode="installed"):
    """The collision check of every sample (the check before the coarse-to-fine one)."""
    return checker._check_dense(state, label, t, q, mode)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=RUNS)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        wf = write_world_files(folder, args.seed)
        inputs = CommissionInputs(
            campaign=wf.campaign,
            campaign_options=CampaignOptions(markers=wf.markers),
            artefact_profiles=wf.artefact_profiles,
            artefact_joints=wf.artefact_joints,
            artefact=wf.artefact,
            bushing_profiles=wf.bushing_profiles,
            bushing_joints=wf.bushing_joints,
        )
        decisions: list[str] = []
        cpu: dict[str, list[float]] = {"shipped": [], "dense": []}

        def run(key: str) -> None:
            c0 = time.process_time()
            decisions.append(commission(inputs).decision)
            cpu[key].append(time.process_time() - c0)

        def shipped() -> None:
            run("shipped")

        def dense() -> None:
            with mock.patch.object(CollisionChecker, "check_segment", _dense):
                run("dense")

        rows = interleaved(
            [Case("commission (coarse-to-fine collision check)", shipped, 1), Case("dense check (before)", dense, 1)],
            args.runs,
        )
        prof = cProfile.Profile()
        prof.enable()
        commission(inputs)
        prof.disable()
    stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    total = sum(v[3] for k, v in stats.items() if k[2] == "commission")
    print(machine(args.runs))
    print("| commission | wall time, s: median (range) | CPU time of the process, s: median (range) |")
    print("|---|---:|---:|")
    for row, key in zip(rows, ("shipped", "dense")):
        c = np.array(cpu[key][-args.runs :])  # the timed runs (the first call of each is the warm-up)
        wall = f"{fmt(row.seconds, min(row.samples), max(row.samples))} ({min(row.samples):.1f}-{max(row.samples):.1f})"
        print(f"| {row.name} | {wall} | {fmt(float(np.median(c)), c.min(), c.max())} ({c.min():.1f}-{c.max():.1f}) |")
    c_new, c_old = (np.array(cpu[k][-args.runs :]) for k in ("shipped", "dense"))
    r = c_old / c_new
    print(
        f"speed-up of the coarse-to-fine check: wall {fmt_ratio(*speedup(rows[0], rows[1]))}, CPU "
        f"{fmt_ratio(float(np.median(r)), float(r.min()), float(r.max()))} (paired runs); goal <= 10 s wall on an "
        f"idle 2-core machine (CPU time is the wall time a busy machine does not give); decisions "
        f"{sorted(set(decisions))}"
    )
    print(f"| stage (profiled run, {total:.1f} s with the profiler's overhead) | s | share |")
    print("|---|---|---|")
    for label, fn in STAGES:
        t = sum(v[3] for k, v in stats.items() if k[2] == fn)
        print(f"| {label} | {t:.2f} | {100 * t / total:.0f} % |")


if __name__ == "__main__":
    main()
