"""Where the blocks of a sweep run: worker processes on this machine, or a dask cluster.

A worker on this machine writes its own blocks into a zarr store (their data do not travel
back to the sweep process); on a cluster, and for netCDF, the sweep process writes every
block, so workers need no shared disk. The result does not depend on where a block ran.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any

import numpy as np

from ..analysis.evaluation import evaluate_batch
from ..design.batch import make_batch
from ..design.files import parse_design
from ..errors import DesignError
from .axes import region_size
from .stores import ZarrBlocks

__all__ = ["GRACE_S", "end_workers", "evaluate_block", "reach_scheduler", "run_distributed",
           "run_local"]


def evaluate_block(design_json: str, grid: dict[str, np.ndarray], region: tuple[slice, ...],
                   search: str = "certified", blocks: ZarrBlocks | None = None,
                   workers: int | None = None) -> dict[str, np.ndarray] | None:
    """Every metric of one block (a sub-grid), by ``search`` ("grid" or "certified") over
    ``workers`` cores (one in a worker process of a local sweep): returned, or written by
    ``blocks`` into its store (then None). Pure without ``blocks``, so it can run on any dask
    worker."""
    design = parse_design(json.loads(design_json))
    sub = {k: v[s] for (k, v), s in zip(grid.items(), region, strict=True)}
    values = evaluate_batch(make_batch(design, grid=sub), search, workers=workers)
    if blocks is None:
        return values
    blocks.write(region, values)
    return None


def _worker_init(parent: int) -> None:
    """A block worker: deaf to Ctrl-C (the sweep process handles it, so no worker prints a
    traceback), and gone as soon as its sweep process is. Its blocks run on one core
    (``workers=1``: one process per core)."""
    import os
    import signal
    import threading
    import time

    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:  # a killed sweep must not leave its workers behind
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


#: after a first Ctrl-C, the blocks in flight get this long to finish (and be marked done)
#: before their workers are ended; a second Ctrl-C ends them at once [s]
GRACE_S = 3.0


def run_local(design_json, grid, todo, search: str = "certified", blocks: ZarrBlocks | None = None
              ) -> Iterator[tuple[int, dict[str, np.ndarray] | None]]:
    """Blocks on this machine: one worker process per core (the root finders hold the GIL
    too often for threads to scale), at most two blocks per worker in flight. With
    ``blocks`` each block is written where it was computed (and None yielded for it).

    A first Ctrl-C starts no more blocks and yields those that finish within
    :data:`GRACE_S`; then, or at a second Ctrl-C, the workers are ended and
    KeyboardInterrupt is raised. A block ended half-way is not marked done: ``--resume``
    computes it again."""
    import multiprocessing
    import os

    workers = min(os.cpu_count() or 1, len(todo))
    if workers <= 1 or multiprocessing.current_process().daemon:
        for index, region in todo:
            yield index, evaluate_block(design_json, grid, region, search, blocks)
        return
    _notice_before_workers(max(region_size(region) for _, region in todo), search)
    ctx = multiprocessing.get_context("fork")
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                               initargs=(os.getpid(),))
    try:
        yield from _pooled(pool, 2 * workers, iter(todo),
                           lambda region: (evaluate_block, design_json, grid, region, search,
                                           blocks, 1))
    except BaseException:  # Ctrl-C, an error or an abandoned sweep: no block is left running
        end_workers(pool)
        raise
    pool.shutdown(wait=True)


def _notice_before_workers(block: int, search: str) -> None:
    """A first run's one notice about the kernels, from the sweep process (not one from each
    worker): blocks of ``block`` designs run the numpy stages while a background warm-up
    compiles, or each worker compiles the kernels on its first block (nothing where the
    blocks are too small for the kernels: evaluation._compiled decides as here)."""
    from .._compiling import before_workers
    from ..analysis import evaluation
    from ..analysis._kernel import AVAILABLE, COMPILE_SECONDS

    least = (evaluation.AUTO_COMPILED_CERTIFIED if search == "certified"
             else evaluation.AUTO_COMPILED)
    if AVAILABLE and block >= least:
        before_workers("analysis", block <= evaluation.NUMPY_WHILE_COMPILING,
                       "the certified frequency search, in each sweep worker", COMPILE_SECONDS)


def _pooled(pool, width: int, queue, call) -> Iterator[tuple[int, Any]]:
    """(index, result) of the blocks of ``queue`` as ``pool`` finishes them, ``width`` in
    flight; the first Ctrl-C stops the queue and gives those in flight :data:`GRACE_S`."""
    import time

    running: dict[Any, int] = {}

    def submit(item) -> None:
        running[pool.submit(*call(item[1]))] = item[0]

    for item in itertools.islice(queue, width):
        submit(item)
    stop_at = None
    while running:
        try:
            left = None if stop_at is None else max(stop_at - time.monotonic(), 0.0)
            done, _ = wait(running, timeout=left, return_when=FIRST_COMPLETED)
        except KeyboardInterrupt:
            if stop_at is not None:
                raise  # the second Ctrl-C
            stop_at = time.monotonic() + GRACE_S
            queue = iter(())
            running = {f: i for f, i in running.items() if not f.cancel()}
            continue
        if not done:  # the grace is over
            raise KeyboardInterrupt
        for fut in done:
            index = running.pop(fut)
            nxt = next(queue, None)
            if nxt is not None:
                submit(nxt)
            yield index, fut.result()
    if stop_at is not None:
        raise KeyboardInterrupt


def end_workers(pool) -> None:
    """End ``pool``'s worker processes now, mid-block if need be (Python 3.14 has
    ``terminate_workers``; before it, the processes are terminated one by one)."""
    terminate = getattr(pool, "terminate_workers", None)
    if terminate is not None:
        terminate()
        return
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.terminate()
    pool.shutdown(wait=True, cancel_futures=True)


def reach_scheduler(address: str) -> None:
    """Connect to the dask.distributed scheduler at ``address`` and leave again: one line
    naming ``--scheduler`` where it cannot be reached, before a store is written for it."""
    try:
        from distributed import Client
    except ImportError:  # a missing optional library is bad input, not a traceback
        raise DesignError("--scheduler", "needs dask.distributed: pip install "
                          "'feeddrive[sweep]'") from None
    try:
        with Client(address, timeout="10s"):
            pass
    except (OSError, TimeoutError, ValueError) as exc:
        raise DesignError("--scheduler", f"cannot reach {address} "
                          f"({exc.__class__.__name__}: {exc})") from None


def run_distributed(address: str, design_json, grid, todo, search: str = "certified"):
    try:
        from distributed import Client, as_completed
    except ImportError:  # a missing optional library is bad input, not a traceback
        raise DesignError("--scheduler", "needs dask.distributed: pip install "
                          "'feeddrive[sweep]'") from None

    with Client(address, timeout="20s") as client:
        grid_future = client.scatter(grid, broadcast=True)
        width = max(2, 2 * sum(client.nthreads().values()))
        queue = list(todo)
        running = as_completed()
        keys: dict[Any, int] = {}

        def submit(item):
            index, region = item
            fut = client.submit(evaluate_block, design_json, grid_future, region, search,
                                pure=False)
            keys[fut.key] = index
            running.add(fut)

        for item in queue[:width]:
            submit(item)
        rest = iter(queue[width:])
        for fut in running:
            result = fut.result()
            index = keys.pop(fut.key)
            fut.release()
            nxt = next(rest, None)
            if nxt is not None:
                submit(nxt)
            yield index, result
