"""The files of ``feeddrive simulate``: a circular test's traces, summary and polar figure, and
a step test's traces, summary and figure (docs/cli.md)."""

from __future__ import annotations

from pathlib import Path

import xarray as xr

from .figures import new_figure, save_figure
from .jsonout import circle_summary, circle_trace, step_summary, step_traces, write_json
from .tables import write_csv

__all__ = ["write_circle", "write_step"]


def write_circle(out: Path, run: xr.Dataset, *, title: str | None = None) -> dict[str, object]:
    """Write ``trace.csv`` (and ``trace_cw.csv`` when both directions ran), ``summary.json``
    and ``polar.png`` of the first pair of :func:`feeddrive.timedomain.circular_tests`' result
    into ``out`` (made if absent).

    Returns
    -------
    dict
        The summary written (:func:`feeddrive.io.circle_summary`).
    """
    from ..plot.polar import polar_error

    out.mkdir(parents=True, exist_ok=True)
    dirs = list(run.direction.values)
    write_csv(out / "trace.csv", circle_trace(run, 0, dirs[0]))
    if len(dirs) > 1:
        write_csv(out / "trace_cw.csv", circle_trace(run, 0, "cw"))
    summary = circle_summary(run, 0)
    write_json(out / "summary.json", summary)
    fig = new_figure((5.5, 5.8))
    polar_error(run, 0, ax=fig.add_subplot(projection="polar"), title=title)
    save_figure(fig, out / "polar.png")
    return summary


def write_step(out: Path, result: xr.Dataset) -> dict[str, object]:
    """Write ``step.csv``, ``ramp.csv``, ``summary.json`` and ``step.png`` of
    :func:`feeddrive.timedomain.step_response`'s result into ``out`` (made if absent).

    Returns
    -------
    dict
        The summary written (:func:`feeddrive.io.step_summary`).
    """
    from ..plot.timedomain import step as draw_step

    out.mkdir(parents=True, exist_ok=True)
    for name, columns in step_traces(result).items():
        write_csv(out / f"{name}.csv", columns)
    summary = step_summary(result)
    write_json(out / "summary.json", summary)
    fig = new_figure((10, 3.8))
    draw_step(result, axes=fig.subplots(1, 2))
    save_figure(fig, out / "step.png")
    return summary
