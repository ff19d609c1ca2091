"""The io layer: CSV tables, JSON output (NaN as null), and the demo report."""

from .jsonout import circle_summary, circle_trace, json_clean, json_value, metrics_json, step_summary
from .report import write_report
from .tables import read_csv, write_csv

__all__ = ["circle_summary", "circle_trace", "json_clean", "json_value", "metrics_json", "read_csv",
           "step_summary", "write_csv", "write_report"]
