"""The uncertainty budget against end-to-end Monte Carlo commissionings, and what the trials cost.

Three parts (nothing here is asserted in tests; the tests run 40-60 trials):

0. **one trial, before and after** (``--against REV``, default ``HEAD``): the committed package of ``REV``
   (``git archive`` into a temporary folder; the index and the work tree are not touched), the work tree with
   the cylinder fit's full search forced (``full_search=True``: the path before the hinted one), the work tree
   in its reference arithmetic (``trial(..., reference=True)``: the loops before the fast kernels,
   :mod:`bushing_pin.fastpath`), and the work tree, each in its own process (the same package name),
   interleaved runs of ``--trial-runs`` trials on one core, the same seeds; ratios with their range
   (:mod:`benchmarks._timing`). ``REV``'s estimators may differ
   (its trials need not equal the work tree's bit for bit), so what is compared is what the Monte Carlo
   reports: each variant's coverage and standard-deviation ratios against the work tree's pooled prediction,
   and whether they agree with the work tree's within three sampling errors (coverage:
   ``sqrt(2 * 0.95 * 0.05 / n)``; a ratio: ``ratio * sqrt(2 / (2 (n - 1)))``, two independent estimates),
   and the largest difference of the same seeds' hook errors from the work tree's;
1. **speed**: the same trials in one process (what a user would write: a loop) and over a
   :class:`concurrent.futures.ProcessPoolExecutor` of every core (``bushing_pin.budget.monte_carlo``),
   interleaved runs (:mod:`benchmarks._timing`), ratios with their range;
2. **validation**: ``--trials`` (default 10,000) trials over every core, the wall time and the rate, and the
   prediction of the seed-0 commissioning's budget against them: the share of trials inside each hook's
   predicted 95 % region (target 95 +- 1 %) and the standard deviations along the predicted principal axes
   (target within 10 %), per station and hook. ``--save FILE.npz`` keeps the trials' errors.

Run from the repository root: ``.venv/bin/python -m benchmarks.bench_budget [--trials N] [--profiler-noise M]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from tqdm import tqdm

from benchmarks._results import Results, add_write_option, published
from benchmarks._timing import Case, Timing, interleaved, table
from bushing_pin.budget import (
    CommissioningSettings,
    MonteCarloRun,
    budget_of,
    monte_carlo,
    pooled_budget,
    prepare,
    simulate_commissioning,
    validate_budget,
    world_sources,
)
from bushing_pin.model import Manipulator


def speed(settings: CommissioningSettings, trials: int, runs: int) -> str:
    """Interleaved runs of ``trials`` trials: one process against the pool of every core."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    cases = [
        Case("one process (a loop)", lambda: monte_carlo(trials, settings, workers=1), trials),
        Case(f"ProcessPoolExecutor, {cores} processes", lambda: monte_carlo(trials, settings, workers=cores), trials),
    ]
    rows = interleaved(cases, runs=runs, warmup=False)
    return table(rows, rows[0], unit="trials", item="trial")


_TRIALS = """
import functools, sys, time
import numpy as np
from bushing_pin.budget import prepare
from bushing_pin.budget.montecarlo import trial
from bushing_pin.model import Manipulator
if sys.argv[3] == "full":  # the cylinder fit's full search, as before its hinted path
    from bushing_pin.scan.cylinder import fit_cylinder
    localise_module = sys.modules["bushing_pin.scan.localise"]
    localise_module.fit_cylinder = functools.partial(fit_cylinder, full_search=True)
kw = {"reference": True} if sys.argv[3] == "reference" else {}  # the arithmetic before the fast kernels
p = prepare(Manipulator.from_urdf())
trial(p, 999, **kw)  # warm: imports, caches
n, first = int(sys.argv[1]), int(sys.argv[2])
t = time.perf_counter()
from bushing_pin.errors import BushingPinError
out = []
for s in range(first, first + n):
    try:
        out.append(trial(p, s, **kw))
    except BushingPinError:  # a world this revision cannot commission: NaN, dropped from every variant
        out.append(None)
shape = next(e.shape for e in out if e is not None)
e = np.array([np.full(shape, np.nan) if x is None else x for x in out])
print(time.perf_counter() - t)
np.save(sys.argv[4], e)
"""


