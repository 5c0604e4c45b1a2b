"""Start-up time of the command line against ``python -c "import pinocchio"``.

Every command is a fresh process (what a user waits for at the prompt). The reference is the
interpreter importing Pinocchio and nothing else: the floor of any command that touches the model.
Issue 16 asks for ``bushing-pin fk`` and ``--help`` within 3x of it. The rows:

* ``import pinocchio``: the reference;
* ``signal handlers installed``: ``import bushing_pin.cli`` and the handlers (Ctrl-C before this point
  is Python's own start-up; after it, one line and exit status 130);
* ``--help``, ``fk --help``, ``fk`` (a microsecond computation), ``info``: the lazy CLI;
* ``every subcommand imported``: what each command paid before the subcommands were imported lazily.

Run: ``.venv/bin/python -m benchmarks.bench_startup [--runs 9]``. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

import numpy as np

from benchmarks._results import add_write_option, published
from benchmarks._timing import Case, fmt, interleaved


def _cli(*words: str) -> list[str]:
    return [sys.executable, "-m", "bushing_pin", *words]


COMMANDS: tuple[tuple[str, list[str]], ...] = (
    ('python -c "import pinocchio"', [sys.executable, "-c", "import pinocchio"]),
    (
        "signal handlers installed (import bushing_pin.cli)",
        [sys.executable, "-c", "import bushing_pin.cli as c; c.install_signal_handlers()"],
    ),
    ("bushing-pin --help", _cli("--help")),
    ("bushing-pin fk --help", _cli("fk", "--help")),
    ("bushing-pin fk 0 0.5 0.2 0 0.3 1.0 0.2", _cli("fk", "0", "0.5", "0.2", "0", "0.3", "1.0", "0.2")),
    ("bushing-pin info", _cli("info")),
    (
        "every subcommand imported (the CLI before issue 16)",
        [sys.executable, "-c", "import bushing_pin.cli as c; c.build_parser()"],
    ),
)


def _run(argv: list[str]) -> None:
    proc = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed: {proc.stderr.decode()[-500:]}")


def main(argv: list[str] | None = None) -> str:
    """Time every command (interleaved runs) and return the Markdown table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=9, help="interleaved runs (default 9)")
    add_write_option(p)
    args = p.parse_args(argv)
    runs = f"{args.runs} interleaved runs, median and range of each ratio; each a fresh process"
    with published("bench_startup", write=args.write, runs=runs, argv=argv):
        return _table(args)


def _table(args: argparse.Namespace) -> str:
    """The table of every command's wall time against ``import pinocchio``."""
    timings = interleaved([Case(name, lambda a=cmd: _run(a), 1) for name, cmd in COMMANDS], runs=args.runs)
    ref = np.asarray(timings[0].samples)
    lines = [
        "| command | wall time (median) | range | x import pinocchio: median (range) |",
        "|---|---:|---:|---:|",
    ]
    for t in timings:
        s = np.asarray(t.samples)
        r = s / ref
        ratio = (
            "1 (reference)"
            if t is timings[0]
            else f"{fmt(np.median(r), r.min(), r.max())}x ({r.min():.2f}-{r.max():.2f})"
        )
        lines.append(
            f"| {t.name} | {np.median(s) * 1e3:.0f} ms | {s.min() * 1e3:.0f}-{s.max() * 1e3:.0f} ms | {ratio} |"
        )
    text = "\n".join(lines)
    print(text)
    return text


if __name__ == "__main__":
    main()
