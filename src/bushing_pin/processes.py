"""Worker processes that die with their parent, whatever kills it.

A :class:`concurrent.futures.ProcessPoolExecutor` shuts its workers down when the parent exits
normally, raises or gets Ctrl-C, but a parent killed outright (SIGKILL, the OOM killer) runs no
clean-up: its workers are re-parented and compute on (and keep multiprocessing's resource tracker
alive, which waits for the last of them). :func:`process_pool` starts every worker with
:func:`die_with_parent` before its own initializer:

* on Linux ``prctl(PR_SET_PDEATHSIG, SIGKILL)``: the kernel kills the worker when its parent dies;
  ``getppid()`` is checked right after, for a parent that died before the call took effect;
* everywhere (POSIX) a daemon watchdog thread that ends the worker once its parent's pid is no longer
  its parent's (re-parented), polled every :data:`WATCH_PERIOD` seconds.

The resource tracker reads a pipe that the parent and the workers hold open: it ends by itself once
the last of them is gone. ``PR_SET_PDEATHSIG`` fires when the *thread* that started the worker ends:
create and use the pool in one thread (as a ``with`` block does).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any

#: Seconds between two looks of a worker's watchdog at its parent.
WATCH_PERIOD = 0.5
_PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int, *, pdeathsig: bool = True, period: float = WATCH_PERIOD) -> None:
    """Make this (worker) process end when ``parent_pid`` stops being its parent.

    Args:
        parent_pid: the pid of the process that started this one.
        pdeathsig: also ask the kernel (Linux ``PR_SET_PDEATHSIG``) for SIGKILL at the parent's death;
            ``False`` leaves only the watchdog thread (for tests of it).
        period: the watchdog's polling period (s, > 0).
    """
    if pdeathsig and sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
        except (OSError, AttributeError):  # no libc prctl: the watchdog still runs
            pass
    if os.getppid() != parent_pid:  # the parent died before the kernel knew to tell us
        os._exit(1)
    threading.Thread(target=_watch, args=(parent_pid, period), name="bushing-pin-parent-watchdog", daemon=True).start()


def _watch(parent_pid: int, period: float) -> None:  # pragma: no cover - runs in the worker
    while True:
        time.sleep(period)
        if os.getppid() != parent_pid:
            os._exit(1)  # no clean-up: the results have nobody to go to


def _init(parent_pid: int, initializer: Callable[..., object] | None, initargs: tuple[Any, ...]) -> None:
    die_with_parent(parent_pid)
    if initializer is not None:
        initializer(*initargs)


def process_pool(
    workers: int, initializer: Callable[..., object] | None = None, initargs: tuple[Any, ...] = ()
) -> ProcessPoolExecutor:
    """A ``spawn`` :class:`~concurrent.futures.ProcessPoolExecutor` whose workers die with this process.

    Args:
        workers: worker processes (>= 1).
        initializer: run in each worker after :func:`die_with_parent` (picklable, module level).
        initargs: its arguments (picklable).
    """
    return ProcessPoolExecutor(
        workers, mp_context=get_context("spawn"), initializer=_init, initargs=(os.getpid(), initializer, initargs)
    )
