"""The plot layer: every function takes ``ax`` (or ``axes``/``fig``) and returns what it drew.

Nothing here picks a matplotlib backend or writes a file: the CLI does both. With no axes
given, a function draws on a new pyplot figure, as a notebook user expects.
"""

from .bode import bode
from .front import front
from .identification import identification, rigid_force
from .polar import circle_panels, polar_error
from .surface import select, surface
from .timedomain import step

__all__ = ["bode", "circle_panels", "front", "identification", "polar_error", "rigid_force",
           "select", "step", "surface"]
