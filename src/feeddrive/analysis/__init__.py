"""The analysis layer: every design requirement of a batch, as a labelled Dataset.

Root finding (:mod:`.roots`), the per-design frequency grid (:mod:`.frequency_grid`), the closed-loop
metrics (:mod:`.metrics`, Eqs. 12-18, 28), the metric catalogue (:mod:`.metric_table`), the batch
evaluation (:mod:`.evaluation`) and one design's duty cycle in time (:mod:`.duty_cycle`). See
docs/model.md.
"""

from .duty_cycle import duty_cycle
from .evaluation import evaluate, evaluate_batch, evaluate_designs, evaluate_grid
from .metric_table import CATALOG, METRICS, NAN_ON_UNSTABLE, Metric
from .requirements import check, parse_requirements
from .responses import frequency_responses

__all__ = [
    "CATALOG",
    "METRICS",
    "NAN_ON_UNSTABLE",
    "Metric",
    "duty_cycle",
    "evaluate",
    "evaluate_batch",
    "evaluate_designs",
    "evaluate_grid",
    "check",
    "frequency_responses",
    "parse_requirements",
]
