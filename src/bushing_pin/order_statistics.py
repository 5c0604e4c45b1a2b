"""Order statistics equal to NumPy's, bit for bit, from one partition (the fits' robust scales).

``np.median`` and ``np.quantile`` sort or partition more than once and carry bookkeeping that costs more
than the selection itself on the few thousand residuals of a fit; these return exactly their values
(the same elements, the same interpolation arithmetic) and fall back to NumPy on non-finite input.
"""

from __future__ import annotations

import numpy as np


def partition_median(z: np.ndarray) -> float:
    """``np.median`` of a 1-D ``z`` (the same value, bit for bit), from one partition when ``z`` is finite.

    ``np.median``'s own bookkeeping costs more than the partition on the few thousand points of a fit.
    """
    if not np.isfinite(z).all():
        return float(np.median(z))
    n = z.size
    h = n // 2
    if n % 2:
        return float(np.partition(z, h)[h])
    part = np.partition(z, [h - 1, h])
    return float((part[h - 1] + part[h]) / 2.0)


def partition_quantile(z: np.ndarray, q: float) -> np.ndarray | float:
    """``np.quantile(z, q, axis=-1)`` (linear interpolation), bit for bit, from one partition when ``z`` is finite.

    Args:
        z: ``(..., n)`` values, ``n >= 1``.
        q: the quantile in ``[0, 1]``.

    Returns:
        ``(...)`` the quantiles along the last axis (a float for 1-D ``z``).
    """
    if not np.isfinite(z).all():
        out = np.quantile(z, q, axis=-1)
        return float(out) if z.ndim == 1 else out
    n = z.shape[-1]
    virtual = (n - 1) * q
    lo = int(np.floor(virtual))
    hi = min(lo + 1, n - 1)
    gamma = virtual - lo
    part = np.partition(z, [lo, hi] if hi != lo else lo, axis=-1)
    a, b = part[..., lo], part[..., hi]
    diff = b - a
    out = b - diff * (1.0 - gamma) if gamma >= 0.5 else a + diff * gamma
    return float(out) if z.ndim == 1 else out
