"""feeddrive: integrated design of ball-screw feed drives with discrete controllers.

The public face: load a design file, evaluate it (or paired variations of it), sweep a grid.

>>> import feeddrive as fd
>>> design = fd.load_design("examples/xy_table_lower_axis.toml")   # doctest: +SKIP
>>> fd.evaluate(design)                                              # doctest: +SKIP
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("feeddrive")
except PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0"

from ._errors import DesignError  # noqa: E402
from .design import Design, design_keys, load_design  # noqa: E402
from .evaluate import METRICS, evaluate, evaluate_designs, sweep  # noqa: E402
from .sweeps import run_sweep  # noqa: E402

__all__ = [
    "METRICS",
    "Design",
    "DesignError",
    "__version__",
    "design_keys",
    "evaluate",
    "evaluate_designs",
    "load_design",
    "run_sweep",
    "sweep",
]
