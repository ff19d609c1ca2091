"""feeddrive: integrated design of ball-screw feed drives with discrete controllers.

The public face: load a design file, evaluate it (or paired variations of it, or a list of
designs), evaluate a grid in memory or stream a large one to a store, and optimise the screw,
the motor and the gains together, and hand the loop to python-control or MATLAB. The layers
behind it are
``design -> model -> analysis -> {sweeps, timedomain, identify, optimization, interop} -> {io, plot, paper}
-> cli``
(docs/model.md, the README's layout).

>>> import feeddrive as fd
>>> design = fd.load_design("examples/xy_table_lower_axis.toml")   # doctest: +SKIP
>>> fd.evaluate(design)                                              # doctest: +SKIP
"""

from ._version import __version__
from .analysis.catalog import METRICS
from .analysis.duty_cycle import duty_cycle
from .analysis.evaluation import evaluate, evaluate_designs
from .analysis.evaluation import evaluate_grid as sweep
from .analysis.requirements import check
from .design.files import load_design
from .design.schema import Design, design_keys
from .errors import DataError, DesignError, FeeddriveError, StoreError
from .explore import explore  # the function: Panel loads only when it is called
from .interop.control import margins, to_control
from .sweeps.run import run_sweep
from .sweeps.stores import open_sweep

__all__ = [
    "METRICS",
    "DataError",
    "Design",
    "DesignError",
    "FeeddriveError",
    "StoreError",
    "__version__",
    "check",
    "design_keys",
    "duty_cycle",
    "evaluate",
    "evaluate_designs",
    "explore",
    "load_design",
    "margins",
    "open_sweep",
    "optimize",
    "run_sweep",
    "sweep",
    "to_control",
]


def __getattr__(name: str):
    """``fd.optimize`` loads the optimiser (and pymoo) on first use, not with the package."""
    if name == "optimize":
        from .optimization.search import optimize

        return optimize
    raise AttributeError(f"module 'feeddrive' has no attribute {name!r}")
