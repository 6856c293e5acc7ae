"""Where parallel work runs: a local process pool, or a Dask distributed cluster.

:func:`map_ordered` runs one function over many items, each call given the same shared
object (sent once per worker, not once per item), and yields the results in the items'
order, so a result assembled from them does not depend on where each item ran.
:mod:`reactionless_pin.batch` runs its jobs through :func:`connect` and
:func:`default_workers` too.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any

from .errors import InputError


class SchedulerUnreachable(InputError):
    """No Dask scheduler answers at the given address.

    Attributes:
        address: The address given.
        why: The connection error.
    """

    def __init__(self, address: str, why: str):
        self.address = address
        self.why = " ".join(why.split())
        super().__init__(
            f"cannot connect to a Dask scheduler at {address!r}: {self.why}; start one "
            f"(`dask scheduler`, then `dask worker ADDRESS --nthreads 1` per core) or check "
            f"the address, e.g. tcp://10.0.0.5:8786"
        )


def default_workers() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@contextmanager
def connect(scheduler: Any, timeout: float = 10.0):
    """A ``distributed.Client`` of ``scheduler``: an address (connected here and closed
    on exit) or a connected client (used as it is).

    Raises:
        SchedulerUnreachable: No scheduler answers at the address within ``timeout`` [s].
    """
    if not isinstance(scheduler, str):
        yield scheduler
        return
    from distributed import Client

    try:
        client = Client(scheduler, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise SchedulerUnreachable(scheduler, str(exc) or type(exc).__name__) from exc
    try:
        yield client
    finally:
        client.close()


def map_ordered(
    fn: Callable[[Any, Any], Any],
    shared: Any,
    items: Sequence[Any],
    *,
    workers: int = 1,
    scheduler: Any = None,
    timeout: float = 10.0,
) -> Iterator[Any]:
    """``fn(shared, item)`` for every item, yielded in the items' order.

    ``workers`` = 1 and no scheduler: in this process. ``workers`` > 1: a local pool of
    that many processes (``spawn``), each receiving ``shared`` once. ``scheduler``: a Dask
    cluster (an address or a ``distributed.Client``), ``shared`` scattered to every
    worker once. ``fn`` and ``shared`` must be picklable for the last two.

    Raises:
        InputError: ``workers`` < 1.
        SchedulerUnreachable: No scheduler answers at the address.
    """
    if workers < 1:
        raise InputError(f"--workers must be >= 1, got {workers}")
    if scheduler is not None:
        with connect(scheduler, timeout) as client:
            held = client.scatter(shared, broadcast=True)
            futures = client.map(fn, [held] * len(items), list(items), pure=False)
            try:
                for future in futures:
                    yield future.result()
            finally:
                client.cancel([f for f in futures if not f.done()])
        return
    if workers == 1 or len(items) <= 1:
        for item in items:
            yield fn(shared, item)
        return
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(
        max_workers=min(workers, len(items)),
        mp_context=context,
        initializer=_install,
        initargs=(fn, shared),
    ) as pool:
        yield from pool.map(_call, items)


_installed: tuple[Callable[[Any, Any], Any], Any] | None = None


def _install(fn: Callable[[Any, Any], Any], shared: Any) -> None:
    """A pool worker's start: keep the function and the shared object."""
    global _installed
    _installed = (fn, shared)


def _call(item: Any) -> Any:
    fn, shared = _installed
    return fn(shared, item)
