"""The reference arithmetic of the simulation's hot paths, kept callable to compare the fast paths with.

The Monte Carlo's trial (:func:`bushing_pin.budget.montecarlo.trial`) runs compiled kernels
(:mod:`bushing_pin.jit`; the modules named ``*_jit``): the identification's chain and Jacobian, the column
pivoting of its identifiability, the hand-eye's simulated sphere scan, ranges and per-profile normal
equations, the cylinder's residual passes, circle fits and Levenberg-Marquardt steps, the profiler's ray
casting and the compliance's segment Jacobians, with vectorised numpy around them. They compute the same
quantities as the code they replaced, in another order of floating-point operations (results agree to
rounding, about 1e-15 relative per evaluation; an iterative fit to its own stopping tolerance; pivots, medians
and accept/reject tests decide the same). Inside :func:`reference` the replaced code runs instead, so that a
test or a benchmark compares the two in one process.
"""

from __future__ import annotations

import contextlib
import contextvars
from collections.abc import Iterator

_REFERENCE: contextvars.ContextVar[bool] = contextvars.ContextVar("bushing_pin_reference_arithmetic", default=False)


def fast() -> bool:
    """Whether the fast kernels run (``False`` inside :func:`reference`)."""
    return not _REFERENCE.get()


@contextlib.contextmanager
def reference() -> Iterator[None]:
    """Context manager: the reference (pre-vectorisation) arithmetic inside, the fast kernels after."""
    token = _REFERENCE.set(True)
    try:
        yield
    finally:
        _REFERENCE.reset(token)
