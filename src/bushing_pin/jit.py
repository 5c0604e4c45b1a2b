"""Compiled kernels: the Monte Carlo trial's innermost loops, compiled by numba on first use.

A function decorated with :func:`kernel` is plain Python until it is first called; then numba compiles it
(``nopython`` mode, no ``fastmath``: every floating-point operation happens in the order the source says, so
the answer does not depend on the CPU's vector width) and keeps the machine code in numba's on-disk cache
(``__pycache__`` beside the source, or numba's user-wide cache directory when that is not writable). Later
processes, such as the workers of a Monte Carlo pool, load it from there in milliseconds instead of
compiling again.

Why numba (a dependency): the trial's remaining cost is not arithmetic but the overhead of hundreds of small
array operations per fit evaluation (a 7-joint chain over a few dozen configurations, a 9x9 normal-equation
build over a few hundred profiles). A loop compiled once does each in one pass without temporaries; the
alternatives (a C extension, Cython) need a compiler on every user's machine.

Importing this module does not import numba: the command line stays quick for commands that never reach a
kernel. Inside :func:`bushing_pin.fastpath.reference` callers run their numpy reference instead.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])


def kernel(fn: F) -> F:
    """Decorator: ``fn`` compiled by ``numba.njit(cache=True)`` at its first call.

    Args:
        fn: a function numba's ``nopython`` mode accepts (numpy arrays, scalars, loops).

    Returns:
        A callable with ``fn``'s signature; ``.py_func`` is the uncompiled ``fn``.
    """
    compiled: list[Callable[..., Any]] = []

    @functools.wraps(fn)
    def call(*args: Any) -> Any:
        if not compiled:
            import numba

            compiled.append(numba.njit(cache=True, nogil=True, error_model="numpy")(fn))
        return compiled[0](*args)

    call.py_func = fn  # type: ignore[attr-defined]
    return call  # type: ignore[return-value]
