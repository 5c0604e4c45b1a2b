"""Wall time of ``commission`` from measured files, per stage (goal: <= 10 s on the 2-core machine).

Run from the repository root: ``.venv/bin/python -m benchmarks.bench_commission [--runs 5] [--seed 1]
[--dense]``. The simulated world of ``--seed`` writes the measured files once
(:mod:`bushing_pin.commission.world_files`: a 50-pose campaign of both hooks and the scanner, the sphere's
hand-eye profiles, the bushing's 39 profiles); then, interleaved (:mod:`benchmarks._timing`), ``--runs``
times each:

* ``bushing-pin commission`` as a new process (what the engineer waits for: the imports included);
* :func:`~bushing_pin.commission.commission` in this process, every stage timed by a wrapper (no profiler:
  its overhead is not in the figures): calibration, hand-eye, bushing fit, budget, plan (of which the
  collision check and the stiffness's deflections), trajectory, record, output files (CSV, MCAP, figures),
  the report page;
* the same with the reference arithmetic (the compliance as ``sum theta_k B_k``, every QR factorised again
  with the process's BLAS threads): what the speed-ups of the deflection and of ``r_factor`` bring;
* with ``--dense``, the dense collision check of every sample (``CollisionChecker._check_dense``, the check
  before the coarse-to-fine one; the same certificate, 5-10 x more distance queries).

Prints the median wall time of each with its range, the stages' medians and ranges (s) and the decisions.
Nothing asserts a time.
"""

from __future__ import annotations

import argparse
import contextlib
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from pathlib import Path
from unittest import mock

import numpy as np

from benchmarks._results import add_write_option, published
from benchmarks._timing import Case, fmt, interleaved
from bushing_pin import linalg
from bushing_pin.commission import commission
from bushing_pin.commission.world_files import WorldFiles, write_world_files
from bushing_pin.load.stiffness import StiffnessModel
from bushing_pin.workflow.collision import CollisionChecker

#: ``(stage, object, attribute)``: the stage's time is the wall time spent in ``object.attribute``.
STAGES: tuple[tuple[str, str, str], ...] = (
    ("calibration (fit_campaign)", "bushing_pin.commission.run", "fit_campaign"),
    ("hand-eye (fit_scanner)", "bushing_pin.calibration.hand_eye.joints", "fit_scanner"),
    ("bushing: profiles, cylinder fit, aim (locate)", "bushing_pin.commission.locate", "locate"),
    ("budget (measured_budget)", "bushing_pin.commission.budget", "measured_budget"),
    ("plan: five states, collision check, statics", "bushing_pin.commission.plan", "plan_commissioning"),
    ("  of which the collision check", "bushing_pin.workflow.collision.CollisionChecker", "check_segment"),
    ("  of which the deflections (sag)", "bushing_pin.load.stiffness.StiffnessModel", "deflection"),
    ("trajectory (sample_plan)", "bushing_pin.commission.trajectory", "sample_plan"),
    ("record (build_record)", "bushing_pin.commission.record", "build_record"),
    ("files: CSV, MCAP, budget and scan figures", "bushing_pin.commission.record", "output_files"),
    ("report page (residuals figure, 3-D page)", "bushing_pin.commission.report", "report_files"),
)


