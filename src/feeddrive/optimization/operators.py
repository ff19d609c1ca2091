"""Variation operators for a mixed space: SBX and polynomial mutation on the continuous columns,
uniform crossover and random reset on the choice columns.

A choice column holds a category's code (a motor model, the integrator): crossing two codes
numerically would invent a model "between" two others, so a child takes each choice from one
parent or the other, and a mutation draws any option with equal chance. Both act on the whole
mating matrix at once (no loop over designs).
"""

from __future__ import annotations

import numpy as np
from pymoo.core.crossover import Crossover
from pymoo.core.mutation import Mutation
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM

__all__ = ["MixedCrossover", "MixedMutation"]


class MixedCrossover(Crossover):
    """Two parents -> two children: SBX where continuous, a fair coin per choice column."""

    def __init__(self, choice: np.ndarray, eta: float = 15.0, prob: float = 0.9):
        super().__init__(2, 2, prob=prob)
        self.choice = np.asarray(choice, dtype=bool)
        self.sbx = SBX(eta=eta, prob=1.0)

    def _do(self, problem, X, *args, random_state=None, **kwargs):
        Q = self.sbx._do(problem, X, random_state=random_state)
        if self.choice.any():
            c = self.choice
            coin = random_state.random((X.shape[1], int(c.sum()))) < 0.5
            Q[0][:, c] = np.where(coin, X[0][:, c], X[1][:, c])
            Q[1][:, c] = np.where(coin, X[1][:, c], X[0][:, c])
        return Q


class MixedMutation(Mutation):
    """Polynomial mutation where continuous; a choice column is reset to a random option with
    probability 1/n_var (at least one column's worth per design on average)."""

    def __init__(self, choice: np.ndarray, n_options: np.ndarray, eta: float = 20.0):
        super().__init__()
        self.choice = np.asarray(choice, dtype=bool)
        self.n_options = np.asarray(n_options, dtype=int)
        self.pm = PM(eta=eta)

    def _do(self, problem, X, *args, random_state=None, **kwargs):
        Xp = self.pm._do(problem, X, random_state=random_state)
        if self.choice.any():
            c = self.choice
            reset = random_state.random((len(X), int(c.sum()))) < 1.0 / problem.n_var
            drawn = np.floor(random_state.random((len(X), int(c.sum()))) * self.n_options[c])
            Xp[:, c] = np.where(reset, drawn, X[:, c])
        return Xp
