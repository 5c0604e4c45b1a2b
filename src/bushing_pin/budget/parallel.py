"""Where batches of seeds run: this process, a local process pool, or a Dask distributed cluster.

The Monte Carlo (:func:`~bushing_pin.budget.montecarlo.monte_carlo`) and the design study
(:func:`~bushing_pin.budget.study.sweep`) cut their work into tasks (a batch of seeds, a design point) and
hand them to :func:`run_tasks`:

* ``executor=None``, ``workers=1``: in this process, in order;
* ``executor=None``, ``workers > 1`` (the default: every core): a ``spawn`` process pool whose workers die
  with this process (:func:`bushing_pin.processes.process_pool`);
* ``executor=`` a :class:`dask.distributed.Client` (or anything with ``submit(fn, *args)`` returning futures
  with ``result()``, e.g. a :class:`concurrent.futures.Executor`): the tasks go to its workers;
* :func:`dask_client` connects to a scheduler by address (``bushing-pin budget --scheduler tcp://host:8786``).

Every task is a pure function of its arguments (a trial draws everything from its seed), and the results
are put back in task order, whatever order they come back in: a cluster run gives exactly the numbers of a
local run with the same seeds. A worker compiles the settings once and keeps them (:func:`cached`) for the
next tasks; the cache is per thread, since a Dask worker may run several tasks at once in one process and
the compiled models hold Pinocchio data that a computation writes into.

Dask is optional (``pip install "bushing-pin[cluster]"``); nothing here imports it unless asked to.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Hashable, Sequence
from concurrent.futures import as_completed
from typing import Any, TypeVar

from bushing_pin.errors import InvalidParameter
from bushing_pin.processes import process_pool

T = TypeVar("T")
_LOCAL = threading.local()


def cached(key: Hashable, build: Callable[[], T]) -> T:
    """``build()`` once per thread and ``key`` (the last 4 keys kept): what a worker compiles once."""
    store: dict[Hashable, Any] = getattr(_LOCAL, "store", None) or {}
    _LOCAL.store = store
    if key not in store:
        if len(store) >= 4:
            store.pop(next(iter(store)))
        store[key] = build()
    return store[key]


def is_dask(executor: object) -> bool:
    """True for a :class:`dask.distributed.Client` (checked without importing Dask)."""
    return type(executor).__module__.startswith("distributed") and hasattr(executor, "gather")


def dask_client(address: str) -> Any:
    """A :class:`dask.distributed.Client` connected to the scheduler at ``address`` (``tcp://host:8786``).

    Raises:
        InvalidParameter: Dask is not installed, or no scheduler answers at ``address`` within 10 s.
    """
    try:
        from distributed import Client
    except ImportError:
        raise InvalidParameter(
            f"--scheduler {address[:60]!r} needs Dask: pip install 'bushing-pin[cluster]' (dask[distributed])"
        ) from None
    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise InvalidParameter(
            f"no Dask scheduler answers at {address[:60]!r} (expected tcp://HOST:PORT, e.g. tcp://10.0.0.5:8786): "
            f"{str(exc)[:120]}"
        ) from None


def run_tasks(
    fn: Callable[..., T],
    tasks: Sequence[tuple[Any, ...]],
    *,
    workers: int = 1,
    executor: Any = None,
    initializer: Callable[..., object] | None = None,
    initargs: tuple[Any, ...] = (),
    done: Callable[[int, T], None] | None = None,
) -> list[T]:
    """``[fn(*task) for task in tasks]``, run where the module docstring says, in task order.

    Args:
        fn: a module-level (picklable) function.
        tasks: the arguments of every call.
        workers: local processes when ``executor`` is None (1: this process, no pool).
        executor: a Dask client or a :class:`concurrent.futures.Executor` (``workers`` is then ignored).
        initializer: run once in each local pool worker (and once here when ``workers == 1``); a remote worker
            must build what it needs itself (:func:`cached`).
        initargs: its arguments.
        done: called in this process with ``(task index, result)`` as each task finishes (progress bars).

    Raises:
        InvalidParameter: ``workers`` below 1.
    """
    if workers < 1:
        raise InvalidParameter(f"workers = {workers!r} must be >= 1")
    report = done or (lambda i, r: None)
    out: list[Any] = [None] * len(tasks)
    if executor is None and workers == 1:
        if initializer is not None:
            initializer(*initargs)
        for i, t in enumerate(tasks):
            out[i] = fn(*t)
            report(i, out[i])
        return out
    if executor is None:
        with process_pool(workers, initializer, initargs) as ex:  # its workers die with this process
            _collect(ex, fn, tasks, out, report, as_completed)
        return out
    if is_dask(executor):
        from distributed import as_completed as dask_completed

        _collect(executor, fn, tasks, out, report, dask_completed, pure=False)
    else:
        _collect(executor, fn, tasks, out, report, as_completed)
    return out


def _collect(
    ex: Any,
    fn: Callable[..., Any],
    tasks: Sequence[tuple[Any, ...]],
    out: list[Any],
    report: Callable[[int, Any], None],
    completed: Callable[[Any], Any],
    **submit: Any,
) -> None:
    futures = {ex.submit(fn, *t, **submit): i for i, t in enumerate(tasks)}
    for fut in completed(list(futures)):
        i = futures[fut]
        out[i] = fut.result()
        report(i, out[i])