def _resolve(dotted: str) -> object:
    """The module or class named ``dotted``."""
    import importlib

    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj: object = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for attr in parts[k:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(dotted)


@contextlib.contextmanager
def _stage_clocks(into: dict[str, float]) -> Iterator[None]:
    """Every stage of :data:`STAGES` wrapped: its wall time added to ``into[stage]`` (outermost call only)."""
    with contextlib.ExitStack() as stack:
        for label, where, attr in STAGES:
            owner = _resolve(where)
            inner = getattr(owner, attr)
            depth = [0]

            def timed(*a, _inner=inner, _label=label, _depth=depth, **kw):
                _depth[0] += 1
                t0 = time.perf_counter()
                try:
                    return _inner(*a, **kw)
                finally:
                    _depth[0] -= 1
                    if _depth[0] == 0:
                        into[_label] += time.perf_counter() - t0

            stack.enter_context(mock.patch.object(owner, attr, timed))
        yield


def _dense(checker, state, label, t, q, mode="installed"):
    """The collision check of every sample (the check before the coarse-to-fine one)."""
    return checker._check_dense(state, label, t, q, mode)


@contextlib.contextmanager
def _reference_arithmetic() -> Iterator[None]:
    """The compliance as ``sum theta_k B_k`` and a plain QR per call (the arithmetic before)."""
    import bushing_pin.calibration.identification.regressor as regressor

    def qr(A):
        return np.linalg.qr(A, mode="r")

    with (
        mock.patch.object(StiffnessModel, "cartesian_compliance", StiffnessModel.cartesian_compliance_from_basis),
        mock.patch.object(linalg, "r_factor", qr),
        mock.patch.object(linalg, "single_blas_thread", contextlib.nullcontext),
        mock.patch.object(regressor, "r_factor", qr),
    ):
        yield


def _cli_args(wf: WorldFiles, out: Path) -> list[str]:
    args = ["commission", "--campaign", str(wf.campaign), "-o", str(out)]
    for m in wf.markers:
        args += ["--frame", m]
    args += ["--artefact-profiles", str(wf.artefact_profiles), "--artefact-joints", str(wf.artefact_joints)]
    args += ["--artefact", str(wf.artefact)]
    return [*args, "--bushing-profiles", str(wf.bushing_profiles), "--bushing-joints", str(wf.bushing_joints)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=5, help="interleaved runs (>= 3)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--dense", action="store_true", help="also time the dense collision check")
    add_write_option(parser)
    args = parser.parse_args()
    if args.runs < 3:
        parser.error("--runs must be >= 3 (a median with a spread)")
    with published("bench_commission", write=args.write, runs=f"{args.runs} interleaved runs"):
        _run(args)


def _run(args: argparse.Namespace) -> None:
    """Time the command and the stages, print the tables."""
    stages: dict[str, list[dict[str, float]]] = defaultdict(list)
    decisions: list[str] = []
    with tempfile.TemporaryDirectory() as folder:
        wf = write_world_files(folder, args.seed)
        inputs = wf.inputs()
        counter = iter(range(10**6))

        def cli() -> None:
            out = Path(folder) / f"out{next(counter)}"
            done = subprocess.run([sys.executable, "-m", "bushing_pin", *_cli_args(wf, out)], capture_output=True)
            if done.returncode not in (0, 1):
                raise RuntimeError(done.stderr.decode()[-2000:])

        def staged(key: str, context: Callable[[], contextlib.AbstractContextManager]) -> Callable[[], None]:
            def fn() -> None:
                times: dict[str, float] = defaultdict(float)
                with context(), _stage_clocks(times):
                    decisions.append(commission(inputs).decision)
                stages[key].append(dict(times))

            return fn

        cases = [
            Case("bushing-pin commission (new process, imports included)", cli, 1),
            Case("commission() in process, stages timed", staged("shipped", contextlib.nullcontext), 1),
            Case("the same, reference arithmetic (before)", staged("reference", _reference_arithmetic), 1),
        ]
        if args.dense:
            dense = staged("dense", lambda: mock.patch.object(CollisionChecker, "check_segment", _dense))
            cases.append(Case("the same, dense collision check (before)", dense, 1))
        rows = interleaved(cases, args.runs)
    print("| run | wall time, s: median (range) |")
    print("|---|---:|")
    for row in rows:
        lo, hi = min(row.samples), max(row.samples)
        print(f"| {row.name} | {fmt(row.seconds, lo, hi)} ({lo:.2f}-{hi:.2f}) |")
    keys = list(stages)
    print("\n| stage, s: median (range) | " + " | ".join(keys) + " |")
    print("|---|" + "---:|" * len(keys))
    for label, _, _ in STAGES:
        cells = []
        for key in keys:
            v = np.array([run.get(label, 0.0) for run in stages[key][-args.runs :]])  # the timed runs
            cells.append(f"{np.median(v):.2f} ({v.min():.2f}-{v.max():.2f})")
        print(f"| {label} | " + " | ".join(cells) + " |")
    print(f"\nGoal <= 10 s wall on an idle 2-core machine; decisions {sorted(set(decisions))}")


if __name__ == "__main__":
    main()
