"""Integrated design optimisation (the paper's Part II): the screw, the motor and the gains
chosen together under the design's requirements, against the sequential design that sizes the
mechanics first (docs/optimize.md)."""

from .front import compare_fronts, compromise_index, hypervolume, non_dominated
from .goals import Objective, parse_objective
from .run import COMPROMISE_RULE, Optimization, optimize, run_optimization
from .space import Space, Variable, make_space, parse_vary

__all__ = ["COMPROMISE_RULE", "Objective", "Optimization", "Space", "Variable", "compare_fronts",
           "compromise_index", "hypervolume", "make_space", "non_dominated", "optimize",
           "parse_objective", "parse_vary", "run_optimization"]
