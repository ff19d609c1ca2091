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

Blocks run on the local machine (one worker process per core), or as tasks on a running
dask.distributed cluster; the driver writes every block, so workers need no shared disk. The
result does not depend on where a block ran.
"""

from __future__ import annotations

import itertools
import json
import math
import shutil
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from ._errors import DesignError
from ._units import number_or_text, to_si
from .batch import coerce_values, make_batch
from .design import Design, key_info, parse_design
from .evaluate import METRICS, evaluate_batch

__all__ = ["block_shape", "parse_spec", "run_sweep"]

DONE_DIR = ".feeddrive-done"


def parse_spec(key: str, spec: str) -> np.ndarray:
    """Values of one ``--vary`` axis: ``START:STOP:NUM[:log]`` or a comma list ``v1,v2,v3``."""
    unit, _ = key_info(key)
    text = spec.strip()
    if not text:
        raise DesignError(key, "empty value list")
    if ":" in text:
        parts = [p.strip() for p in text.split(":")]
        if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3] != "log"):
            raise DesignError(key, f"expected START:STOP:NUM or START:STOP:NUM:log, got {spec!r}")
        if unit is None:
            raise DesignError(key, "a range needs a numeric key; give a comma list")
        start, stop = to_si(number_or_text(parts[0]), unit, key), to_si(number_or_text(parts[1]), unit, key)
        try:
            num = int(parts[2])
        except ValueError:
            raise DesignError(key, f"NUM must be a whole number, got {parts[2]!r}") from None
        if num < 1:
            raise DesignError(key, f"NUM must be at least 1, got {num}")
        if len(parts) == 4:
            if start <= 0 or stop <= 0:
                raise DesignError(key, "a log range needs START and STOP > 0")
            values = np.geomspace(start, stop, num)
        else:
            values = np.linspace(start, stop, num)
        return coerce_values(key, values)
    items = [s.strip() for s in text.split(",")]
    if any(not s for s in items):
        raise DesignError(key, f"empty item in the list {spec!r}")
    return coerce_values(key, np.array([number_or_text(s) for s in items], dtype=object))


def block_shape(shape: tuple[int, ...], chunk: int) -> tuple[int, ...]:
    """The largest C-order block of at most ``chunk`` designs: trailing dims whole."""
    out = [1] * len(shape)
    room = max(1, chunk)
    for axis in range(len(shape) - 1, -1, -1):
        take = min(shape[axis], room)
        out[axis] = take
        room //= take
        if take < shape[axis] or room <= 1:
            break
    return tuple(out)


def _blocks(shape: tuple[int, ...], bshape: tuple[int, ...]) -> list[tuple[slice, ...]]:
    ranges = [range(0, n, b) for n, b in zip(shape, bshape, strict=True)]
    return [tuple(slice(s, min(s + b, n)) for s, b, n in zip(starts, bshape, shape, strict=True))
            for starts in itertools.product(*ranges)]


def _size(region: tuple[slice, ...]) -> int:
    return math.prod(s.stop - s.start for s in region)


def evaluate_block(design_json: str, grid: dict[str, np.ndarray],
                   region: tuple[slice, ...]) -> dict[str, np.ndarray]:
    """Every metric of one block (a sub-grid). Pure, so it can run on any dask worker."""
    design = parse_design(json.loads(design_json))
    sub = {k: v[s] for (k, v), s in zip(grid.items(), region, strict=True)}
    return evaluate_batch(make_batch(design, grid=sub))


def _identity(design: Design, grid: dict[str, np.ndarray], bshape: tuple[int, ...]) -> str:
    return json.dumps({"design": json.loads(design.model_dump_json()),
                       "grid": {k: np.asarray(v).tolist() for k, v in grid.items()},
                       "block": list(bshape)}, sort_keys=True)


def _attrs(design: Design, grid, bshape, extra: dict[str, Any]) -> dict[str, Any]:
    return {"feeddrive_version": __version__, "design_name": design.name,
            "design_json": design.model_dump_json(), "feeddrive_sweep": _identity(design, grid,
                                                                                   bshape),
            **extra}


def _coord_attrs(key: str) -> dict[str, str]:
    unit, field = key_info(key)
    return {"units": unit or "1", "long_name": field.description or key}


# --- stores ---------------------------------------------------------------------------------

class _ZarrStore:
    """A zarr store whose blocks are its chunks; finished blocks are marked by empty files in
    ``PATH/.feeddrive-done/``, written only after the block's data."""

    def __init__(self, path: Path, design, grid, bshape, attrs, resume: bool, overwrite: bool):
        import xarray as xr
        import zarr

        self.path = path
        self.marks = path / DONE_DIR
        self.region_dims = list(grid)
        if resume and path.exists():
            stored = zarr.open_group(str(path), mode="r").attrs.get("feeddrive_sweep")
            if stored != attrs["feeddrive_sweep"]:
                raise DesignError(str(path), "--resume refused: the stored sweep has a different "
                                  "design, grid or chunk than this command")
            return
        if path.exists():
            if not overwrite:
                raise DesignError(str(path), "exists; use --resume to finish it or --overwrite "
                                  "to start again")
            shutil.rmtree(path)
        import dask.array as da

        shape = tuple(len(v) for v in grid.values())
        dims = list(grid)
        data = {}
        for key, (units, long_name) in METRICS.items():
            dtype = bool if key == "stable" else float
            data[key] = (dims, da.zeros(shape, dtype=dtype, chunks=bshape),
                         {"units": units, "long_name": long_name})
        coords = {k: (k, np.asarray(v), _coord_attrs(k)) for k, v in grid.items()}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # zarr v3: consolidated metadata, string coords
            xr.Dataset(data, coords=coords, attrs=attrs).to_zarr(str(path), compute=False,
                                                                 mode="w")
        self.marks.mkdir()

    def pending(self, n_blocks: int) -> list[int]:
        done = {int(p.name) for p in self.marks.iterdir()} if self.marks.exists() else set()
        return [i for i in range(n_blocks) if i not in done]

    def write(self, index: int, region: tuple[slice, ...], values: dict[str, np.ndarray]) -> None:
        import xarray as xr

        block = xr.Dataset({k: (self.region_dims, values[k]) for k in METRICS})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            block.to_zarr(str(self.path), region=dict(zip(self.region_dims, region, strict=True)))
        (self.marks / str(index)).touch()  # only after the data are in the store

    def close(self) -> None:
        pass


