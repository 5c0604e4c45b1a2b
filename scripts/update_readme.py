"""Regenerate the README's measured and derived blocks from today's code and run (none is typed by hand).

Each block sits between ``<!-- BEGIN name -->`` and ``<!-- END name -->`` in README.md or a page of
docs/ (the documentation site; a block may move between them, every document holding it is updated):

* ``demo-output``: what ``scripts/run`` (``bushing-pin demo``) prints, from a fresh run;
* ``demo-time``: that run's wall time;
* ``bench-NAME``: every benchmark table, copied from ``benchmarks/results/bench_NAME.md`` (``_`` in the file
  name as ``-`` in the block's: ``bench_ik_iterations.md`` fills ``bench-ik-iterations``), which a benchmark
  writes when run with ``--write``; ``--run NAME ...`` (or ``--run all``) re-runs those benchmarks first, with
  their default sizes (the peers' benchmarks from ``scripts/bench``'s environment, which has them);
* ``limits``: the documented range of every bounded option, read from the argument parsers, and the
  limits on files and products of options, read from the modules that enforce them;
* ``checks``: every estimator's self-checks (check, threshold, why), from ``bushing_pin.verdict.markdown_table``.

Run from the repository root: ``.venv/bin/python scripts/update_readme.py [--only limits checks demo bench]
[--run NAME ...]``. ``tests/test_readme.py`` and ``tests/test_site.py`` fail when the ``limits`` (``checks``) block
is stale, ``tests/test_docs.py`` when a ``bench-NAME`` block differs from its results file (the demo's blocks
hold a run's timings).
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
RESULTS = ROOT / "benchmarks" / "results"
#: Benchmarks whose peers are installed only in ``scripts/bench``'s environment (``requirements-bench.lock``).
WITH_PEERS = ("ik", "calibration", "cylinder")


def documents() -> list[Path]:
    """README.md and every page of docs/ (sorted): where the blocks may live."""
    return [README, *sorted((ROOT / "docs").rglob("*.md"))]


def replace_block(text: str, name: str, body: str) -> str:
    """``text`` with the block ``name`` replaced by ``body`` (the markers kept)."""
    pattern = re.compile(rf"(<!-- BEGIN {re.escape(name)} -->)(.*?)(<!-- END {re.escape(name)} -->)", re.S)
    if not pattern.search(text):
        raise SystemExit(f"the document has no block {name!r} (<!-- BEGIN {name} --> ... <!-- END {name} -->)")
    return pattern.sub(lambda m: m.group(1) + body + m.group(3), text, count=1)


def block(text: str, name: str) -> str:
    """The current body of the block ``name``."""
    m = re.search(rf"<!-- BEGIN {re.escape(name)} -->(.*?)<!-- END {re.escape(name)} -->", text, re.S)
    if m is None:
        raise KeyError(name)
    return m.group(1)


# ------------------------------------------------------------------ limits
def _show(value: float | None, unit: str) -> str:
    if value is None:
        return ""
    if unit == "":
        return f"{value:,}" if isinstance(value, int) else f"{value:g}"
    return f"{value:g} {unit}"


def _leaf_parsers(parser: argparse.ArgumentParser, prefix: str = ""):
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs or not all(a.required for a in subs):  # a command that also runs without an action (budget)
        yield prefix.strip(), parser
    if not subs:
        return
    for action in subs:
        for name, child in action.choices.items():
            yield from _leaf_parsers(child, f"{prefix} {name}")


def limits_table() -> str:
    """Markdown: every option whose type states a range, and the limits on files and products."""
    from bushing_pin.budget import sweep as study
    from bushing_pin.calibration.files import csvtable
    from bushing_pin.cli import build_parser
    from bushing_pin.cli import repeatability as rep_cli
    from bushing_pin.cli import scan as scan_cli
    from bushing_pin.dimensions import DIMENSION_RANGES, EFFORT_MAX, POSITION_RANGE, VELOCITY_MAX
    from bushing_pin.io import structured
    from bushing_pin.scan import pcd, ply
    from bushing_pin.scene.hall_yaml import MAX_SCENE_BYTES
    from bushing_pin.viz.player import MAX_FRAMES

    rows = []
    for command, parser in _leaf_parsers(build_parser()):
        for action in parser._actions:
            kind = action.type
            high = getattr(kind, "high", None)
            if high is None or not action.option_strings or action.dest == "seed":  # a seed's range is numpy's
                continue
            low, unit = getattr(kind, "low", None), getattr(kind, "unit", "")
            above = "> " if getattr(kind, "open_low", False) else ""
            span = f"{above}{_show(low, unit) or '-'} .. {_show(high, unit)}"
            rows.append(f"| `{command}` | `{max(action.option_strings, key=len)}` | {span} |")
    rows += [
        f"| `scan` | `--profiles` x `--points-per-profile` | at most {scan_cli.MAX_RAYS:,} rays |",
        f"| `repeatability` | `--samples` x `--iso-cycles` | at most {rep_cli.MAX_ISO_PATH_SAMPLES:,} |",
        f"| `budget sweep` | values per option / points of the grid | at most {study.MAX_VALUES:,} / "
        f"{study.MAX_POINTS:,} |",
        f"| `simulate`, `demo` | animation frames of the page | at most {MAX_FRAMES:,} |",
        f"| `--scene` | scene YAML file | at most {MAX_SCENE_BYTES:,} bytes |",
        f"| `--scene`, `--fixed-joints`, `--artefact` | YAML / JSON file | at most {structured.MAX_YAML_BYTES:,} "
        f"bytes, {structured.MAX_YAML_DEPTH} levels of nesting, {structured.MAX_YAML_ALIASES} aliases, "
        f"{structured.MAX_YAML_NODES:,} values with the aliases expanded, integers of {structured.MAX_INT_DIGITS} "
        "digits; plain tags only |",
        f"| `calibrate fit`, `--joints`, `--held-out`, `--campaign`, `--configurations` | campaign CSV | at most "
        f"{csvtable.MAX_CAMPAIGN_BYTES:,} bytes, {csvtable.MAX_CAMPAIGN_ROWS:,} data rows, "
        f"{csvtable.MAX_CAMPAIGN_COLUMNS:,} columns; cells of magnitude <= {csvtable.ABSURD:g} |",
        f"| `fit`, `calibrate scanner fit` | point cloud (PLY, CSV, PCD) | at most {ply.MAX_CLOUD_BYTES:,} bytes and "
        f"{ply.MAX_CLOUD_POINTS:,} points (a larger cloud is refused, not decimated); PCD COUNT <= "
        f"{pcd.MAX_FIELD_COUNT:,} |",
        "| `--set` | dimensions (m) | "
        + ", ".join(f"{k} {lo:g}..{hi:g}" for k, (lo, hi) in DIMENSION_RANGES.items())
        + " |",
        "| `--set` | joint limits | prismatic positions "
        f"{POSITION_RANGE['prismatic'][0]:g}..{POSITION_RANGE['prismatic'][1]:g} m, "
        f"revolute -pi..pi; velocity (0, {VELOCITY_MAX['prismatic']:g}] m/s or rad/s; "
        f"effort (0, {EFFORT_MAX['prismatic']:g}] N or N m |",
    ]
    head = ["| command | option | allowed (SI; units accepted where the option takes a quantity) |", "|---|---|---|"]
    return "\n" + "\n".join(head + rows) + "\n"


# ------------------------------------------------------------------ demo and benchmark
def demo_run() -> tuple[str, float]:
    """The demo's stdout (the report folder shown as ``report``) and its wall time (s)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "report"
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "bushing_pin", "demo", "--no-progress", "-o", str(out)],
            capture_output=True,
            text=True,
            cwd=ROOT,
            check=False,
        )
        seconds = time.perf_counter() - t0
    if proc.returncode not in (0, 1):
        raise SystemExit(f"the demo failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return proc.stdout.replace(str(out), "report"), seconds


def bench_block_name(path: Path) -> str:
    """The docs block of a results file: ``bench_ik_iterations.md`` -> ``bench-ik-iterations``."""
    return "bench-" + path.stem.removeprefix("bench_").replace("_", "-")


def bench_blocks(folder: Path = RESULTS) -> dict[str, str]:
    """Block name -> body (the file's text between blank lines) of every ``bench_*.md`` in ``folder``."""
    return {
        bench_block_name(p): "\n" + p.read_text(encoding="utf-8").strip("\n") + "\n"
        for p in sorted(folder.glob("bench_*.md"))
    }


def bench_mismatches(docs: list[Path], folder: Path = RESULTS) -> dict[str, list[str]]:
    """What differs between the ``bench-*`` blocks of ``docs`` and the results files of ``folder``.

    Returns:
        ``stale``: blocks whose body is not their file's; ``no file``: blocks without a results file;
        ``not shown``: results files no document shows. All empty when the docs are current.
    """
    files = bench_blocks(folder)
    shown: dict[str, str] = {}
    for doc in docs:
        text = doc.read_text(encoding="utf-8")
        for name in re.findall(r"<!-- BEGIN (bench-[\w-]+) -->", text):
            shown[name] = block(text, name)
    return {
        "stale": sorted(n for n, body in shown.items() if n in files and body != files[n]),
        "no file": sorted(set(shown) - set(files)),
        "not shown": sorted(set(files) - set(shown)),
    }


def benchmarks() -> list[str]:
    """The names of the benchmarks (``benchmarks/bench_NAME.py``)."""
    return sorted(p.stem.removeprefix("bench_") for p in (ROOT / "benchmarks").glob("bench_*.py"))


def run_benchmarks(names: list[str]) -> None:
    """Run each benchmark with ``--write`` and its default sizes (the peers' in ``scripts/bench``'s environment)."""
    for name in benchmarks() if names == ["all"] else names:
        module = f"benchmarks.bench_{name}"
        argv = (
            [str(ROOT / "scripts" / "bench"), "-m", module, "--write"]
            if name in WITH_PEERS
            else [sys.executable, "-m", module, "--write"]
        )
        print("running " + " ".join(argv), file=sys.stderr)
        subprocess.run(argv, cwd=ROOT, check=True)


def checks_table() -> str:
    """Markdown: every estimator's self-checks (check, threshold, why), from :mod:`bushing_pin.verdict`."""
    from bushing_pin.verdict import markdown_table

    return "\n" + markdown_table() + "\n"


BLOCKS = ("limits", "checks", "demo", "bench")


def main(argv: list[str] | None = None) -> None:
    """Regenerate the derived blocks (all, or those named by ``--only``) wherever they are."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", nargs="+", choices=BLOCKS, default=BLOCKS)
    p.add_argument(
        "--run",
        nargs="+",
        default=[],
        choices=[*benchmarks(), "all"],
        metavar="NAME",
        help="re-run these benchmarks (or all) with --write before filling the bench blocks (default: none)",
    )
    args = p.parse_args(argv)
    bodies: dict[str, str] = {}
    if "limits" in args.only:
        bodies["limits"] = limits_table()
    if "checks" in args.only:
        bodies["checks"] = checks_table()
    if "demo" in args.only:
        out, seconds = demo_run()
        bodies["demo-output"] = "\n```\n" + out.rstrip("\n") + "\n```\n"
        bodies["demo-time"] = f"{seconds:.0f} s"
    if "bench" in args.only:
        run_benchmarks(args.run)
        bodies.update(bench_blocks())
    from bushing_pin.io import atomic_write_text

    found = dict.fromkeys(bodies, 0)
    for path in documents():
        text = path.read_text(encoding="utf-8")
        new = text
        for name, body in bodies.items():
            if f"<!-- BEGIN {name} -->" in new:
                new = replace_block(new, name, body)
                found[name] += 1
        if new != text:
            atomic_write_text(path, new)
            print(f"updated {path.relative_to(ROOT)}")
    missing = [name for name, n in found.items() if n == 0]
    if missing:
        raise SystemExit(
            f"no document holds the block(s) {', '.join(missing)} (<!-- BEGIN name --> ... <!-- END name -->)"
        )


if __name__ == "__main__":
    main()
