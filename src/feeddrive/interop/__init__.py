"""Interoperability: a design as python-control systems or MATLAB/NumPy/JSON files, and
feeddrive's margins for any discrete loop (docs/interop.md)."""

from .control import SYSTEMS, margins, system_matrices, to_control
from .export import export_systems

__all__ = ["SYSTEMS", "export_systems", "margins", "system_matrices", "to_control"]
