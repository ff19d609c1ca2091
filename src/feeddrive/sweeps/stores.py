"""Sweep stores: zarr (resumable, block = chunk) and netCDF (written once), and reading them.

A zarr block is marked done (an empty file in ``PATH.zarr/.feeddrive-done/``) only after its
data are written, so a killed sweep loses at most the blocks in flight.
"""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ..analysis.catalog import METRICS
from ..design.schema import key_info
from ..errors import StoreError

__all__ = ["DONE_DIR", "open_store", "open_sweep"]

DONE_DIR = ".feeddrive-done"


def _coord_attrs(key: str) -> dict[str, str]:
    unit, field = key_info(key)
    return {"units": unit or "1", "long_name": field.description or key}


class _ZarrStore:
    """A zarr store whose blocks are its chunks; finished blocks are marked by empty files in
    ``PATH/.feeddrive-done/``, written only after the block's data."""

    def __init__(self, path: Path, grid, bshape, attrs, *, resume: bool, overwrite: bool):
        import zarr

        self.path = path
        self.marks = path / DONE_DIR
        self.region_dims = list(grid)
        if resume and path.exists():
            stored = zarr.open_group(str(path), mode="r").attrs.get("feeddrive_sweep")
            if stored != attrs["feeddrive_sweep"]:
                raise StoreError(str(path), "refused to resume: the stored sweep has a different "
                                  "design, grid or chunk than this command")
            return
        if path.exists():
            if not overwrite:
                raise StoreError(str(path), "exists; finish it or start it again",
                                 parameter=("resume", "overwrite"))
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
        block = xr.Dataset({k: (self.region_dims, values[k]) for k in METRICS})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            block.to_zarr(str(self.path), region=dict(zip(self.region_dims, region, strict=True)))
        (self.marks / str(index)).touch()  # only after the data are in the store

    def close(self) -> None:
        pass


class _NetCDFStore:
    def __init__(self, path: Path, grid, bshape, attrs, *, resume: bool, overwrite: bool):
        import netCDF4

        if resume:
            raise StoreError(str(path), "only a .zarr store resumes; netCDF is written once",
                             parameter="resume")
        if path.exists() and not overwrite:
            raise StoreError(str(path), "exists; replace it (overwrite)", parameter="overwrite")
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
        The metrics over the grid's dimensions, lazily loaded.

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
                return xr.open_zarr(path)
        return xr.open_dataset(path)
    except Exception as exc:  # any reader failure is bad input here
        raise StoreError(str(path), f"cannot read it as a sweep result ({exc})") from None