class _NetCDFStore:
    def __init__(self, path: Path, design, grid, bshape, attrs, resume: bool, overwrite: bool):
        import netCDF4

        if resume:
            raise DesignError(str(path), "--resume needs a .zarr store; netCDF is written once")
        if path.exists() and not overwrite:
            raise DesignError(str(path), "exists; use --overwrite to replace it")
        self.nc = netCDF4.Dataset(str(path), "w", format="NETCDF4")
        self.nc.setncatts({k: v for k, v in attrs.items()})
        for key, values in grid.items():
            values = np.asarray(values)
            self.nc.createDimension(key, len(values))
            kind = str if values.dtype.kind == "U" else "f8"
            var = self.nc.createVariable(key, kind, (key,))
            var.setncatts(_coord_attrs(key))
            var[:] = values.astype(object) if kind is str else values
        dims = tuple(grid)
        chunks = list(bshape)
        for key, (units, long_name) in METRICS.items():
            if key == "stable":
                var = self.nc.createVariable(key, "i1", dims, chunksizes=chunks)
                var.setncatts({"units": units, "long_name": long_name, "dtype": "bool"})
            else:
                var = self.nc.createVariable(key, "f8", dims, chunksizes=chunks,
                                             fill_value=np.nan)
                var.setncatts({"units": units, "long_name": long_name})

    def pending(self, n_blocks: int) -> list[int]:
        return list(range(n_blocks))

    def write(self, index: int, region, values) -> None:
        for key in METRICS:
            v = values[key]
            self.nc.variables[key][region] = v.astype("i1") if key == "stable" else v

    def close(self) -> None:
        self.nc.close()


