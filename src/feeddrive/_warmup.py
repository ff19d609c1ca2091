"""``python -m feeddrive._warmup``: compile every kernel a first run uses into numba's cache,
then leave the markers that say so (:mod:`feeddrive._compiling`). Started in the background
by a first run; ``FEEDDRIVE_WARMUP=dry`` makes it exit at once (the tests of the start)."""

from __future__ import annotations

import os

import numpy as np

__all__ = ["compile_analysis", "main"]


def compile_analysis(design, searches: tuple[str, ...] = ("certified",)) -> None:
    """Run the analysis kernels of ``searches`` compiled on ``design``: over the cores and on
    one thread (as a sweep's workers run them), a paired batch in which every design has its
    own plant (the plant's kernel runs only where the mechanics vary), a grid over K_p and
    K_v (the G_o poles once for every K_p) and one over the feed (the loop once for every
    circle). The test suite's background compile calls it too (tests/_compile_kernels.py)."""
    from .analysis.evaluation import WORKERS, evaluate, evaluate_grid
    from .design.files import with_values

    vary = {"controller.kp": np.linspace(40.0, 60.0, 3), "screw.lead": [0.008, 0.01, 0.012]}
    for workers in sorted({WORKERS, 1}, reverse=True):
        for search in searches:
            evaluate(design, vary=vary, engine="numba", search=search, workers=workers)
        if "certified" in searches:  # its fallback, which runs where a design is unproved
            _interval_bounds(design, workers > 1)
        for grid in ({"controller.kp": [40.0, 60.0], "controller.kv": [100.0, 140.0]},
                     {"controller.kp": [40.0, 60.0], "operation.feed": [0.1, 0.2]}):
            evaluate_grid(design, grid, engine="numba", workers=workers)
        if "certified" in searches:  # a loop with a drive: its own drivers
            evaluate(with_values(design, {"drive.notch_frequency": 400.0,
                                          "drive.current_loop_bandwidth": 1000.0}),
                     vary={"controller.kp": [40.0, 60.0]}, workers=workers)


def _interval_bounds(design, parallel: bool) -> None:
    """The interval-bound certified kernel, the fallback of the search on polynomial roots
    (evaluation._by_the_bounds), on a small batch of ``design``."""
    from .analysis import _kernel
    from .design.batch import make_batch
    from .model.controller import controller_from_values
    from .model.plant import build_plant

    batch = make_batch(design, vary={"controller.kp": [40.0, 60.0]})
    _, plant = build_plant(batch.values, batch.reference_diameter)
    ctrl = controller_from_values(batch.values)
    plant, ctrl = plant.broadcast_to((2,)), ctrl.broadcast_to((2,))
    _kernel.closed_loop_compiled(plant, ctrl, np.ones(2), np.ones(2), parallel=parallel)


def main() -> None:
    """Compile the analysis kernels (:func:`compile_analysis`) and the simulator's (a
    circular test) on the bundled lower axis, marking each group ready as it is done."""
    if os.environ.get("FEEDDRIVE_WARMUP") == "dry":
        return
    from ._compiling import mark_ready, warming_lock
    from .design.files import example_path, load_design
    from .timedomain.circle import circular_tests

    try:
        design = load_design(example_path("xy_table_lower_axis.toml"))
        compile_analysis(design)
        mark_ready("analysis")
        circular_tests([(design, design)], direction="both")
        mark_ready("timedomain")
    finally:  # done, or failed: a later run may try again, and no lock stays behind
        lock = warming_lock()
        if lock is not None:
            lock.unlink(missing_ok=True)


if __name__ == "__main__":
    main()
