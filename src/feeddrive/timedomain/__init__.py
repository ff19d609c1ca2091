"""The time-domain layer: the sampled loop simulated with friction, backlash, saturation,
quantisation and noise; the circular test (Section 5.2) and the step response on it.

Results are Datasets over (axis | pair, direction | test, time). See docs/simulation.md.
"""

from .circle import circle_command, circular_tests
from .simulate import simulate_axes
from .step import step_response

__all__ = ["circle_command", "circular_tests", "simulate_axes", "step_response"]
