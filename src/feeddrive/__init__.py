"""feeddrive: integrated design of ball-screw feed drives with discrete controllers.

The public face: load a design file, evaluate it (or paired variations of it, or a list of
designs), evaluate a grid in memory or stream a large one to a store, and optimise the screw,
the motor and the gains together, and hand the loop to python-control or MATLAB. The layers
behind it are drawn in docs/architecture.md.

>>> import feeddrive as fd
>>> design = fd.load_design("examples/xy_table_lower_axis.toml")   # doctest: +SKIP
>>> fd.evaluate(design)                                              # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ._version import __version__
from .errors import DataError, DesignError, FeeddriveError, StoreError
from .explore import explore  # the function (not lazy: the subpackage has its name); light

#: public name -> (module, attribute): imported on first use, so that ``import feeddrive``
#: (and ``feeddrive --help``) does not load xarray, scipy, pint and pydantic up front
_LAZY: dict[str, tuple[str, str]] = {
    "METRICS": (".analysis.metric_table", "METRICS"),
    "Design": (".design.schema", "Design"),
    "check": (".analysis.requirements", "check"),
    "design_keys": (".design.schema", "design_keys"),
    "duty_cycle": (".analysis.duty_cycle", "duty_cycle"),
    "evaluate": (".analysis.evaluation", "evaluate"),
    "evaluate_designs": (".analysis.evaluation", "evaluate_designs"),
    "example_path": (".design.files", "example_path"),
    "load_design": (".design.files", "load_design"),
    "margins": (".interop.control", "margins"),
    "open_sweep": (".sweeps.stores", "open_sweep"),
    "optimize": (".optimization.run", "optimize"),
    "run_sweep": (".sweeps.run", "run_sweep"),
    "sweep": (".analysis.evaluation", "evaluate_grid"),
    "to_control": (".interop.control", "to_control"),
}

if TYPE_CHECKING:  # what the lazy names are, for type checkers and editors
    from .analysis.duty_cycle import duty_cycle
    from .analysis.evaluation import evaluate, evaluate_designs
    from .analysis.evaluation import evaluate_grid as sweep
    from .analysis.metric_table import METRICS
    from .analysis.requirements import check
    from .design.files import example_path, load_design
    from .design.schema import Design, design_keys
    from .interop.control import margins, to_control
    from .optimization.run import optimize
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
    "example_path",
    "explore",
    "load_design",
    "margins",
    "open_sweep",
    "optimize",
    "run_sweep",
    "sweep",
    "to_control",
]


def __getattr__(name: str) -> Any:
    """A public name, imported from its module on first use (and kept)."""
    if name in _LAZY:
        module, attribute = _LAZY[name]
        value = getattr(importlib.import_module(module, __name__), attribute)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'feeddrive' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
