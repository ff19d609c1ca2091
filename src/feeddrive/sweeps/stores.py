"""Sweep stores: zarr (resumable, block = chunk) and netCDF (written once), and reading them.

A zarr block is marked done (an empty file in ``PATH.zarr/.feeddrive-done/``) only after its
data are written, so a killed sweep loses at most the blocks in flight.
"""

from __future__ import annotations

import shutil
import uuid
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ..analysis.metric_table import METRICS
from ..design.schema import key_info
from ..errors import StoreError

__all__ = ["DONE_DIR", "NOT_COMPUTED", "ZarrBlocks", "open_store", "open_sweep"]

DONE_DIR = ".feeddrive-done"
#: the stored ``stable`` of a design not computed yet (1: stable, 0: unstable)
NOT_COMPUTED = -1
_STABLE_FLAGS = {"flag_values": [0, 1], "flag_meanings": "unstable stable",
                 "comment": "missing (_FillValue -1) where the design is not computed yet"}


def _stored(key: str, values: np.ndarray) -> np.ndarray:
    """A metric as stored: ``stable`` as int8 0/1, the rest as they are."""
    return np.asarray(values).astype("i1") if key == "stable" else values


def _coord_attrs(key: str) -> dict[str, str]:
    unit, field = key_info(key)
    return {"units": unit or "1", "long_name": field.description or key}


#: the order a block's metrics are written in: ``stable``, which says a design is computed, last
_WRITE_ORDER = [k for k in METRICS if k != "stable"] + ["stable"]
#: the metric arrays of the zarr stores this process has written to, by (path, token)
_OPENED: dict[tuple[str, str], dict[str, Any]] = {}


@dataclass(frozen=True)
class ZarrBlocks:
    """Writes blocks into the metric arrays of the zarr store at ``path``, from whichever
    process of this machine computed them (a sweep's worker writes its own blocks: their
    data need not travel to the sweep process). The arrays are opened once a process;
    ``token`` tells one opening of a store from a later one at the same path."""

    path: str
    token: str

    def write(self, region: tuple[slice, ...], values: dict[str, np.ndarray]) -> None:
        """One block's metrics into its chunk of every array: straight into the zarr arrays,
        as xarray's region writes would store them (NaN and the int8 ``stable`` are their own
        encodings) at a third less of the time. ``stable`` goes last: a block stopped while
        it is written reads as not computed (open_sweep counts the designs by ``stable``)."""
        arrays = _OPENED.get((self.path, self.token))
        if arrays is None:
            import zarr

            group = zarr.open_group(self.path, mode="r+")
            arrays = _OPENED[(self.path, self.token)] = {k: group[k] for k in _WRITE_ORDER}
        for k in _WRITE_ORDER:
            arrays[k][region] = _stored(k, values[k])


class _ZarrStore:
    """A zarr store whose blocks are its chunks; finished blocks are marked by empty files in
    ``PATH/.feeddrive-done/``, written only after the block's data."""

    def __init__(self, path: Path, grid, bshape, attrs, *, resume: bool, overwrite: bool):
        import zarr

        self.path = path
        self.marks = path / DONE_DIR
        self.region_dims = list(grid)
        self.blocks = ZarrBlocks(str(path), uuid.uuid4().hex)  # where a worker writes a block
        if resume and path.exists():
            stored = zarr.open_group(str(path), mode="r").attrs.get("feeddrive_sweep")
            if stored != attrs["feeddrive_sweep"]:
                raise StoreError(str(path), "refused to resume: the stored sweep has a different "
                                  "design, grid, chunk or search than this command")
            return
        if path.exists():
            if not overwrite:
                raise StoreError(str(path), "exists; finish it or start it again",
                                 parameter=("resume", "overwrite"))
            shutil.rmtree(path)
        import dask.array as da

        shape = tuple(len(v) for v in grid.values())
        dims = list(grid)
        # the metrics' arrays made, not written (compute=False): each a single dask chunk, so
        # that the graph xarray builds and discards has one task per array, not one per block
        # (0.9 -> 0.4 s for 25 blocks); the zarr chunks are the blocks (encoding)
        data, encoding = {}, {}
        for key, (units, long_name) in METRICS.items():
            meta = {"units": units, "long_name": long_name}
            if key == "stable":  # 1 stable, 0 unstable, -1 (missing) not computed yet
                data[key] = (dims, da.full(shape, NOT_COMPUTED, dtype="i1", chunks=-1),
                             {**meta, **_STABLE_FLAGS})
                encoding[key] = {"_FillValue": NOT_COMPUTED, "fill_value": NOT_COMPUTED}
            else:  # NaN until computed
                data[key] = (dims, da.full(shape, np.nan, chunks=-1), meta)
                encoding[key] = {"_FillValue": np.nan, "fill_value": np.nan}
            encoding[key]["chunks"] = bshape
        coords = {k: (k, np.asarray(v), _coord_attrs(k)) for k, v in grid.items()}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # zarr v3: consolidated metadata, string coords
            xr.Dataset(data, coords=coords, attrs={**attrs, "complete": 0}).to_zarr(
                str(path), compute=False, mode="w", encoding=encoding)
        self.marks.mkdir()

    def pending(self, n_blocks: int) -> list[int]:
        done = {int(p.name) for p in self.marks.iterdir()} if self.marks.exists() else set()
        return [i for i in range(n_blocks) if i not in done]

    def write(self, index: int, region: tuple[slice, ...],
              values: dict[str, np.ndarray] | None) -> None:
        """Block ``index`` done: its metrics into the store (:class:`ZarrBlocks`; ``values``
        None where its worker wrote them), then its mark."""
        if values is not None:
            self.blocks.write(region, values)
        (self.marks / str(index)).touch()  # only after the data are in the store

    def close(self, complete: bool) -> None:
        _OPENED.pop((self.blocks.path, self.blocks.token), None)
        if complete:  # say so in the store's own attributes
            import zarr

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                zarr.open_group(str(self.path), mode="a").attrs["complete"] = 1
                zarr.consolidate_metadata(str(self.path))


