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
kernel. A kernel may call another kernel of the same module (compiled with it, as numba calls one jitted
function from another; only the same module, because numba's cache notices a change of the caller's source
file only). Inside :func:`bushing_pin.fastpath.reference` callers run their numpy reference instead.

While numba compiles or loads machine code (its global compiler lock is held), SIGINT, SIGTERM and SIGHUP are
held and delivered when it is done: a Python signal handler that raises inside one of LLVM's callbacks
is "ignored" by ctypes and can crash the process (exit -11) instead of interrupting it.
"""

from __future__ import annotations

import functools
import signal
import threading
import types
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

#: The signals a command unwinds on (:func:`bushing_pin.cli.install_signal_handlers`).
_HELD = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))


class _SignalsHeld:
    """Nested sections of the main thread during which the :data:`_HELD` signals wait (module docstring)."""

    def __init__(self) -> None:
        self.depth = 0
        self.saved: dict[int, Any] = {}
        self.pending: list[int] = []

    def _hold(self, signum: int, _frame: object) -> None:
        self.pending.append(signum)

    def enter(self) -> None:
        """Start holding (outermost section): the current handlers are kept to be restored."""
        if threading.current_thread() is not threading.main_thread():
            return
        self.depth += 1
        if self.depth == 1:  # handlers installed from C (getsignal: None) cannot be restored: left alone
            self.saved = {s: h for s in _HELD if (h := signal.getsignal(s)) is not None}
            for s in self.saved:
                signal.signal(s, self._hold)

    def exit(self) -> None:
        """End a section; the outermost restores the handlers and delivers the first signal held."""
        if threading.current_thread() is not threading.main_thread() or self.depth == 0:
            return
        self.depth -= 1
        if self.depth == 0:
            for s, h in self.saved.items():
                signal.signal(s, h)
            pending, self.pending = self.pending, []
            if pending:
                signal.raise_signal(pending[0])


_SIGNALS = _SignalsHeld()


@functools.cache
def _numba() -> Any:
    """numba, imported once, with the compiler lock's sections holding signals."""
    _SIGNALS.enter()
    try:
        import numba
        import numba.core.event as event

        class _Held(event.Listener):
            def on_start(self, _event: Any) -> None:
                _SIGNALS.enter()

            def on_end(self, _event: Any) -> None:
                _SIGNALS.exit()

        event.register("numba:compiler_lock", _Held())
    finally:
        _SIGNALS.exit()
    return numba


def kernel(fn: F) -> F:
    """Decorator: ``fn`` compiled by ``numba.njit(cache=True)`` at its first call.

    Args:
        fn: a function numba's ``nopython`` mode accepts (numpy arrays, scalars, loops, calls of other kernels).

    Returns:
        A callable with ``fn``'s signature; ``.py_func`` is the uncompiled ``fn``.
    """
    compiled: list[Any] = []

    def dispatcher() -> Any:
        """The numba dispatcher of ``fn``, the kernels it calls resolved to theirs (built once)."""
        if not compiled:
            numba = _numba()
            names = fn.__code__.co_names
            calls = {n: v for n in names if (v := fn.__globals__.get(n)) is not None and hasattr(v, "_dispatcher")}
            target: Callable[..., Any] = fn
            if calls:  # numba compiles a call of a dispatcher, not of this wrapper: the same code on patched globals
                scope = {**fn.__globals__, **{n: v._dispatcher() for n, v in calls.items()}}
                target = types.FunctionType(fn.__code__, scope, fn.__name__, fn.__defaults__, fn.__closure__)
                target.__qualname__, target.__module__ = fn.__qualname__, fn.__module__
            compiled.append(numba.njit(cache=True, nogil=True, error_model="numpy")(target))
        return compiled[0]

    @functools.wraps(fn)
    def call(*args: Any) -> Any:
        return (compiled[0] if compiled else dispatcher())(*args)

    call.py_func = fn  # type: ignore[attr-defined]
    call._dispatcher = dispatcher  # type: ignore[attr-defined]
    return call  # type: ignore[return-value]
