"""The plot layer: every function takes ``ax`` (or ``axes``/``fig``) and returns what it drew.

Nothing here picks a matplotlib backend or writes a file: the CLI does both. With no axes
given, a function draws on a new pyplot figure, as a notebook user expects.
"""

from .bode import FREQUENCY_UNITS, bode, nyquist
from .envelope import envelope_map
from .front import front
from .identification import identification, rigid_force
from .polar import circle_panels, polar_error
from .sizing import motion_profile, torque_speed
from .surface import select, surface
from .timedomain import step

__all__ = ["FREQUENCY_UNITS", "bode", "circle_panels", "envelope_map", "front", "identification",
           "motion_profile", "nyquist", "polar_error", "rigid_force", "select", "step", "surface",
           "torque_speed"]
