"""Discrete decisions that the last digits of floating point cannot flip.

The same seed must give the same answer on any CPU. Floating-point sums are not associative, so
BLAS libraries that pick different kernels for different CPUs (OpenBLAS's Haswell, Sandybridge or
Prescott kernels, MKL's code paths) give results that differ in their last digits, about
``1e-16`` relative per operation and ``1e-13`` after a few thousand. A continuous result moves by
as much; a *discrete* decision can jump: an arg-max over candidates that are equal in exact
arithmetic (symmetric stations, symmetric poses) picks whichever the rounding favours, and
everything after it differs by the full effect of the other choice.

:func:`argbest` is the one arg-max / arg-min of the package for such choices: every value within
``rtol`` (relative, default ``1e-9``: four orders above the rounding of the sums it ranks and far
below any difference that matters to a design criterion) of the best counts as a tie, and ties go
to the lowest index, a key that does not depend on rounding. A threshold that decides membership
of a set (grazing rays, outliers) needs no such band: a value lands within rounding of the edge
with probability of order ``1e-13``; what it needs is inputs that no earlier tie has moved.
"""

from __future__ import annotations

import numpy as np

#: Relative band within which two criterion values are the same choice.
TIE_RTOL = 1e-9


def argbest(values: np.ndarray | list[float], *, maximise: bool = True, rtol: float = TIE_RTOL) -> int:
    """Index of the best finite value; values within ``rtol`` of it are ties and go to the lowest index.

    Args:
        values: ``(C,)`` criterion values (``-inf`` / ``nan`` for excluded candidates when maximising,
            ``+inf`` / ``nan`` when minimising).
        maximise: the largest value is best (else the smallest).
        rtol: the tie band, relative to ``max(|best|, 1)``.

    Returns:
        The lowest index ``k`` with ``values[k]`` within the band of the best (with no finite value,
        the first best as :func:`numpy.argmax` would choose it).

    Raises:
        ValueError: ``values`` is empty.
    """
    v = np.asarray(values, dtype=float).ravel()
    if not len(v):
        raise ValueError("argbest: no value to choose from")
    s = v if maximise else -v
    ok = np.isfinite(v)
    if not ok.any():  # as NumPy's arg-max: the first largest (an infinity), else the first value
        return int(np.argmax(np.where(np.isnan(s), -np.inf, s)))
    best = float(np.max(s[ok]))
    band = rtol * max(abs(best), 1.0)
    return int(np.flatnonzero(ok & (s >= best - band))[0])


__all__ = ["TIE_RTOL", "argbest"]
