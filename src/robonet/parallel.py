"""Run one function over many files in worker processes, with a progress bar.

Where the processes run is the executor: ``local`` (this machine's process pool) or ``ray``
(a Ray cluster, :mod:`robonet.ray_cluster`). Either gives the same results in the same order.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import select
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import TypeVar

from robonet.errors import ConfigError
from robonet.progress import progress_bar

T = TypeVar("T")
R = TypeVar("R")

# Below this many items a process pool costs more than it saves.
PARALLEL_MIN_ITEMS = 16
EXECUTORS = ("local", "ray")


def check_executor(name: str) -> str:
    """``name`` if it is an executor, else a one-line error naming the choices."""
    if name not in EXECUTORS:
        raise ConfigError(f"unknown executor {name!r}; choose from {', '.join(EXECUTORS)}")
    return name


def threads_per_worker(workers: int | None) -> int:
    """Torch threads for each of ``workers`` processes (default: one per core), so that their
    thread pools together fill the cores once: oversubscribed OpenMP teams slow each other down."""
    cores = os.cpu_count() or 1
    return max(1, cores // max(workers or cores, 1))


def follow(job: int) -> None:
    """A worker initializer: end this process as soon as process ``job`` (the one whose work
    it does) ends, on Linux.

    A pool's workers otherwise finish their current task after the job that started them was
    killed: with planner episodes in chunks, minutes of busy cores that nobody waits for, and
    any benchmark run next is timed against them. A forkserver worker's parent is the server,
    which outlives the job while its workers live, so the worker watches the job itself."""
    if not hasattr(os, "pidfd_open"):
        return
    try:
        handle = os.pidfd_open(job)
    except ProcessLookupError:  # it ended before this worker started
        os._exit(1)

    def watch() -> None:
        select.select([handle], [], [])  # readable once the process has ended
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="follow-job").start()


def chunk_size(items: int, workers: int) -> int:
    """Items per task: a few tasks per worker, so that the last ones do not leave cores idle."""
    return max(1, min(8, items // (4 * workers)))


@contextlib.contextmanager
def unguarded_script_safe() -> Iterator[None]:
    """Let worker processes start from a user's plain script.

    A spawned or forkserver worker re-runs the ``__main__`` script it was started from, so a
    script without an ``if __name__ == "__main__":`` guard (a README example pasted into a
    file) would start the whole job again inside every worker, and multiprocessing then
    refuses to start them. Our workers run functions of the ``robonet`` package only and need
    nothing from the script, so while they start, the script's path is not passed on.
    """
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if path is None or getattr(main, "__spec__", None) is not None:  # `python -m` or interactive
        yield
        return
    del main.__file__
    try:
        yield
    finally:
        main.__file__ = path


def map_progress(fn: Callable[[T], R], items: Sequence[T], workers: int | None = None, desc: str = "",
                 unit: str = "file", progress: bool = True, min_items: int = PARALLEL_MIN_ITEMS,
                 executor: str = "local") -> Iterator[R]:
    """``fn`` over ``items`` in order, in up to ``workers`` processes (default: the cores).

    ``fn`` must be a module-level function. Local workers come from a forkserver: forking a
    process that holds open HDF5 files or torch's thread pool can hang. With ``executor="ray"``
    the items go to a Ray cluster (``workers`` sizes a local one; a cluster named by
    ``RAY_ADDRESS`` has its own).
    """
    check_executor(executor)
    bar = progress_bar(total=len(items), desc=desc, unit=unit, disable=not progress or not items)
    try:
        if executor == "ray" and items:
            from robonet.ray_cluster import ray_map

            for result in ray_map(fn, items, workers):
                bar.update()
                yield result
            return
        workers = workers or min(os.cpu_count() or 1, 8)
        if workers > 1 and len(items) >= min_items:
            context = multiprocessing.get_context("forkserver")
            # Import fn's module once in the server, not once per worker.
            context.set_forkserver_preload([fn.__module__])
            with unguarded_script_safe(), ProcessPoolExecutor(workers, mp_context=context, initializer=follow,
                                                              initargs=(os.getpid(),)) as pool:
                for result in pool.map(fn, items, chunksize=chunk_size(len(items), workers)):
                    bar.update()
                    yield result
        else:
            for item in items:
                result = fn(item)
                bar.update()
                yield result
    finally:
        bar.close()
