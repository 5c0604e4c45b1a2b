"""Timing helpers shared by every benchmark script (not a test: nothing asserts times).

Every benchmark measures each method over several *interleaved* runs (method A, B, C, then A, B,
C again, ...), so that a slow spell of a shared machine hits every method alike, and prints for
each method the median time and, for each ratio to the reference, the median and the range
(min-max) of the per-run ratios. Numbers are printed with no more digits than their spread
supports (:func:`spread_digits`).
"""

from __future__ import annotations

import math
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

#: Default number of interleaved runs (the issue asks for at least 5).
RUNS = 7


@dataclass(frozen=True)
class Timing:
    """Wall times of one method over several runs.

    Attributes:
        name: what was timed.
        samples: ``(runs,)`` wall time of one call in each run (s).
        items: units of work per call (configurations, solves, fits).
    """

    name: str
    samples: tuple[float, ...]
    items: int

    @property
    def seconds(self) -> float:
        """Median wall time of one call (s)."""
        return float(np.median(self.samples))

    @property
    def per_item(self) -> float:
        """Median seconds per unit of work."""
        return self.seconds / self.items

    @property
    def per_item_samples(self) -> np.ndarray:
        """``(runs,)`` seconds per unit of work in each run."""
        return np.asarray(self.samples) / self.items

    @property
    def rate(self) -> float:
        """Units of work per second (from the median)."""
        return self.items / self.seconds


@dataclass(frozen=True)
class Case:
    """One method to time: ``fn()`` does ``items`` units of work."""

    name: str
    fn: Callable[[], object]
    items: int


def _clock(fn: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def interleaved(cases: Sequence[Case], runs: int = RUNS, warmup: bool = True) -> list[Timing]:
    """Time every case once per run, cycling through the cases ``runs`` times.

    Args:
        cases: the methods, in print order.
        runs: interleaved runs (>= 1; >= 5 for a spread worth printing).
        warmup: call every case once before timing (imports, caches, JIT-free warm-up).

    Returns:
        One :class:`Timing` per case, in the order of ``cases``.
    """
    if warmup:
        for c in cases:
            c.fn()
    samples: list[list[float]] = [[] for _ in cases]
    for _ in range(runs):
        for k, c in enumerate(cases):
            samples[k].append(_clock(c.fn))
    return [Timing(c.name, tuple(s), c.items) for c, s in zip(cases, samples)]


def measure(name: str, fn: Callable[[], object], items: int, runs: int = RUNS) -> Timing:
    """Time one method alone (``runs`` calls after a warm-up)."""
    return interleaved([Case(name, fn, items)], runs)[0]


def speedup(t: Timing, reference: Timing) -> tuple[float, float, float]:
    """Median, min and max of ``reference / t`` per unit of work.

    Runs are paired (run k of both) when both have the same number of runs, as
    :func:`interleaved` produces; otherwise the range spans every pair.
    """
    a, b = reference.per_item_samples, t.per_item_samples
    r = a / b if len(a) == len(b) else np.divide.outer(a, b).ravel()
    return float(np.median(r)), float(r.min()), float(r.max())


def spread_digits(lo: float, hi: float, value: float) -> int:
    """Decimals that the range ``[lo, hi]`` supports for ``value`` (at least 2 significant digits).

    The last printed digit is the first one the spread does not cover, e.g. 34.4 with a range of
    31-38 prints as 34, 1.02 with a range of 1.01-1.03 as 1.02.
    """
    width = abs(hi - lo)
    mag = abs(value)
    if mag == 0.0 or not math.isfinite(mag):
        return 0
    lead = math.floor(math.log10(mag))  # position of the first significant digit
    if width <= 0.0 or not math.isfinite(width):
        return max(0, 2 - lead)
    return max(0, -math.floor(math.log10(width)), 1 - lead)


def fmt(value: float, lo: float, hi: float) -> str:
    """``value`` with as many decimals as its spread supports."""
    return f"{value:.{spread_digits(lo, hi, value)}f}"


def fmt_ratio(median: float, lo: float, hi: float) -> str:
    """A speed-up as ``median x (lo-hi)``, each with the digits the spread supports."""
    d = spread_digits(lo, hi, median)
    return f"{median:.{d}f}x ({lo:.{d}f}-{hi:.{d}f})"


def fmt_time(t: Timing) -> str:
    """Median time per item with a unit (ns, us, ms, s), digits from the run-to-run spread."""
    per = t.per_item_samples
    med, lo, hi = float(np.median(per)), float(per.min()), float(per.max())
    for k, unit in ((1e-9, "ns"), (1e-6, "us"), (1e-3, "ms")):
        if med < 1e3 * k:
            return f"{fmt(med / k, lo / k, hi / k)} {unit}"
    return f"{fmt(med, lo, hi)} s"


def _rate(t: Timing) -> str:
    """Units of work per second, 3 significant digits (the median's; the spread is in the ratio column)."""
    return f"{float(f'{t.rate:.3g}'):,.0f}"


def table(rows: Sequence[Timing], reference: Timing, unit: str = "configurations", item: str = "item") -> str:
    """Markdown table: median time per item, rate, and the speed-up relative to ``reference``.

    The speed-up column is the median over the runs of ``reference / row`` with its range; ``item`` names the
    unit of work in the time column's header ("configuration", "solve").
    """
    lines = [
        f"| method | time per {item} (median) | {unit}/s | speed-up: median (range) |",
        "|---|---:|---:|---:|",
    ]
    for r in rows:
        ratio = "1 (reference)" if r is reference else fmt_ratio(*speedup(r, reference))
        lines.append(f"| {r.name} | {fmt_time(r)} | {_rate(r)} | {ratio} |")
    return "\n".join(lines)


def machine(runs: int | None = None) -> str:
    """One line naming the machine and the versions a reader needs to compare runs."""
    import pinocchio as pin

    text = (
        f"{platform.machine()}, {_cores()} cores, Python {platform.python_version()}, "
        f"Pinocchio {pin.__version__}, NumPy {np.__version__}"
    )
    return text + (f"; {runs} interleaved runs, median and range of each ratio" if runs else "")


def _cores() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
