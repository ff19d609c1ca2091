"""Column tables as CSV files with a header row: traces, signals and machine logs."""

from __future__ import annotations

import numpy as np

from ..errors import DataError

__all__ = ["read_csv", "write_csv"]


def read_csv(path, columns: dict[str, str] | None = None) -> dict[str, np.ndarray]:
    """Read a log CSV with a header row.

    Parameters
    ----------
    path : str or Path
        The file.
    columns : dict, optional
        Renames, feeddrive's column name -> the file's.

    Returns
    -------
    dict of str to ndarray
        Column -> values (floats).

    Raises
    ------
    DataError
        Naming the file: missing, unreadable as CSV, without data rows, or without a column
    that ``columns`` names.
    """
    from pathlib import Path

    path = Path(path)
    import warnings

    if not path.exists():
        raise DataError(str(path), "no such file")
    if path.is_file() and not path.read_bytes().strip():
        raise DataError(str(path), "is empty: expected a header row and data rows")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # numpy's own notes; a bad file is said below
            table = np.genfromtxt(path, delimiter=",", names=True, dtype=float,
                                  encoding="utf-8")
    except (ValueError, IndexError, UnicodeDecodeError) as exc:
        raise DataError(str(path), f"cannot read it as CSV ({exc})") from None
    if table.dtype.names is None or table.size == 0:
        raise DataError(str(path), "no data rows under the header")
    data = {name: np.atleast_1d(table[name]) for name in table.dtype.names}
    for ours, theirs in (columns or {}).items():
        if theirs not in data:
            raise DataError(str(path), f"columns names '{theirs}', which is not a column "
                            f"(have: {', '.join(data)})", parameter="columns")
        data[ours] = data.pop(theirs)
    return data


def write_csv(path, columns: dict[str, np.ndarray]):
    """Write equal-length columns as CSV with a header row, 12 significant digits.

    Parameters
    ----------
    path : str or Path
        The file written.
    columns : dict of str to ndarray
        Column name -> values, all of one length.

    Returns
    -------
    str or Path
        ``path``.
    """
    names = list(columns)
    np.savetxt(path, np.column_stack([np.asarray(columns[n], dtype=float) for n in names]),
               delimiter=",", header=",".join(names), comments="", fmt="%.12g")
    return path
