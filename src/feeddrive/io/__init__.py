"""The io layer: CSV tables, JSON output (NaN as null), and the demo report.

``write_report`` (which draws, so it loads matplotlib and the plot layer) is imported on
first use: the JSON and CSV writers stay light.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .jsonout import circle_summary, circle_trace, json_clean, json_value, metrics_json, step_summary
from .tables import read_csv, write_csv

if TYPE_CHECKING:
    from .report import write_report

__all__ = ["circle_summary", "circle_trace", "json_clean", "json_value", "metrics_json", "read_csv",
           "step_summary", "write_csv", "write_report"]


def __getattr__(name: str) -> Any:
    if name == "write_report":
        from .report import write_report

        return write_report
    raise AttributeError(f"module 'feeddrive.io' has no attribute {name!r}")
