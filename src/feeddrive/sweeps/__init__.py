"""Sweeps stored on disk: the grid and its blocks, the stores, the executors, the driver.

A sweep here is a design-space study of any size, streamed block by block to a zarr or netCDF
store and resumable; :func:`feeddrive.sweep` evaluates a small grid in memory instead.
"""

from .axes import block_shape, parse_spec
from .run import run_sweep
from .stores import open_sweep

__all__ = ["block_shape", "open_sweep", "parse_spec", "run_sweep"]
