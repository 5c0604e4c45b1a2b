"""Benchmark tables as files: what a benchmark prints, kept in ``benchmarks/results/`` for the docs.

A benchmark runs its body inside :func:`published`: everything it prints still goes to the terminal and,
with ``--write``, also to ``benchmarks/results/<name>.md`` (written atomically when the run ends, so a run
that fails leaves the previous file), after a header line naming the command, the machine, the versions,
the number of runs and the date. :meth:`Results.section` starts a further file ``<name>_<part>.md`` (one
file per table the docs show in its own place; a section with nothing printed under its header is not
written, e.g. a part a flag skipped). ``scripts/update_readme.py --only bench`` copies every file into the
docs block ``bench-<name without bench_, _ as ->`` (``bench_ik_iterations.md`` ->
``<!-- BEGIN bench-ik-iterations -->``); ``tests/test_docs.py`` checks that every block equals its file.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import io
import re
import shlex
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

from benchmarks._timing import machine
from bushing_pin.io import atomic_write_text

#: Where the tables live (one Markdown file per table).
RESULTS = Path(__file__).resolve().parent / "results"


def interleaved_runs(runs: int) -> str:
    """The header's ``runs`` of a benchmark whose ratios are medians of interleaved runs."""
    return f"{runs} interleaved runs, median and range of each ratio"


def add_write_option(parser: argparse.ArgumentParser) -> None:
    """``--write``: also write the printed tables to ``benchmarks/results/``."""
    parser.add_argument(
        "--write", action="store_true", help="also write the tables to benchmarks/results/ (the docs' source)"
    )


def command_line(module: str, argv: Sequence[str] | None) -> str:
    """``python -m <module> <args>`` as run (``--write`` left out: it changes no number)."""
    args = [a for a in (sys.argv[1:] if argv is None else argv) if a != "--write"]
    return " ".join(["python -m", module, *(shlex.quote(a) for a in args)])


def versions(distributions: Sequence[str]) -> str:
    """``name version`` of each installed distribution, ``name not installed`` otherwise."""
    out = []
    for d in distributions:
        try:
            out.append(f"{d} {metadata.version(d)}")
        except metadata.PackageNotFoundError:
            out.append(f"{d} not installed")
    return ", ".join(out)


def header(command: str, runs: str, peers: Sequence[str] = ()) -> str:
    """The first line of every results file: command, machine and versions, runs, date (UTC)."""
    today = datetime.datetime.now(datetime.timezone.utc).date().isoformat()
    peer = f", {versions(peers)}" if peers else ""
    return f"`{command}` ({machine()}{peer}; {runs}; {today}):"


class _Tee(io.TextIOBase):
    """A text stream writing to the terminal and to the current section's buffer."""

    def __init__(self, terminal, owner: Results) -> None:
        self._terminal = terminal
        self._owner = owner

    def write(self, s: str) -> int:
        self._terminal.write(s)
        self._owner.current.write(s)
        return len(s)

    def flush(self) -> None:
        self._terminal.flush()


@dataclass
class Results:
    """The printed text of one benchmark run, by section (file stem -> text)."""

    name: str
    head: str
    sections: dict[str, io.StringIO] = field(default_factory=dict)
    current: io.StringIO = field(default_factory=io.StringIO)

    def section(self, part: str) -> None:
        """What is printed from now on goes to ``<name>_<part>.md`` (printed after a header line of its own)."""
        self.current = io.StringIO()
        self.sections[f"{self.name}_{part}"] = self.current
        print(f"\n{self.head}\n")

    def texts(self) -> dict[str, str]:
        """File stem -> the section's Markdown (header line first, one final newline); empty sections left out."""
        out = {
            stem: re.sub(r"\n{3,}", "\n\n", buf.getvalue().strip("\n")) + "\n" for stem, buf in self.sections.items()
        }
        return {stem: text for stem, text in out.items() if text.strip() != self.head}


@contextlib.contextmanager
def published(
    name: str,
    *,
    write: bool,
    runs: str,
    peers: Sequence[str] = (),
    argv: Sequence[str] | None = None,
    folder: Path = RESULTS,
) -> Iterator[Results]:
    """Print the header, tee stdout into sections and, with ``write``, write each to ``folder/<stem>.md``.

    Args:
        name: the benchmark (``bench_fk``), the stem of its first file.
        write: write the files (atomically, when the body has run without an exception).
        runs: how many runs, trials or clouds, as the header states it ("5 interleaved runs").
        peers: distributions whose versions the header names (the benchmark's peers).
        argv: the arguments the benchmark parsed (``None``: ``sys.argv[1:]``).
        folder: where the files go.
    """
    res = Results(name, header(command_line(f"benchmarks.{name}", argv), runs, peers))
    res.sections[name] = res.current
    res.current.write(res.head + "\n\n")
    sys.stdout.write(res.head + "\n\n")
    tee = _Tee(sys.stdout, res)
    with contextlib.redirect_stdout(tee):
        yield res
    if write:
        folder.mkdir(parents=True, exist_ok=True)
        for stem, text in res.texts().items():
            atomic_write_text(folder / f"{stem}.md", text)
            print(f"wrote {(folder / f'{stem}.md').relative_to(folder.parent.parent)}", file=sys.stderr)
