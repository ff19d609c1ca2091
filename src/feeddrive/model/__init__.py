"""The model layer: mechanics (Eqs. 3-6, 19-27, 29), the two-mass plant (Eq. 7), its ZOH
equivalent (Eq. 9) and the discrete controller and loop (Eqs. 8, 10, 11, 28b).

See docs/model.md.
"""

from .controller import (
    DiscreteController,
    closed_loop_matrix,
    control_step,
    controller_from_values,
    loop_responses,
)
from .mechanics import Mechanics, derive, two_mass_of
from .plant import DiscretePlant, build_plant, discretize, plant_response
from .twomass import TwoMass

__all__ = [
    "DiscreteController",
    "DiscretePlant",
    "Mechanics",
    "TwoMass",
    "build_plant",
    "closed_loop_matrix",
    "control_step",
    "controller_from_values",
    "derive",
    "discretize",
    "loop_responses",
    "plant_response",
    "two_mass_of",
]