def _agreement(expected, errors: dict[str, np.ndarray]) -> str:
    """Each variant's coverage and std ratios against ``expected``; agreement with the last within 3 sampling errors."""
    runs = {k: validate_budget(expected, MonteCarloRun(np.arange(len(e)), e, (), 0.0, 1)) for k, e in errors.items()}
    ref_name = list(runs)[-1]
    ref = runs[ref_name]
    last = errors[ref_name]
    lines = [
        f"{'variant':34s} {'worst |cov - 95 %|':>19s} {'RMS std ratio':>14s} {'agrees with ' + ref_name:>30s} "
        f"{'max |e - e_last| (m)':>21s}"
    ]
    for name, v in runs.items():
        n = v.n
        ok = True
        ratios = []
        for st, hooks in v.checks.items():
            for h, c in hooks.items():
                r = ref.checks[st][h]
                ok &= abs(c.coverage - r.coverage) <= 3 * np.sqrt(2 * 0.95 * 0.05 / n)
                ok &= bool(np.all(np.abs(c.std_ratio - r.std_ratio) <= 3 * r.std_ratio * np.sqrt(1.0 / (n - 1))))
                ratios.append(c.std_ratio)
        rms = float(np.sqrt(np.mean(np.square(ratios))))
        same = float(np.max(np.abs(errors[name] - last))) if errors[name].shape == last.shape else float("nan")
        lines.append(f"{name:34s} {100 * v.worst()[0]:18.2f}% {rms:14.3f} {'yes' if ok else 'NO':>30s} {same:21.2e}")
    return "\n".join(lines) + f"\n({n} trials each, same seeds)"


