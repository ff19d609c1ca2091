"""A machine's log as the identification commands read it: named columns, one row per sample,
and an optional ``record`` column that splits the rows into experiments.

A logger that saves two experiments in one file restarts the time at each new record, so the
time must increase, uniformly at the sampling period, only *within* a record. A record is one
contiguous run of rows; rows with ``record <= 0`` (lead-ins) are read but not fitted. Every
problem names the file, the column and the 1-based row of the CSV (its header is row 1), so
that a user can find it (docs/identification.md, "Reading a log").
"""

from __future__ import annotations

import numpy as np

from ..errors import DataError

__all__ = ["check_log", "record_runs"]


def _row(index: int) -> int:
    """The CSV row of sample ``index``: +1 for the header, +1 for 1-based rows."""
    return int(index) + 2


def record_runs(record: np.ndarray) -> list[tuple[float, slice]]:
    """The contiguous runs of equal ``record`` values, as (value, rows)."""
    edges = np.r_[0, np.nonzero(np.diff(record) != 0)[0] + 1, record.size]
    return [(float(record[a]), slice(int(a), int(b))) for a, b in zip(edges[:-1], edges[1:],
                                                                        strict=True)]


def _check_runs(record: np.ndarray, where: str) -> list[tuple[float, slice]]:
    runs = record_runs(record)
    seen: dict[float, slice] = {}
    for value, rows in runs:
        if value > 0 and value in seen:
            raise DataError(f"{where}: record", f"record {value:g} is split: rows "
                            f"{_row(seen[value].start)}-{_row(seen[value].stop - 1)} and from "
                            f"row {_row(rows.start)} (a record is one run of rows)")
        seen[value] = rows
    return runs


def _check_time(time: np.ndarray, runs, sampling_period: float, where: str) -> None:
    for _, rows in runs:
        dt = np.diff(time[rows])
        if dt.size == 0:
            continue
        if (dt <= 0).any():
            row = _row(rows.start + int(np.nonzero(dt <= 0)[0][0]) + 1)
            raise DataError(f"{where}: time_s", f"time is not increasing at row {row} (within "
                            "a record; a new record may restart its time)")
        worst = int(np.argmax(np.abs(dt - sampling_period)))
        if abs(dt[worst] - sampling_period) > 1e-6 * sampling_period + 1e-9:
            raise DataError(f"{where}: time_s", f"not uniformly sampled at the sampling period "
                            f"{sampling_period:g} s (row {_row(rows.start + worst + 1)}: step "
                            f"{dt[worst]:g} s)", parameter="sampling_period")


def check_log(data: dict[str, np.ndarray], columns: tuple[str, ...], sampling_period: float,
              where: str) -> dict[str, np.ndarray]:
    """The log's columns as float arrays, with ``record`` (all ones when absent).

    Raises :class:`DataError` naming the column and row for a missing column, a NaN or empty
    value, a record split over separate runs of rows, or time that does not advance by
    ``sampling_period`` [s] within a record.
    """
    for col in columns:
        if col not in data:
            raise DataError(where, f"missing column '{col}' (have: {', '.join(data)})")
    arrays = {k: np.asarray(v, dtype=float) for k, v in data.items()}
    n = arrays[columns[0]].size
    if "record" not in arrays:
        arrays["record"] = np.ones(n)
    for col in (*columns, "record"):
        bad = ~np.isfinite(arrays[col])
        if bad.any():
            rows = ", ".join(str(_row(i)) for i in np.nonzero(bad)[0][:5])
            raise DataError(f"{where}: {col}", f"NaN or empty values in rows {rows}")
    runs = _check_runs(arrays["record"], where)
    _check_time(arrays["time_s"], runs, sampling_period, where)
    return arrays
