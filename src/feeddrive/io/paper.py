"""The files of ``feeddrive figures``: the paper's Figs. 7-13 (each a figure and its sweep as
netCDF) and Figs. 17-18 (circular-test panels, and every panel's summary in
``circular_tests.json``). See docs/paper.md."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

from ..design.schema import Design
from .figures import new_figure, save_figure
from .jsonout import circle_summary, write_json

__all__ = ["write_paper_figures"]


def write_paper_figures(design: Design, out: Path,
                        example: Callable[[str], Design]) -> Iterator[Path]:
    """Compute and write the paper's figures into ``out`` (made if absent), yielding each file
    as it is written.

    Parameters
    ----------
    design : Design
        The lower axis of the paper (the parametric studies vary it).
    out : Path
        The folder.
    example : callable
        Loads a bundled example by file name (the circular tests' other axis).
    """
    from ..analysis.evaluation import evaluate_grid
    from ..paper.figures import CIRCLE_FIGURES, CIRCLE_GAINS, FIGURES
    from ..plot.polar import circle_panels
    from ..plot.surface import surface
    from ..timedomain.circle import circular_tests

    out.mkdir(parents=True, exist_ok=True)
    for spec in FIGURES:
        ds = evaluate_grid(spec.base(design), spec.grid)
        fig = new_figure((7, 5.5))
        surface(ds, spec.x[0], spec.y[0], spec.metric, title=spec.title,
                ax=fig.add_subplot(projection="3d"))
        ds.to_netcdf(out / f"{spec.name}.nc")
        yield save_figure(fig, out / f"{spec.name}.png")
    summaries = {}
    for i, spec in enumerate(CIRCLE_FIGURES):
        axis = design if i == 0 else example(spec.example)
        runs = circular_tests([(v, v) for v in spec.variants(axis)], revolutions=1.0)
        fig = new_figure((10, 10))
        circle_panels(runs, spec.panel_labels, fig=fig, title=spec.title)
        yield save_figure(fig, out / f"{spec.name}.png", dpi=100)
        summaries[spec.label] = {str(kp): circle_summary(runs, j)
                                 for j, kp in enumerate(CIRCLE_GAINS)}
    yield write_json(out / "circular_tests.json", summaries)