def trial_against(rev: str, trials: int, runs: int, expected) -> str:
    """One trial of ``rev``'s package against the work tree's (part 0 of the module docstring)."""
    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(
            ["git", "-C", str(root), "archive", rev, "src", "urdf", "xacro"], capture_output=True, check=True
        )
        subprocess.run(["tar", "-x", "-C", tmp], input=archive.stdout, check=True)
        trees = {
            f"{rev} (before)": (Path(tmp) / "src", "as is"),
            "work tree, full cylinder search": (root / "src", "full"),
            "work tree, reference arithmetic": (root / "src", "reference"),
            "work tree (after)": (root / "src", "as is"),
        }
        samples: dict[str, list[float]] = {k: [] for k in trees}
        errors: dict[str, list[np.ndarray]] = {k: [] for k in trees}
        for k in range(runs):
            for i, (name, (src, mode)) in enumerate(trees.items()):
                env = {**os.environ, "PYTHONPATH": str(src), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
                out_file = Path(tmp) / f"errors_{i}_{k}.npy"
                out = subprocess.run(
                    [sys.executable, "-c", _TRIALS, str(trials), str(1000 + k * trials), mode, str(out_file)],
                    capture_output=True,
                    text=True,
                    check=True,
                    env=env,
                    cwd=tmp,
                ).stdout.split()
                samples[name].append(float(out[0]))
                errors[name].append(np.load(out_file))
    rows = [Timing(name, tuple(v), trials) for name, v in samples.items()]
    every = {k: np.concatenate(v) for k, v in errors.items()}
    ok = np.logical_and.reduce([np.isfinite(e).all(axis=(1, 2, 3)) for e in every.values()])
    dropped = f"\n{int((~ok).sum())} seeds failed in some variant, dropped from all" if not ok.all() else ""
    agree = _agreement(expected, {k: e[ok] for k, e in every.items()}) + dropped
    return table(rows, rows[0], unit="trials", item="trial") + "\n\n" + _fenced(agree)


def main(argv: list[str] | None = None) -> int:
    """Print the speed table and the validation of ``--trials`` trials."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trials", type=int, default=10_000, help="Monte Carlo trials of the validation (default 10000)")
    p.add_argument("--profiler-noise", type=float, default=5e-4, help="profiler range noise, 1 sigma (m)")
    p.add_argument("--speed-trials", type=int, default=60, help="trials per speed run (default 60; 0: no speed part)")
    p.add_argument("--runs", type=int, default=3, help="interleaved speed runs (default 3)")
    p.add_argument("--against", default="HEAD", help="git revision whose trial to compare with (default HEAD)")
    p.add_argument("--trial-runs", type=int, default=5, help="interleaved runs of part 0 (default 5; 0: skip)")
    p.add_argument("--trial-trials", type=int, default=20, help="trials per run of part 0 (default 20)")
    p.add_argument("--worlds", type=int, default=32, help="commissionings pooled into the prediction (default 32)")
    p.add_argument("--tight", type=float, default=1.5e-4, help="a tight clearance to compare p_hit at (m)")
    p.add_argument("--save", default=None, help="write the trials' errors (m) to this .npz")
    p.add_argument("--load", default=None, help="validate the trials of this .npz (from --save) instead of running")
    add_write_option(p)
    args = p.parse_args(argv)
    runs = f"{args.trials:,} validation trials"
    if args.speed_trials:
        runs += f"; speed: {args.runs} interleaved runs of {args.speed_trials} trials"
    if args.trial_runs:
        runs += f"; one trial: {args.trial_runs} interleaved runs of {args.trial_trials} trials"
    with published("bench_budget", write=args.write, runs=runs, argv=argv) as res:
        return _run(args, res)


def _fenced(text: str) -> str:
    """A fixed-width table as a Markdown code block."""
    return f"```text\n{text}\n```"


def _run(args: argparse.Namespace, res: Results) -> int:
    """The parts of :func:`main`, printed (the validation into its own results section)."""
    settings = CommissioningSettings(profiler_sigma=args.profiler_noise)
    prepared = prepare(Manipulator.from_urdf(), settings)
    c, _ = simulate_commissioning(prepared, 0)
    budget = budget_of(c)  # seed 0's commissioning: its decision
    sets = world_sources(prepared, range(args.worlds))  # what new worlds should scatter like
    expected = pooled_budget(sets, budget.clearance)
    if args.trial_runs:
        print(f"\nOne trial on one core: {args.against} against the work tree, {args.trial_trials} trials per run:\n")
        print(trial_against(args.against, args.trial_trials, args.trial_runs, expected))
    if args.speed_trials:
        print(f"\nSpeed: {args.speed_trials} trials per run, {args.runs} interleaved runs:\n")
        print(speed(settings, args.speed_trials, args.runs))
    if not args.trials and not args.load:
        return 0
    if args.load:
        with np.load(args.load) as f:
            run = MonteCarloRun(f["seeds"], f["errors"], (), float(f["seconds"]), int(f["workers"]))
            failed = int(f["failed"])
    else:
        with tqdm(total=args.trials, desc="Monte Carlo", unit="trial", file=sys.stderr, mininterval=10) as bar:
            run = monte_carlo(args.trials, settings, progress=bar.update)
        failed = len(run.failures)
        for seed, why in run.failures:
            print(f"trial {seed} failed: {why}")
    if args.save:
        np.savez_compressed(
            args.save, seeds=run.seeds, errors=run.errors, seconds=run.seconds, workers=run.workers, failed=failed
        )
    wall = run.seconds
    res.section("validation")
    v = validate_budget(expected, run)
    cov, std = v.worst()
    print(
        f"Validation: {v.n:,} trials ({failed} failed), profiler noise {args.profiler_noise * 1e3:g} mm, "
        f"{run.workers} processes: {wall:.0f} s wall ({v.n / wall:.2f} trials/s, {wall / v.n * 1e3:.0f} ms per trial)"
    )
    print(f"\nworst |coverage - 95 %| = {100 * cov:.2f} %, worst |std ratio - 1| = {100 * std:.1f} %:\n")
    print(_fenced(v.table()) + "\n")
    tight = pooled_budget(sets, args.tight)
    hits = validate_budget(tight, run).p_hit
    for hook, p_hit in tight.p_hit.items():
        se = np.sqrt(p_hit * (1 - p_hit) / v.n)
        print(
            f"- p_hit within {args.tight * 1e3:g} mm, {hook}: predicted {100 * p_hit:.2f} %, trials "
            f"{100 * hits[hook]:.2f} % (+- {100 * se:.2f} % standard error of {v.n} trials)"
        )
    print(f"\nThe prediction, pooled over the commissionings of seeds 0-{args.worlds - 1}:\n")
    print(_fenced(expected.table()))
    print(f"\nSeed 0's commissioning (its decision):\n\n{_fenced(budget.table())}\n")
    print(budget.line())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