def _open_store(path: Path, *args):
    if path.suffix == ".zarr":
        return _ZarrStore(path, *args)
    if path.suffix == ".nc":
        return _NetCDFStore(path, *args)
    raise DesignError(str(path), "the output must end in .zarr or .nc")


# --- running ----------------------------------------------------------------------------------

def _worker_init(parent: int) -> None:
    """A block worker: no threads inside, and gone as soon as its sweep process is."""
    import os
    import threading
    import time

    from . import evaluate

    evaluate.WORKERS = 1  # one process per core

    def watch() -> None:  # a killed sweep must not leave its workers behind
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _local(design_json, grid, todo) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
    """Blocks on this machine: one worker process per core (the root finders hold the GIL
    too often for threads to scale), at most two blocks per worker in flight."""
    import multiprocessing
    import os
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    workers = min(os.cpu_count() or 1, len(todo))
    if workers <= 1 or multiprocessing.current_process().daemon:
        for index, region in todo:
            yield index, evaluate_block(design_json, grid, region)
        return
    ctx = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                             initargs=(os.getpid(),)) as pool:
        queue = iter(todo)
        running = {}
        for index, region in itertools.islice(queue, 2 * workers):
            running[pool.submit(evaluate_block, design_json, grid, region)] = index
        while running:
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in done:
                index = running.pop(fut)
                nxt = next(queue, None)
                if nxt is not None:
                    running[pool.submit(evaluate_block, design_json, grid, nxt[1])] = nxt[0]
                yield index, fut.result()


def _distributed(address: str, design_json, grid, todo):
    from distributed import Client, as_completed

    with Client(address, timeout="20s") as client:
        grid_future = client.scatter(grid, broadcast=True)
        width = max(2, 2 * sum(client.nthreads().values()))
        queue = list(todo)
        running = as_completed()
        keys: dict[Any, int] = {}

        def submit(item):
            index, region = item
            fut = client.submit(evaluate_block, design_json, grid_future, region, pure=False)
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


def run_sweep(design: Design, grid: dict[str, Any], out: Path | None = None,
              chunk: int = 65536, scheduler: str | None = None, resume: bool = False,
              overwrite: bool = False, attrs: dict[str, Any] | None = None,
              progress: Callable[[int], None] | None = None):
    """Evaluate the grid block by block into ``out`` (.zarr or .nc), or in memory if ``out`` is
    None (then the Dataset is returned). ``progress(n)`` is called with each block's size."""
    grid = {k: coerce_values(k, v).ravel() for k, v in grid.items()}
    if not grid:
        raise DesignError("--vary", "give at least one key to vary")
    shape = tuple(len(v) for v in grid.values())
    bshape = block_shape(shape, chunk)
    regions = _blocks(shape, bshape)
    meta = _attrs(design, grid, bshape, attrs or {})
    design_json = design.model_dump_json()
    if out is None:
        from .evaluate import sweep

        return sweep(design, grid)
    store = _open_store(Path(out), design, grid, bshape, meta, resume, overwrite)
    try:
        todo = [(i, regions[i]) for i in store.pending(len(regions))]
        done_before = math.prod(shape) - sum(_size(r) for _, r in todo)
        if progress and done_before:
            progress(done_before)
        runner = (_distributed(scheduler, design_json, grid, todo) if scheduler
                  else _local(design_json, grid, todo))
        for index, values in runner:
            store.write(index, regions[index], values)
            if progress:
                progress(_size(regions[index]))
    finally:
        store.close()
    return None
