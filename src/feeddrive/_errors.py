"""The one exception type for bad input; the CLI turns it into a message and exit code 2."""

from __future__ import annotations

__all__ = ["DesignError"]


class DesignError(ValueError):
    """Bad input: names the key (or file, or column) and what is wrong with it."""

    def __init__(self, where: str, problem: str):
        self.where = where
        self.problem = problem
        super().__init__(f"{where}: {problem}" if where else problem)
