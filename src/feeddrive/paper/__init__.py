"""The paper's figures, specified: Figs. 7-13 (parametric studies) and 17-18 (circular tests).

See docs/paper.md.
"""

from .figures import CIRCLE_FIGURES, CIRCLE_FRICTION, CIRCLE_GAINS, FIGURES, CircleFigure, SurfaceFigure

__all__ = ["CIRCLE_FIGURES", "CIRCLE_FRICTION", "CIRCLE_GAINS", "FIGURES", "CircleFigure",
           "SurfaceFigure"]