class _NetCDFStore:
    blocks = None  # one process writes a netCDF file: the sweep process

    def __init__(self, path: Path, grid, bshape, attrs, *, resume: bool, overwrite: bool):
        import netCDF4

        if resume:
            raise StoreError(str(path), "only a .zarr store resumes; netCDF is written once",
                             parameter="resume")
        if path.exists() and not overwrite:
            raise StoreError(str(path), "exists; replace it (overwrite)", parameter="overwrite")
        self.nc = netCDF4.Dataset(str(path), "w", format="NETCDF4")
        self.nc.setncatts({**attrs, "complete": 0})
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
                var = self.nc.createVariable(key, "i1", dims, chunksizes=chunks,
                                             fill_value=NOT_COMPUTED)
                var.setncatts({"units": units, "long_name": long_name, **_STABLE_FLAGS})
            else:
                var = self.nc.createVariable(key, "f8", dims, chunksizes=chunks,
                                             fill_value=np.nan)
                var.setncatts({"units": units, "long_name": long_name})

    def pending(self, n_blocks: int) -> list[int]:
        return list(range(n_blocks))

    def write(self, index: int, region, values) -> None:
        for key in _WRITE_ORDER:  # stable last, as for zarr
            self.nc.variables[key][region] = _stored(key, values[key])

    def close(self, complete: bool) -> None:
        if complete:
            self.nc.setncattr("complete", 1)
        self.nc.close()


def open_store(path: Path, grid: dict[str, np.ndarray], bshape: tuple[int, ...],
               attrs: dict[str, Any], *, resume: bool, overwrite: bool):
    """A new (or, with ``resume``, an unfinished) store for a sweep: .zarr or .nc."""
    kind = {".zarr": _ZarrStore, ".nc": _NetCDFStore}.get(path.suffix)
    if kind is None:
        raise StoreError(str(path), "the output must end in .zarr or .nc")
    return kind(path, grid, bshape, attrs, resume=resume, overwrite=overwrite)


def open_sweep(path: str | Path) -> xr.Dataset:
    """Open a sweep store (.zarr or .nc) as a Dataset.

    Parameters
    ----------
    path : str or Path
        The store that ``feeddrive sweep`` or :func:`feeddrive.run_sweep` wrote.

    Returns
    -------
    xarray.Dataset
        The metrics over the grid's dimensions, lazily loaded. Its attributes say whether it
        is ``complete`` and how many designs are computed (``designs_computed`` of
        ``designs_total``). A complete store's ``stable`` and ``certified`` are boolean; in an
        unfinished one they are 1.0 / 0.0 with NaN, like every metric, where a design is not
        computed yet, and a ``UserWarning`` says so.

    Raises
    ------
    StoreError
        Naming the path, when it is missing or cannot be read.
    """
    path = Path(path)
    if not path.exists():
        raise StoreError(str(path), "no such file or store")
    try:
        if path.suffix == ".zarr":
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # zarr v3's notes on consolidated metadata
                ds = xr.open_zarr(path)
        else:
            ds = xr.open_dataset(path)
    except Exception as exc:  # any reader failure is bad input here
        raise StoreError(str(path), f"cannot read it as a sweep result ({exc})") from None
    if "stable" not in ds:
        raise StoreError(str(path), "not a feeddrive sweep (no 'stable' variable)")
    return _mark_completeness(ds, path)


def _mark_completeness(ds: xr.Dataset, path: Path) -> xr.Dataset:
    stable = ds["stable"]
    missing = int(stable.isnull().sum()) if stable.dtype.kind == "f" else 0
    total = int(stable.size)
    ds.attrs.update(complete=int(missing == 0), designs_computed=total - missing,
                    designs_total=total)
    if missing == 0:
        ds["stable"] = stable.astype(bool)
        if "certified" in ds:  # stored as 1.0 / 0.0, NaN until computed (a store before it
            ds["certified"] = ds["certified"].astype(bool)  # was a metric has none)
        return ds
    computed = ~stable.isnull()  # a block ended while it was written: its other metrics may
    for key in ds.data_vars:     # be in the store before its ``stable``; they read as missing
        if key != "stable":
            ds[key] = ds[key].where(computed)
    warnings.warn(f"{path}: the sweep is not finished: {total - missing} of {total} designs are "
                  "computed; the rest read as missing (NaN). Finish it with resume.",
                  UserWarning, stacklevel=3)
    return ds
