"""Running many independent tasks on every core, or on a Dask cluster.

:func:`map_tasks` is ``[fn(*args) for args in tasks]`` spread over worker processes
(:class:`concurrent.futures.ProcessPoolExecutor`) or a Dask scheduler, in the order of
``tasks``, with the same results for the same arguments. The simulator's seeds, the
sweep's cells and the SHJ fit's candidates all run through it. Ctrl-C stops the workers at
once: none goes on with its chunk after the caller has gone.

Examples
--------
>>> map_tasks(pow, [(2, 3), (3, 2)], workers=1)
[8, 9]
"""

from __future__ import annotations

import math
import os
import signal
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from ctxmem._optional import require
from ctxmem._validation import describe
from ctxmem.exceptions import ValidationError

__all__ = ["DASK_CONNECT_TIMEOUT_S", "connect_dask", "map_tasks"]

T = TypeVar("T")

#: Seconds to wait for a Dask scheduler to answer before giving up.
DASK_CONNECT_TIMEOUT_S = 5.0


def _run_chunk(fn: Callable[..., T], chunk: Sequence[tuple[Any, ...]]) -> list[T]:
    return [fn(*args) for args in chunk]


def _ignore_interrupts() -> None:
    """In a worker process: leave Ctrl-C to the parent, which stops the pool quietly."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _stop_pool(pool: Any) -> None:
    """End the workers now and drop what has not started (after Ctrl-C or an error)."""
    # The executor keeps no public handle on its processes (and forgets them on shutdown);
    # without ending them here, each would finish its chunk after the command has exited.
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for proc in processes:
        proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        proc.join(timeout=5)


def connect_dask(address: str, timeout: float | None = None, owner: str = "sweep") -> Any:
    """A ``distributed.Client`` of the scheduler at ``address``, within ``timeout`` seconds.

    ``timeout`` defaults to :data:`DASK_CONNECT_TIMEOUT_S`; ``owner`` is the function whose
    ``dask`` parameter an error message names.

    Raises
    ------
    MissingDependencyError
        The ``dask`` extra is not installed.
    ValidationError
        ``address`` is malformed, nothing answers there within ``timeout`` seconds,
        or what answers is not a Dask scheduler.
    """
    distributed = require("distributed", "dask")
    if timeout is None:
        timeout = DASK_CONNECT_TIMEOUT_S

    def bad(why: str) -> ValidationError:
        return ValidationError(
            f"The 'dask' parameter of {owner} must be the address of a reachable Dask scheduler, "
            f"like 'tcp://host:8786'. Got {describe(address)} instead: {why}."
        )

    try:
        return distributed.Client(address, timeout=timeout)
    except (OSError, TimeoutError) as e:
        raise bad(f"nothing answered within {timeout:g} s") from e
    except (ValueError, TypeError) as e:
        raise bad(str(e)) from e
    except Exception as e:  # e.g. a MemoryError when another kind of service answers
        raise bad(f"what answered is not a Dask scheduler: {type(e).__name__}") from e


def _chunks(n: int, size: int) -> list[range]:
    return [range(i, min(i + size, n)) for i in range(0, n, size)]


def map_tasks(
    fn: Callable[..., T],
    tasks: Sequence[tuple[Any, ...]],
    *,
    workers: int | None = None,
    dask: str | Any | None = None,
    progress: Callable[[int, int], None] | None = None,
    chunksize: int | None = None,
) -> list[T]:
    """``[fn(*args) for args in tasks]``, in parallel, in the order of ``tasks``.

    Parameters
    ----------
    fn : callable
        A module-level (picklable) function.
    tasks : sequence of tuples
        The argument tuples.
    workers : int or None, default None
        Worker processes (``None``: ``os.cpu_count()``); 1 runs here, in order.
    dask : str or distributed.Client, optional
        A scheduler address (or a client) to run the chunks on instead.
    progress : callable, optional
        ``progress(done, total)`` as tasks finish.
    chunksize : int, optional
        Tasks per submitted chunk (default: about 8 chunks per worker).
    """
    n = len(tasks)
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise ValidationError(
            f"The 'workers' parameter of map_tasks must be an integer >= 1 or None. "
            f"Got {describe(workers)} instead."
        )
    results: list[T | None] = [None] * n
    done = 0

    def tick(k: int) -> None:
        nonlocal done
        done += k
        if progress is not None:
            progress(done, n)

    if dask is not None:
        return _map_dask(fn, tasks, dask, tick, chunksize)
    n_workers = min(workers if workers is not None else (os.cpu_count() or 1), n)
    if n_workers <= 1:
        out = []
        for args in tasks:
            out.append(fn(*args))
            tick(1)
        return out
    from concurrent.futures import ProcessPoolExecutor, as_completed

    size = chunksize or max(1, math.ceil(n / (n_workers * 8)))
    pool = ProcessPoolExecutor(max_workers=n_workers, initializer=_ignore_interrupts)
    try:
        futures = {
            pool.submit(_run_chunk, fn, [tasks[i] for i in idx]): idx for idx in _chunks(n, size)
        }
        for fut in as_completed(futures):
            idx = futures[fut]
            for i, r in zip(idx, fut.result(), strict=True):
                results[i] = r
            tick(len(idx))
    except BaseException:
        _stop_pool(pool)
        raise
    pool.shutdown(wait=True)
    return results  # type: ignore[return-value]  # every slot is filled above


def _map_dask(
    fn: Callable[..., T],
    tasks: Sequence[tuple[Any, ...]],
    dask: str | Any,
    tick: Callable[[int], None],
    chunksize: int | None,
) -> list[T]:
    distributed = require("distributed", "dask")
    own = isinstance(dask, str)
    client: Any = connect_dask(dask) if own else dask
    try:
        n = len(tasks)
        n_workers = max(1, sum(client.nthreads().values())) if hasattr(client, "nthreads") else 4
        size = chunksize or max(1, math.ceil(n / (n_workers * 4)))
        chunks = _chunks(n, size)
        futures = [
            client.submit(_run_chunk, fn, [tasks[i] for i in idx], pure=False) for idx in chunks
        ]
        where = {f.key: idx for f, idx in zip(futures, chunks, strict=True)}
        results: list[T | None] = [None] * n
        for fut in distributed.as_completed(futures):
            idx = where[fut.key]
            for i, r in zip(idx, fut.result(), strict=True):
                results[i] = r
            tick(len(idx))
        return results  # type: ignore[return-value]  # every slot is filled above
    finally:
        if own:
            client.close()
