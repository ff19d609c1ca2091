"""Design-space sweeps at any size: block by block, streamed to a store, resumable.

A sweep is the outer product of a few varied keys (Section 4's parametric study, Figs. 7-13).
The grid is cut into N-D blocks of at most ``chunk`` designs. Each block is a sub-grid that goes
through the ordinary batch path (so the plant is discretised once per mechanical combination in
the block), and is written to its own region of the store. Memory is set by the block size, not
the grid size.

Stores:

* ``.zarr``: each block is one zarr chunk of every variable. A block is marked done (an empty
  file in ``PATH.zarr/.feeddrive-done/``) only after its data are written, so a killed sweep
  loses at most the blocks in flight, and ``resume`` computes only the blocks not marked.
* ``.nc``: netCDF4, written block by block; not resumable.

Blocks run on the local machine (one worker process per core, each writing its own blocks
into a zarr store), or as tasks on a running dask.distributed cluster, whose blocks the driver
writes, so that workers need no shared disk. The result does not depend on where a block ran.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..analysis.evaluation import checked_search, evaluate_grid
from ..design.batch import coerce_values
from ..design.schema import Design
from ..errors import DesignError
from .axes import block_shape, blocks, region_size
from .executors import reach_scheduler, run_distributed, run_local
from .stores import open_store

__all__ = ["run_sweep"]


def _identity(design: Design, grid: dict[str, np.ndarray], bshape: tuple[int, ...],
              search: str = "certified") -> str:
    """What a store must have been started with to be resumed: a grid search's identity is
    the one stores had before the certified search could sweep."""
    identity = {"design": json.loads(design.model_dump_json()),
                "grid": {k: np.asarray(v).tolist() for k, v in grid.items()},
                "block": list(bshape)}
    if search != "grid":
        identity["search"] = search
    return json.dumps(identity, sort_keys=True)


def _attrs(design: Design, grid, bshape, extra: dict[str, Any], search: str = "certified"
           ) -> dict[str, Any]:
    return {"feeddrive_version": __version__, "design_name": design.name,
            "design_json": design.model_dump_json(),
            "feeddrive_sweep": _identity(design, grid, bshape, search), "search": search,
            **extra}


def run_sweep(design: Design, grid: dict[str, Any], out: Path | None = None, *,
              chunk: int = 65536, scheduler: str | None = None, resume: bool = False,
              overwrite: bool = False, attrs: dict[str, Any] | None = None,
              progress: Callable[[int], None] | None = None, search: str = "certified"):
    """Evaluate a grid block by block into a store, or in memory.

    Parameters
    ----------
    design : Design
        The design every grid point starts from.
    grid : dict
        Dotted keys mapped to 1-D value lists; one dimension per key, in the order given.
    out : Path, optional
        The store, ``PATH.zarr`` (resumable) or ``PATH.nc``. Without it the grid is evaluated
        in memory and the Dataset returned.
    chunk : int
        Designs per block: memory is set by this, not by the grid's size.
    scheduler : str, optional
        Address of a running dask.distributed scheduler; blocks then run on its workers.
    resume : bool
        Finish an interrupted .zarr sweep: only the blocks not marked done are computed.
    overwrite : bool
        Replace an existing store.
    attrs : dict, optional
        Extra attributes stored with the result (the CLI stores the design file's text).
    progress : callable, optional
        Called with the number of designs of each finished block.
    search : {"certified", "grid"}
        As for :func:`feeddrive.evaluate`; a store is resumed only with the search it was
        started with.

    Returns
    -------
    xarray.Dataset or None
        The in-memory result when ``out`` is None, else None (the store holds it).
    """
    grid = {k: coerce_values(k, v).ravel() for k, v in grid.items()}
    if not grid:
        raise DesignError("grid", "give at least one key to vary")
    if chunk < 1:
        raise DesignError("chunk", "must be at least 1")
    checked_search(search)
    if out is None:
        return evaluate_grid(design, grid, search=search)
    shape = tuple(len(v) for v in grid.values())
    bshape = block_shape(shape, chunk)
    regions = blocks(shape, bshape)
    meta = _attrs(design, grid, bshape, attrs or {}, search)
    if scheduler:  # an unreachable scheduler is said before any store is written for it
        reach_scheduler(scheduler)
    store = open_store(Path(out), grid, bshape, meta, resume=resume, overwrite=overwrite)
    complete = False
    try:
        todo = [(i, regions[i]) for i in store.pending(len(regions))]
        done_before = math.prod(shape) - sum(region_size(r) for _, r in todo)
        if progress and done_before:
            progress(done_before)
        design_json = design.model_dump_json()
        runner = (run_distributed(scheduler, design_json, grid, todo, search) if scheduler
                  else run_local(design_json, grid, todo, search, store.blocks))
        try:
            for index, values in runner:
                store.write(index, regions[index], values)
                if progress:
                    progress(region_size(regions[index]))
        finally:  # a Ctrl-C between two blocks ends the workers now, not at exit
            runner.close()
        complete = True
    finally:
        store.close(complete)
    return None
