"""The exceptions of bad input. The CLI turns each into one line and exit code 2.

``FeeddriveError`` is a ``ValueError``, so code that catches ``ValueError`` keeps working.
``where`` names what is wrong: a dotted design key, a Python parameter, a file or a column.
Core messages name Python parameters (``direction``); the CLI maps them to its flags.
"""

from __future__ import annotations

__all__ = ["DataError", "DesignError", "FeeddriveError", "StoreError"]


class FeeddriveError(ValueError):
    """Bad input: ``where`` names the key, parameter, file or column, ``problem`` what is wrong.

    ``parameter`` names the Python parameter that carried the bad value when ``where`` is a
    key or column inside it (``at`` for a dimension of a plot's ``at`` mapping); the CLI
    names its flag instead.
    """

    def __init__(self, where: str, problem: str, *,
                 parameter: str | tuple[str, ...] | None = None):
        self.where = where
        self.problem = problem
        self.parameter = parameter
        super().__init__(f"{where}: {problem}" if where else problem)


class DesignError(FeeddriveError):
    """A design file, a dotted key, a ``--set`` value or a parameter of a computation."""


class DataError(FeeddriveError):
    """A data table (CSV) or its records: missing columns, bad rows, time that does not advance."""


class StoreError(FeeddriveError):
    """A sweep store (.zarr or .nc): missing, unreadable, or not the sweep it is asked to be."""
